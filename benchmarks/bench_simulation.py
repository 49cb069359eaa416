"""Cost per 1 ms tick of the full breathing scenario, as a ratio to the bare arm's.

    python benchmarks/bench_simulation.py [--duration 20] [--repeats 3] [--integrator runge_kutta2]

The scenario is the breathing preset with every part on: the arm (continuous MultibodyPlant), the
tissue contact, the disturbance, the force sensor, the 1 ms operational-space law and AOB under
the safety supervisor, the on-line beta estimator with re-design, and the loggers. It runs in
both implementations (``Scenario.implementation``): ``python``, every part its Python
LeafSystem, and ``compiled``, the default, where Drake's C++ systems carry the contact, the
surface motion and the sensor noise and one compiled system the controller station
(:mod:`drake_aob.systems.compiled_controller`); and the compiled plant with the composed
controller station (``composed controller``), what that system stands in for. Each repeat times
the arm alone (zero torque, same integrator) and the runs back to back, so that the ratios hold
on any machine (issue 30's target: at most 5x the bare arm). It prints the median CPU time per
tick (of this process in ``AdvanceTo``: the simulation runs on one thread, so CPU time is its
cost whatever else loads the machine, where wall time moved by 15-30 % between runs) and ratio
over the repeats, the real-time factor (wall), what the compiled loop costs with its
controller's 1 ms update idle (the floor under its work), what the plant station and its
loggers cost alone (the floor under any controller), whether every run gives the same metrics
to 4 digits, then, from one more instrumented run of each, the time spent in each Python
callback per tick (inclusive of the callbacks it triggers, so nested entries overlap).
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import gc
import statistics
import time

from bench_framework_floor import arm_alone
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from drake_aob.scenarios import experiment
from drake_aob.scenarios.scenario import IMPLEMENTATIONS, preset
from drake_aob.scenarios.stations import add_loggers, build_closed_loop, make_plant_station
from drake_aob.systems import (
    aob_controller,
    compiled_controller,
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
    # The re-design for a new beta estimate (a pole placement), inside either station's update.
    aob_controller.AobForceController: ["_update", "_calc_control", "redesign_sample"],
    stiffness_estimator.StiffnessEstimatorSystem: ["_update", "_calc_estimate"],
    compiled_controller.CompiledController: ["_update"],
}


METRICS = ("force_error_p2p_N", "force_error_rms_N", "max_force_N", "beta_estimate_final")


#: The runs timed: both implementations, and the compiled plant with the composed
#: controller station (what the compiled station replaces).
RUNS = (*IMPLEMENTATIONS, "composed controller")


def simulated(duration: float, integrator: str, name: str) -> experiment.SimulationRun:
    """One run of :data:`RUNS`."""
    if name == "composed controller":
        run_scenario = scenario(duration, integrator)
        loop = build_closed_loop(run_scenario, composed_controller=True)
        return experiment.simulate(run_scenario, loop=loop)
    return experiment.simulate(scenario(duration, integrator, name))


def scenario(duration: float, integrator: str, implementation: str = "compiled"):
    result = preset("breathing")
    result.duration = duration
    result.metrics_start = min(result.metrics_start, duration / 4.0)
    result.implementation = implementation
    result.estimator.enabled = True
    result.simulator = SimulatorConfig(
        integration_scheme=integrator, max_step_size=1e-3, use_error_control=False
    )
    return result


@contextlib.contextmanager
def replaced(methods: dict[tuple[type, str], object]):
    """The given class methods replaced for the duration, restored after."""
    originals = {key: getattr(*key) for key in methods}
    for (cls, name), method in methods.items():
        setattr(cls, name, method)
    try:
        yield
    finally:
        for (cls, name), method in originals.items():
            setattr(cls, name, method)


def instrumented_breakdown(duration: float, integrator: str, run: str) -> dict[str, float]:
    """Seconds spent in each callback (inclusive), from one wrapped run."""
    spent: collections.Counter = collections.Counter()

    def timed(original, label):
        def wrapper(*args, **kwargs):
            start = time.perf_counter()
            try:
                return original(*args, **kwargs)
            finally:
                spent[label] += time.perf_counter() - start

        return wrapper

    wrapped = {
        (cls, name): timed(getattr(cls, name), f"{cls.__name__.split('_')[0]}.{name}")
        for cls, names in CALLBACKS.items()
        for name in names
    }
    with replaced(wrapped):
        simulated(duration, integrator, run)
    return dict(spent)


#: The controller's 1 ms updates, idled by :func:`idle_updates_per_tick`: the compiled
#: station's one, or the composed station's law, AOB and estimator.
UPDATES = (
    (compiled_controller.CompiledController, "_update"),
    (operational_space.OperationalSpaceController, "_update_torque"),
    (aob_controller.AobForceController, "_update"),
    (stiffness_estimator.StiffnessEstimatorSystem, "_update"),
)


def idle_updates_per_tick(duration: float, integrator: str) -> float:
    """CPU us per tick of the compiled loop with the law's, the AOB's and the estimator's
    updates doing nothing (each sample keeps the state it had; the outputs run as they are):
    what the diagram costs before those three systems do their work."""
    with replaced({key: lambda self, context, discrete_state: None for key in UPDATES}):
        run = experiment.simulate(scenario(duration, integrator))
    return 1e6 * run.cpu_time / (duration * 1e3)


def plant_alone_per_tick(duration: float, integrator: str) -> float:
    """CPU us per tick of the plant station alone with its loggers, the controller's torque
    at the start held: the floor under any controller station."""
    run_scenario = scenario(duration, integrator)
    loop = build_closed_loop(run_scenario)
    context = loop.create_context()
    station = loop.controller_station.diagram
    torque = station.GetOutputPort("joint_torque").Eval(station.GetMyContextFromRoot(context))
    plant = make_plant_station(run_scenario)
    builder = DiagramBuilder()
    builder.AddSystem(plant.diagram)
    held = builder.AddSystem(ConstantVectorSource(torque))
    builder.Connect(held.get_output_port(), plant.diagram.GetInputPort("joint_torque"))
    add_loggers(builder, {"plant": plant.diagram, "controller": held}, run_scenario.sample_period)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant.set_initial_conditions(context)
    simulator = Simulator(diagram, context)
    ApplySimulatorConfig(run_scenario.simulator, simulator)
    simulator.Initialize()
    gc.disable()  # as experiment.simulate runs
    try:
        start = time.process_time()
        simulator.AdvanceTo(duration)
        return 1e6 * (time.process_time() - start) / (duration * 1e3)
    finally:
        gc.enable()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--integrator", default="runge_kutta2")
    arguments = parser.parse_args()
    ticks = arguments.duration * 1e3
    arm, per_tick = [], {name: [] for name in RUNS}
    realtime = {name: [] for name in RUNS}
    idle, plant, metrics = [], [], {}
    for _ in range(arguments.repeats):
        arm.append(arm_alone(arguments.integrator, arguments.duration))
        plant.append(plant_alone_per_tick(arguments.duration, arguments.integrator))
        idle.append(idle_updates_per_tick(arguments.duration, arguments.integrator))
        for name in RUNS:
            run = simulated(arguments.duration, arguments.integrator, name)
            per_tick[name].append(1e6 * run.cpu_time / ticks)
            realtime[name].append(run.realtime_factor)
            values = experiment.compute_metrics(run, None)
            metrics[name] = [values[key] for key in METRICS]
    print(
        f"breathing scenario, {arguments.duration:g} s simulated, {arguments.integrator}, "
        f"all systems and the beta estimator on, median of {arguments.repeats} repeats:"
    )
    print(f"  arm alone (C++ MultibodyPlant)  {statistics.median(arm):7.1f} us CPU per tick")
    for name in RUNS:
        ratios = [cost / bare for cost, bare in zip(per_tick[name], arm, strict=True)]
        target = "; target <= 5x" if name == "compiled" else ""
        print(
            f"  {name:<31} {statistics.median(per_tick[name]):7.1f} us CPU per tick, "
            f"{statistics.median(ratios):5.1f}x the arm (min {min(ratios):.1f}x, "
            f"max {max(ratios):.1f}x{target}), "
            f"{statistics.median(realtime[name]):.1f}x real time"
        )
    idle_ratios = [cost / bare for cost, bare in zip(idle, arm, strict=True)]
    plant_ratios = [cost / bare for cost, bare in zip(plant, arm, strict=True)]
    print(
        f"  compiled, the controller's update idle {statistics.median(idle):7.1f} us CPU"
        f" per tick, {statistics.median(idle_ratios):5.1f}x the arm: the floor under its work"
    )
    print(
        f"  plant station and its loggers alone, the start's torque held "
        f"{statistics.median(plant):7.1f} us CPU per tick, {statistics.median(plant_ratios):5.1f}x"
        " the arm: the floor under any controller"
    )
    same = all(
        len({f"{value:.4g}" for value in values}) == 1
        for values in zip(*metrics.values(), strict=True)
    )
    print(
        "  metrics "
        + ", ".join(
            f"{key} {value:.4g}" for key, value in zip(METRICS, metrics["compiled"], strict=True)
        )
        + f": {'identical' if same else 'DIFFERENT'} to 4 digits in every run"
    )
    breakdown_duration = min(arguments.duration, 5.0)
    for name in RUNS:
        breakdown = instrumented_breakdown(breakdown_duration, arguments.integrator, name)
        print(f"  Python callbacks per tick, {name} (inclusive; nested calls overlap):")
        for label, seconds in sorted(breakdown.items(), key=lambda item: -item[1]):
            if seconds:
                print(f"    {label:<52} {1e6 * seconds / (breakdown_duration * 1e3):6.1f} us")


if __name__ == "__main__":
    main()
