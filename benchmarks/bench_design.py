"""Design-side timings: one full Fig. 8 sweep, one AOB controller step, one on-line re-design.

    python benchmarks/bench_design.py [--repeats 5]

Targets (issue 3): the sweep (4 cases x 161 deltas, margins refined at every crossing) under 2 s,
one `AobController.step()` under 20 us on the 2-core CI machine. The re-design (what the AOB
runs for a new stiffness estimate) is timed whole and for its Riccati equation alone, with
SLICOT's solver (slycot, the library's) beside scipy's ``solve_discrete_are``, with BLAS on one
thread as in a simulation.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from scipy.linalg import solve_discrete_are

from drake_aob.design.active_observer import (
    AobController,
    Covariances,
    design_active_observer,
    poles_from_specification,
    steady_state_kalman_gain,
)
from drake_aob.design.plant import ContactPlant
from drake_aob.design.robustness import MISMATCH_CASES, mismatch_sweep
from drake_aob.numerics import single_threaded_blas
from drake_aob.tissue.models import KelvinBoltzmann


def per_call(function, count: int, repeats: int) -> float:
    """Median seconds per call of ``function(index)`` over the repeats."""
    timings = []
    for _ in range(repeats):
        start = time.perf_counter()
        for index in range(count):
            function(index)
        timings.append((time.perf_counter() - start) / count)
    return statistics.median(timings)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    arguments = parser.parse_args()
    plant = ContactPlant.from_parameters(alpha=27.0, beta=190.0, gamma=0.0345)
    design = design_active_observer(
        plant, poles_from_specification(plant, pole_z=0.994), Covariances(Qx=1e-5, Qp=1e-4, R=1e-3)
    )
    deltas = np.linspace(0.8, 4.0, 161)
    sweeps = []
    for _ in range(arguments.repeats):
        start = time.perf_counter()
        for case in MISMATCH_CASES:
            mismatch_sweep(design, case, deltas)
        sweeps.append(time.perf_counter() - start)
    print(
        f"Fig. 8 sweep (4 cases x 161 deltas): median {statistics.median(sweeps):.3f} s, "
        f"best {min(sweeps):.3f} s over {arguments.repeats} runs (target < 2 s)"
    )

    controller = AobController(design)
    count = 200_000
    measurements = np.random.default_rng(0).normal(2.0, 0.02, count).tolist()
    step = controller.step
    timings = []
    for _ in range(arguments.repeats):
        start = time.perf_counter()
        for y in measurements:
            step(y, 2.0)
        timings.append((time.perf_counter() - start) / count)
    print(
        f"AobController.step(): median {1e6 * statistics.median(timings):.2f} us, "
        f"best {1e6 * min(timings):.2f} us per call over {count} calls (target < 20 us)"
    )

    tissue = plant.tissue

    # A new plant each call, as at a re-design (its ZOH model is computed once per plant).
    def redesign(index: int) -> None:
        beta = tissue.beta * (1.0 + 1e-4 * (index + 1))
        design.retuned(plant=plant.with_tissue(KelvinBoltzmann(tissue.alpha, beta, tissue.gamma)))

    with single_threaded_blas():
        whole = per_call(redesign, 200, arguments.repeats)
        slycot = per_call(
            lambda _: steady_state_kalman_gain(design.Phi_a, design.C_a, design.Q, design.R),
            200,
            arguments.repeats,
        )
        scipy = per_call(
            lambda _: solve_discrete_are(
                design.Phi_a.T, design.C_a.reshape(-1, 1), design.Q, np.array([[design.R]])
            ),
            200,
            arguments.repeats,
        )
    print(
        f"on-line re-design (ActiveObserverDesign.retuned): median {1e6 * whole:.0f} us; its "
        f"Riccati equation {1e6 * slycot:.0f} us with slycot (SB02OD), {1e6 * scipy:.0f} us "
        f"with scipy's solve_discrete_are (x{scipy / slycot:.1f})"
    )


if __name__ == "__main__":
    main()
