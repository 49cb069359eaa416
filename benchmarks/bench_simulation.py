"""Real-time factor of the full breathing scenario and the Python time per 1 ms tick.

    python benchmarks/bench_simulation.py [--duration 20] [--repeats 3] [--integrator runge_kutta2]

The scenario is the breathing preset with every part on: the arm (continuous MultibodyPlant), the
tissue contact, the disturbance, the force sensor, the 1 ms operational-space law and AOB, the
on-line beta estimator with re-design, and the loggers. Prints the median real-time factor and
wall time per simulated millisecond over the repeats, then, from one more instrumented run, the
time spent in each Python callback per tick (inclusive of the callbacks it triggers, so nested
entries overlap). Issue 4's target is 10x real time on the 2-core CI machine.
"""

from __future__ import annotations

import argparse
import collections
import statistics
import time

from pydrake.systems.analysis import SimulatorConfig

from drake_aob.scenarios import experiment
from drake_aob.scenarios.scenario import preset
from drake_aob.systems import (
    aob_controller,
    disturbance,
    force_sensor,
    operational_space,
    stiffness_estimator,
    tissue_contact,
)

CALLBACKS = {
    tissue_contact.TissueContactForce: [
        "_calc_contact",
        "_calc_contact_force",
        "_calc_generalized_contact_force",
        "DoCalcTimeDerivatives",
    ],
    disturbance.DisturbanceSource: ["_calc_surface_state"],
    force_sensor.ForceSensor: ["_calc_measured_force"],
    operational_space.OperationalSpaceController: ["_update_torque", "_calc_joint_torque"],
    aob_controller.AobForceController: ["_update", "_calc_control"],
    stiffness_estimator.StiffnessEstimatorSystem: ["_update", "_calc_estimate"],
}


def scenario(duration: float, integrator: str):
    result = preset("breathing")
    result.duration = duration
    result.estimator.enabled = True
    result.simulator = SimulatorConfig(
        integration_scheme=integrator, max_step_size=1e-3, use_error_control=False
    )
    return result


def instrumented_breakdown(duration: float, integrator: str) -> dict[str, float]:
    """Seconds spent in each callback (inclusive), from one wrapped run."""
    spent: collections.Counter = collections.Counter()
    originals = []
    for cls, names in CALLBACKS.items():
        for name in names:
            original = getattr(cls, name)
            label = f"{cls.__name__.split('_')[0]}.{name}"

            def timed(*args, __original=original, __label=label, **kwargs):
                start = time.perf_counter()
                try:
                    return __original(*args, **kwargs)
                finally:
                    spent[__label] += time.perf_counter() - start

            setattr(cls, name, timed)
            originals.append((cls, name, original))
    try:
        experiment.simulate(scenario(duration, integrator))
    finally:
        for cls, name, original in originals:
            setattr(cls, name, original)
    return dict(spent)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--integrator", default="runge_kutta2")
    arguments = parser.parse_args()
    factors, per_tick = [], []
    for _ in range(arguments.repeats):
        run = experiment.simulate(scenario(arguments.duration, arguments.integrator))
        factors.append(run.realtime_factor)
        per_tick.append(run.wall_time / (arguments.duration * 1e3))
    print(
        f"breathing scenario, {arguments.duration:g} s simulated, {arguments.integrator}, "
        f"all systems and the beta estimator on:"
    )
    print(
        f"  real-time factor: median {statistics.median(factors):.2f}x "
        f"(min {min(factors):.2f}x, max {max(factors):.2f}x) over {arguments.repeats} runs "
        "(target >= 10x)"
    )
    print(f"  wall time per 1 ms tick: median {1e6 * statistics.median(per_tick):.1f} us")
    ticks = arguments.duration * 1e3
    breakdown = instrumented_breakdown(min(arguments.duration, 5.0), arguments.integrator)
    ticks = min(arguments.duration, 5.0) * 1e3
    print("  Python callbacks per tick (inclusive; nested calls overlap), instrumented run:")
    for label, seconds in sorted(breakdown.items(), key=lambda item: -item[1]):
        print(f"    {label:<52} {1e6 * seconds / ticks:6.1f} us")


if __name__ == "__main__":
    main()
