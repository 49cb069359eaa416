"""CPU cost of one cycle of ``drake-aob run``'s controller, without the network or the wall
clock: the CPU time (of this thread, so that other work on the machine does not count) that
sets the real-time figures.

    python benchmarks/bench_controller_tick.py [--robot probe_arm iiwa14 panda] [--cycles 3000]
        [--cycle loop fused composed] [--breakdown] [--profile FILE.prof]
        [--preset breathing|heart] [--controller NAME] [--heart-rate HZ] [--respiration-rate HZ]

The scenario is the preset's (default breathing) with its controller, or ``--controller``'s
(a periodic AOB on the heart preset runs on known constant rates: ``--heart-rate`` and
``--respiration-rate``, default 1.2 and 0.25 Hz there, as ``run`` takes them).

A stand-in on the controller's own ``memq://`` bus publishes a status of the robot's driver at
the contact pose and a force reading at the desired force before each cycle (its cost is left
out of the figures); each cycle is what ``run`` makes of it: the bus handled, the newest status
and reading decoded, the control sample (the arm's kinematics and dynamics, the watchdog, the
supervisor, the AOB, the law, the command less the driver's gravity) in one compiled call, the
command encoded and published (``--cycle loop``: ``run``'s loop,
:mod:`drake_aob.hardware.sample_loop`). For comparison in the same run, the Diagram ``run``
stepped before it, one ``Simulator.AdvanceTo`` a cycle, with the control sample fused into one
system (``--cycle fused``) or composed as ``simulate`` composes it (``--cycle composed``).
Prints per robot and cycle the median, p99 and max of the cycle (us), the compiled sample's
call alone (``loop``), and the targets (median <= 100 us, p99 <= 300 us a cycle) met or not.
``--profile`` writes a cProfile of the cycles of the last run. ``--breakdown`` prints, per
robot, each Python callback's exclusive CPU time per cycle of a Diagram (its own work and the
C++ of the port evaluations it makes, less the Python callbacks those ran) and what is left:
Drake's step, the C++ systems and the crossings between them (the timing adds about 6 us a
callback: use the cycle figures of a run without it).
"""

from __future__ import annotations

import argparse
import cProfile
import functools
import sys
import time
from collections import Counter

import numpy as np
from drake import lcmt_force_torque
from pydrake.lcm import DrakeLcm
from pydrake.systems.framework import Diagram

from drake_aob.hardware.messages import (
    ForceTorqueSerializer,
    iiwa_status_message,
    panda_status_message,
)
from drake_aob.hardware.processes import Channels, build_controller_diagram, command_time
from drake_aob.hardware.robots import robot_driver
from drake_aob.hardware.sample_loop import build_controller_process
from drake_aob.kernels.warmup import warm_up
from drake_aob.robots import arm_model
from drake_aob.scenarios.controllers import CONTROLLERS, apply_controller
from drake_aob.scenarios.models import initial_contact, simulated_tissue
from drake_aob.scenarios.scenario import preset
from drake_aob.scenarios.sections import PeriodicAob
from drake_aob.systems.arm import start_pose as pose_at


def force_message(force: float, utime: int) -> bytes:
    message = lcmt_force_torque()
    message.timestamp, message.fz = utime, force
    return message.encode()


def _every_system(diagram):
    """The systems of ``diagram`` and of the Diagrams in it (the stations)."""
    for system in diagram.GetSystems():
        yield system
        if isinstance(system, Diagram):
            yield from _every_system(system)


class CallbackTimes:
    """Exclusive CPU time of the Python callbacks (``_calc_*``, ``_update*``, ``Deserialize``)
    of the project's systems, while :attr:`enabled`."""

    def __init__(self) -> None:
        self.seconds: Counter[str] = Counter()
        self.calls: Counter[str] = Counter()
        self.enabled = False
        self._inner: list[float] = []  # time of the nested callbacks, per level

    def wrap_classes(self, diagram) -> None:
        """Wrap the callbacks of the classes of ``diagram``'s Python systems (then build the
        Diagram again: a system binds its callbacks when it is constructed)."""
        classes = {type(system) for system in _every_system(diagram)}
        classes = {c for c in classes if c.__module__.startswith("drake_aob")}
        for cls in classes | {ForceTorqueSerializer}:
            for name, function in list(vars(cls).items()):
                if callable(function) and (
                    name.startswith(("_calc", "_update")) or name == "Deserialize"
                ):
                    setattr(cls, name, self._timed(f"{cls.__name__}.{name}", function))

    def _timed(self, label: str, function):
        @functools.wraps(function)
        def timed(*args, **kwargs):
            if not self.enabled:
                return function(*args, **kwargs)
            begin = time.thread_time()
            self._inner.append(0.0)
            try:
                return function(*args, **kwargs)
            finally:
                spent = time.thread_time() - begin
                self.seconds[label] += spent - self._inner.pop()
                self.calls[label] += 1
                if self._inner:
                    self._inner[-1] += spent

        return timed


#: The targets of a cycle, us (issue 30).
TARGET_MEDIAN, TARGET_P99 = 100.0, 300.0


def status_message(messages: str, positions: np.ndarray, utime: int) -> bytes:
    """A still arm's status in the driver's convention (an iiwa status on the Panda's channel
    aborts Drake's C++ deserializer: its sizes differ)."""
    encode = iiwa_status_message if messages == "iiwa" else panda_status_message
    return encode(positions, utime)


#: The scenario's preset, controller and known rates (``main`` sets them from the flags).
SETUP = {"preset": "breathing", "controller": None, "heart_rate": None, "respiration_rate": None}


def scenario_of(robot: str):
    scenario = preset(SETUP["preset"])
    scenario.arm.model = robot
    if SETUP["controller"] is not None:
        apply_controller(scenario, SETUP["controller"])
    if isinstance(scenario.controller.law, PeriodicAob):
        rates = scenario.controller.rates
        heart, respiration = SETUP["heart_rate"], SETUP["respiration_rate"]
        if SETUP["preset"] == "heart":
            heart = 1.2 if heart is None else heart
            respiration = 0.25 if respiration is None else respiration
        rates.heart_rate = rates.heart_rate if heart is None else heart
        rates.respiration_rate = rates.respiration_rate if respiration is None else respiration
    return scenario


def controller_process(robot: str, cycle: str):
    """The breathing scenario's ``run`` controller for ``robot`` on its own ``memq://`` bus:
    the loop (``cycle="loop"``), or the Diagram it replaced (``"fused"``, ``"composed"``) with
    its Simulator, as ``(simulator, side)``."""
    scenario, driver = scenario_of(robot), robot_driver(robot)
    lcm, channels = DrakeLcm("memq://"), Channels.of(driver)
    if cycle == "loop":
        return build_controller_process(scenario, driver, lcm, channels)
    warm_up()
    return (*build_controller_diagram(scenario, driver, lcm, channels, cycle=cycle), lcm, channels)


def contact_pose(robot: str, scenario, plant):
    _, p_WoEo_W = initial_contact(scenario, simulated_tissue(scenario))
    return pose_at(plant, arm_model(robot, scenario.arm.tool_frame), p_WoEo_W)


def readings(scenario, cycles: int) -> np.ndarray:
    """A live reading carries noise (the supervisor takes a constant one for a stuck sensor)."""
    rng = np.random.default_rng(1)
    return scenario.controller.desired_force + 0.02 * rng.standard_normal(cycles + 1)


def measure_loop(robot: str, cycles: int, profile: cProfile.Profile | None) -> dict[str, float]:
    """``run``'s loop: the cycle as ``run``'s ``_control`` makes it, and the compiled call."""
    process = controller_process(robot, "loop")
    scenario, lcm, channels = process.scenario, process.lcm, process.channels
    positions = contact_pose(robot, scenario, process.arm_model)
    force = readings(scenario, cycles)
    messages = process.driver.messages
    latest: dict[str, bytes] = {}
    for channel in (channels.status, channels.force):
        lcm.Subscribe(channel, lambda data, channel=channel: latest.__setitem__(channel, data))
    lcm.Publish(channels.status, status_message(messages, positions, 1))
    lcm.Publish(channels.force, force_message(force[0], 1))
    lcm.HandleSubscriptions(0)
    process.take_status(latest[channels.status])
    process.take_force(latest[channels.force])
    process.start()
    T = scenario.sample_period
    times, calls = [], []
    for k in range(cycles):
        stamp = 1 + (k + 1) * 1000
        lcm.Publish(channels.status, status_message(messages, positions, stamp))
        lcm.Publish(channels.force, force_message(force[k + 1], stamp))
        if profile is not None:
            profile.enable()
        begin = time.thread_time()
        lcm.HandleSubscriptions(0)
        process.take_status(latest[channels.status])
        process.take_force(latest[channels.force])
        process.step(k * T)
        times.append(time.thread_time() - begin)
        if profile is not None:
            profile.disable()
    state, new = process.state.copy(), np.empty_like(process.state)
    tool_tip, command = np.empty(6), np.empty_like(process.command)
    for k in range(min(cycles, 1000)):
        begin = time.thread_time()
        process.sample(
            state,
            k * T,
            process.arm_state,
            k * T,
            force[k],
            k * T,
            0.0,
            2.0,
            new,
            tool_tip,
            command,
        )
        calls.append(time.thread_time() - begin)
    return figures(times, calls, process.supervisor_status()[0])


def figures(times: list[float], inner: list[float], mode: float) -> dict[str, float]:
    cycle, update = np.array(times[100:]) * 1e6, np.array(inner[100:]) * 1e6
    return {
        "cycle_median": np.median(cycle),
        "cycle_p99": np.percentile(cycle, 99),
        "cycle_max": cycle.max(),
        "cycle_mean": cycle.mean(),
        "inner_median": np.median(update),
        "inner_p99": np.percentile(update, 99),
        "supervisor_mode": mode,
    }


def measure_diagram(
    robot: str,
    cycle_kind: str,
    cycles: int,
    profile: cProfile.Profile | None,
    callbacks: CallbackTimes | None = None,
) -> dict[str, float]:
    """The Diagram ``run`` stepped before its loop: one ``AdvanceTo`` a cycle; the law's
    update (the same law on the same inputs) alone."""
    if callbacks is not None:
        callbacks.wrap_classes(controller_process(robot, cycle_kind)[0].get_system())
    simulator, side, lcm, channels = controller_process(robot, cycle_kind)
    scenario = scenario_of(robot)
    messages = robot_driver(robot).messages
    positions = contact_pose(robot, scenario, side.arm_model)
    force = readings(scenario, cycles)
    T = scenario.sample_period
    context = simulator.get_mutable_context()
    state = np.concatenate([positions, np.zeros_like(positions)])
    side.set_initial_conditions(context, state)
    lcm.Publish(channels.status, status_message(messages, positions, 1))
    lcm.Publish(channels.force, force_message(force[0], 1))
    lcm.HandleSubscriptions(0)
    simulator.Initialize()
    times = []
    for k in range(1, cycles + 1):
        stamp = 1 + k * 1000
        lcm.Publish(channels.status, status_message(messages, positions, stamp))
        lcm.Publish(channels.force, force_message(force[k], stamp))
        if profile is not None:
            profile.enable()
        if callbacks is not None:
            callbacks.enabled = k > 100  # as the figures: the first 100 cycles left out
        begin = time.thread_time()
        # As run's loop: the messages handed to the subscribers, then the cycle's step.
        lcm.HandleSubscriptions(0)
        simulator.AdvanceTo(command_time(k, T))
        side.forward_commands()
        times.append(time.thread_time() - begin)
        if profile is not None:
            profile.disable()
    if callbacks is not None:
        callbacks.enabled = False
    osc = side.controller.systems["osc"]
    law = []
    for _ in range(min(cycles, 1000)):
        begin = time.thread_time()
        osc.initial_state(state, force[0])  # the update's arithmetic, on the same inputs
        law.append(time.thread_time() - begin)
    return figures(times, law, side.status_readers(context)[1]()[0])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", nargs="+", default=["probe_arm", "iiwa14", "panda"])
    parser.add_argument("--cycles", type=int, default=3000)
    parser.add_argument(
        "--cycle", nargs="+", choices=["loop", "fused", "composed"], default=["loop", "fused"]
    )
    parser.add_argument("--profile", metavar="FILE.prof")
    parser.add_argument("--breakdown", action="store_true")
    parser.add_argument("--preset", choices=["breathing", "heart"], default="breathing")
    parser.add_argument("--controller", choices=tuple(CONTROLLERS))
    parser.add_argument("--heart-rate", type=float, metavar="HZ")
    parser.add_argument("--respiration-rate", type=float, metavar="HZ")
    arguments = parser.parse_args()
    for key in SETUP:
        SETUP[key] = getattr(arguments, key)
    controller = scenario_of(arguments.robot[0]).controller
    print(
        f"{arguments.preset}, {controller.name or type(controller.law).__name__}, rates "
        f"{controller.rates}",
        flush=True,
    )
    runs = [(robot, kind) for robot in arguments.robot for kind in arguments.cycle]
    for index, (robot, kind) in enumerate(runs):
        last = index == len(runs) - 1
        profile = cProfile.Profile(time.thread_time) if arguments.profile and last else None
        callbacks = CallbackTimes() if arguments.breakdown and kind != "loop" else None
        if kind == "loop":
            figures = measure_loop(robot, arguments.cycles, profile)
            inner = "compiled sample"
            met = figures["cycle_median"] <= TARGET_MEDIAN and figures["cycle_p99"] <= TARGET_P99
            target = f"; target median <= {TARGET_MEDIAN:.0f} / p99 <= {TARGET_P99:.0f} us: " + (
                "met" if met else "NOT met"
            )
        else:
            figures = measure_diagram(robot, kind, arguments.cycles, profile, callbacks)
            inner, target = "law update", ""
        print(
            f"{robot:10s} {kind:8s} cycle us median/p99/max {figures['cycle_median']:.0f} / "
            f"{figures['cycle_p99']:.0f} / {figures['cycle_max']:.0f}; {inner} us "
            f"median/p99 {figures['inner_median']:.1f} / {figures['inner_p99']:.1f} "
            f"(supervisor mode {figures['supervisor_mode']:.0f}){target}",
            flush=True,
        )
        if callbacks is not None:
            counted = arguments.cycles - 100
            per_cycle = {label: 1e6 * t / counted for label, t in callbacks.seconds.items()}
            for label, us in sorted(per_cycle.items(), key=lambda item: -item[1]):
                calls = callbacks.calls[label] / counted
                print(f"    {label:48s} {us:7.1f} us a cycle ({calls:.1f} calls)")
            python = sum(per_cycle.values())
            print(
                f"    {len(per_cycle)} Python callbacks {python:.0f} us; the rest (Drake's "
                f"step, C++ systems, crossings) {figures['cycle_mean'] - python:.0f} us of "
                f"the mean cycle {figures['cycle_mean']:.0f} us"
            )
        if profile is not None:
            profile.dump_stats(arguments.profile)
    return 0


if __name__ == "__main__":
    sys.exit(main())
