"""Cost per 1 ms tick of the breathing scenario on each shipped arm, against that arm alone.

    python benchmarks/bench_arms.py [--duration 5] [--repeats 3]

For each arm of ``drake_aob.robots.ARMS`` (the 3-DOF probe arm, the iiwa 14, the Panda) one
repeat times, back to back in this process: the arm alone (its continuous MultibodyPlant at the
start pose, held by constant gravity-compensation torques, the scenarios' RK3 at 1 ms) and the
breathing scenario on it (every system on, the default ``compiled`` implementation: on the 3-DOF
arm the symbolic contact, on the 7-DOF arms the Python contact, whose kinematics a symbolic
7-DOF expression would make larger). It prints the median CPU time per tick (of this process
in ``AdvanceTo``, whatever else loads the machine) and its ratio to the arm alone, the ratio of
each arm's full loop to the 3-DOF arm's full loop, and the operational-space law's update alone
(one call of the held law, the work of each 1 ms sample: CPU time of the thread, median of
10 x 200 calls).
"""

from __future__ import annotations

import argparse
import statistics
import time
import timeit

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import DiagramBuilder

from drake_aob.numerics import single_threaded_blas
from drake_aob.robots import ARMS
from drake_aob.scenarios import experiment
from drake_aob.scenarios.scenario import preset
from drake_aob.systems.arm import add_arm, connect_constant_inputs, start_pose
from drake_aob.systems.operational_space import operational_space_law

CONTACT_POINT = np.array([0.30, 0.0, 0.04])


def breathing(name: str, duration: float):
    scenario = preset("breathing")
    scenario.arm.model = name
    scenario.duration = duration
    scenario.metrics_start = duration / 4.0
    return scenario


def arm_alone(name: str, duration: float) -> float:
    """Microseconds of CPU per tick of the arm alone, held at its start pose."""
    builder = DiagramBuilder()
    plant = add_arm(builder, ARMS[name])
    q0 = start_pose(plant, ARMS[name], CONTACT_POINT)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q0)
    holding = -plant.CalcGravityGeneralizedForces(context)
    connect_constant_inputs(builder, plant, holding)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    plant.SetPositions(plant.GetMyMutableContextFromRoot(simulator.get_mutable_context()), q0)
    ApplySimulatorConfig(preset("breathing").simulator, simulator)
    simulator.Initialize()
    start = time.process_time()
    simulator.AdvanceTo(duration)
    return (time.process_time() - start) / (duration * 1e3) * 1e6


def law_update(name: str) -> float:
    """CPU microseconds of one update of the arm's operational-space law."""
    plant = add_arm(DiagramBuilder(), ARMS[name])
    q0 = start_pose(plant, ARMS[name], CONTACT_POINT)
    law = operational_space_law(plant, 10.0, CONTACT_POINT, q0)
    state = np.concatenate([q0, np.full(plant.num_velocities(), 0.01)])
    # CPU time of this thread, BLAS on this thread as in the simulation: wall time on a shared
    # machine counts the other processes, and a process's CPU time idle BLAS threads spinning.
    with single_threaded_blas():
        calls = timeit.repeat(
            lambda: law.initial_state(state, 2.0), timer=time.thread_time, number=200, repeat=10
        )
    return statistics.median(1e6 * seconds / 200 for seconds in calls)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=5.0)
    parser.add_argument("--repeats", type=int, default=3)
    arguments = parser.parse_args()
    ticks = arguments.duration * 1e3
    alone = {name: [] for name in ARMS}
    loop = {name: [] for name in ARMS}
    for _ in range(arguments.repeats):
        for name in ARMS:
            alone[name].append(arm_alone(name, arguments.duration))
            run = experiment.simulate(breathing(name, arguments.duration))
            loop[name].append(1e6 * run.cpu_time / ticks)
    print(
        f"breathing scenario, {arguments.duration:g} s simulated, RK3 at 1 ms, median of "
        f"{arguments.repeats} repeats (us of CPU per 1 ms tick):"
    )
    header = ("arm alone", "full loop", "ratio", "vs 3-DOF", "law update")
    print(f"  {'arm':<10}" + "".join(f" {label:>10}" for label in header))
    reference = statistics.median(loop["probe_arm"])
    for name in ARMS:
        bare, full = statistics.median(alone[name]), statistics.median(loop[name])
        ratios = [cost / arm for cost, arm in zip(loop[name], alone[name], strict=True)]
        print(
            f"  {name:<10} {bare:10.1f} {full:10.1f} {statistics.median(ratios):9.1f}x "
            f"{full / reference:9.2f}x {law_update(name):8.1f} us"
        )


if __name__ == "__main__":
    main()
