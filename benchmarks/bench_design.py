"""Design-side timings: one full Fig. 8 sweep and one AOB controller step.

    python benchmarks/bench_design.py [--repeats 5]

Targets (issue 3): the sweep (4 cases x 161 deltas, margins refined at every crossing) under 2 s,
one `AobController.step()` under 20 us on the 2-core CI machine.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from drake_aob.design.active_observer import (
    AobController,
    Covariances,
    design_active_observer,
    poles_from_specification,
)
from drake_aob.design.plant import ContactPlant
from drake_aob.design.robustness import MISMATCH_CASES, mismatch_sweep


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


if __name__ == "__main__":
    main()
