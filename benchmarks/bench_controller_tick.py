"""CPU cost of one cycle of ``drake-aob run``'s Diagram (the controller half behind its LCM
systems), without the network or the wall clock: the CPU time (of this thread, so that other work on
the machine does not count) that sets the real-time figures.

    python benchmarks/bench_controller_tick.py [--robot probe_arm iiwa14] [--cycles 3000]
        [--profile FILE.prof]

A stand-in on the controller's own ``memq://`` bus publishes a status at the contact pose and a
force reading at the desired force before each cycle (its cost is left out of the figures);
each cycle is the ``Simulator.AdvanceTo`` that ``run`` makes: the bus polled, the messages
decoded, the watchdog, the supervisor, the AOB, the operational-space law and the command's
encoding and publication. Prints per robot the median, p99 and max of the cycle (us), and of
the law's update alone (the same law called on the same inputs). ``--profile`` writes a
cProfile of the cycles of the last robot.
"""

from __future__ import annotations

import argparse
import cProfile
import sys
import time

import numpy as np
from drake import lcmt_force_torque
from pydrake.lcm import DrakeLcm

from drake_aob.hardware.messages import iiwa_status_message
from drake_aob.hardware.processes import Channels
from drake_aob.hardware.realtime import build_controller_process
from drake_aob.hardware.robots import robot_driver
from drake_aob.robots import arm_model
from drake_aob.scenarios.builder import initial_contact, simulated_tissue
from drake_aob.scenarios.scenario import preset
from drake_aob.systems.arm import start_pose


def force_message(force: float, utime: int) -> bytes:
    message = lcmt_force_torque()
    message.timestamp, message.fz = utime, force
    return message.encode()


def measure(robot: str, cycles: int, profile: cProfile.Profile | None) -> dict[str, float]:
    scenario = preset("breathing")
    scenario.arm.model = robot
    driver = robot_driver(robot)
    lcm = DrakeLcm("memq://")
    channels = Channels.of(driver)
    process = build_controller_process(scenario, driver, lcm, channels)
    _, p_WoEo_W = initial_contact(scenario, simulated_tissue(scenario))
    model = arm_model(robot, scenario.arm.tool_frame)
    positions = start_pose(process.side.arm_model, model, p_WoEo_W)
    # A live reading carries noise (the supervisor takes a constant one for a stuck sensor).
    force = scenario.controller.desired_force + 0.02 * np.random.default_rng(1).standard_normal(
        cycles + 1
    )
    T = scenario.sample_period
    simulator = process.simulator
    context = simulator.get_mutable_context()
    state = np.concatenate([positions, np.zeros_like(positions)])
    process.side.set_initial_conditions(context, state)
    lcm.Publish(channels.status, iiwa_status_message(positions, 1))
    lcm.Publish(channels.force, force_message(force[0], 1))
    lcm.HandleSubscriptions(0)
    simulator.Initialize()
    times = []
    for k in range(1, cycles + 1):
        stamp = 1 + k * 1000
        lcm.Publish(channels.status, iiwa_status_message(positions, stamp))
        lcm.Publish(channels.force, force_message(force[k], stamp))
        if profile is not None:
            profile.enable()
        begin = time.thread_time()
        simulator.AdvanceTo(k * T)
        times.append(time.thread_time() - begin)
        if profile is not None:
            profile.disable()
    osc = process.side.controller.systems["osc"]
    law = []
    for _ in range(min(cycles, 1000)):
        begin = time.thread_time()
        osc.initial_state(state, force[0])  # the update's arithmetic, on the same inputs
        law.append(time.thread_time() - begin)
    supervisor = process.side.controller.systems["supervisor"]
    mode = supervisor.GetOutputPort("status").Eval(supervisor.GetMyContextFromRoot(context))[0]
    cycle, update = np.array(times[100:]) * 1e6, np.array(law[100:]) * 1e6
    return {
        "cycle_median": np.median(cycle),
        "cycle_p99": np.percentile(cycle, 99),
        "cycle_max": cycle.max(),
        "law_median": np.median(update),
        "law_p99": np.percentile(update, 99),
        "supervisor_mode": mode,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", nargs="+", default=["probe_arm", "iiwa14"])
    parser.add_argument("--cycles", type=int, default=3000)
    parser.add_argument("--profile", metavar="FILE.prof")
    arguments = parser.parse_args()
    for index, robot in enumerate(arguments.robot):
        last = index == len(arguments.robot) - 1
        profile = cProfile.Profile(time.thread_time) if arguments.profile and last else None
        figures = measure(robot, arguments.cycles, profile)
        print(
            f"{robot:10s} cycle us median/p99/max {figures['cycle_median']:.0f} / "
            f"{figures['cycle_p99']:.0f} / {figures['cycle_max']:.0f}; law update us "
            f"median/p99 {figures['law_median']:.0f} / {figures['law_p99']:.0f} "
            f"(supervisor mode {figures['supervisor_mode']:.0f})"
        )
        if profile is not None:
            profile.dump_stats(arguments.profile)
    return 0


if __name__ == "__main__":
    sys.exit(main())
