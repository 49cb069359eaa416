"""The hardware path: both halves over LCM against the single Diagram, the link watchdog and
the faulty link, start-up and shutdown, the CLI's errors, the LCM log, and (in a private
network namespace) the two real-time processes.

No test puts traffic on the machine's network interfaces: every bus is ``memq://`` except the
two-process test's, which runs inside ``unshare -n`` with only loopback.
"""

from __future__ import annotations

import gc
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from drake import (
    lcmt_force_torque,
    lcmt_iiwa_command,
    lcmt_panda_command,
    lcmt_panda_status,
)
from pydrake.common.value import AbstractValue
from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import BasicVector, DiagramBuilder, EventStatus
from pydrake.systems.lcm import LcmInterfaceSystem

from drake_aob.design.safety import (
    ENGAGED,
    FAULT,
    HOLD,
    MISSING,
    MODE,
    MODES,
    OVER_LIMIT,
    RETRACT,
    SafetyLimits,
)
from drake_aob.errors import InvalidParameterError
from drake_aob.hardware.lcmlog import CONTROLLER_CHANNEL, read_controller_trace, read_lcm_log
from drake_aob.hardware.link import FaultyLink, parse_link_fault
from drake_aob.hardware.messages import (
    ForceTorqueSerializer,
    iiwa_status_message,
    message_utime,
    restamped,
)
from drake_aob.hardware.processes import (
    Channels,
    add_robot_side,
    build_lockstep,
    simulate_lockstep,
)
from drake_aob.hardware.realtime import (
    HOLD_TIME,
    RETRACT_TIME,
    TimingReport,
    build_robot_process,
    run_controller,
)
from drake_aob.hardware.robots import robot_driver
from drake_aob.hardware.sample_loop import build_controller_process
from drake_aob.hardware.watchdog import LinkWatchdog
from drake_aob.scenarios.controllers import apply_controller
from drake_aob.scenarios.experiment import simulate
from drake_aob.scenarios.models import initial_contact, simulated_tissue
from drake_aob.scenarios.scenario import preset
from drake_aob.systems.arm import ArmKinematics, solve_tool_tip_position
from drake_aob.systems.safety_supervisor import SafetySupervisor

ROOT = Path(__file__).resolve().parents[2]
PROBE_ARM = robot_driver("probe_arm")


def short_breathing(duration: float = 0.3, arm: str = "probe_arm"):
    scenario = preset("breathing")
    scenario.arm.model = arm
    scenario.duration, scenario.metrics_start = duration, 0.0
    scenario.safety.enabled = True  # always on in run: the reference supervises too
    return scenario


def run_lockstep(scenario, faults=()):
    driver = robot_driver(scenario.arm.model)
    return simulate_lockstep(scenario, driver, [parse_link_fault(f) for f in faults]).signals


@pytest.mark.parametrize("arm", ["probe_arm", "iiwa14", "panda"])
def test_lockstep_over_memq_follows_the_single_diagram(arm):
    scenario = short_breathing(arm=arm)
    direct_times, direct = simulate(scenario).signal("contact_force")
    logs = run_lockstep(scenario)
    times, force = logs["contact_force"][0], logs["contact_force"][1][0]
    difference = np.abs(np.interp(direct_times, times, force) - direct)
    # The wire adds 2 x 10 us of transport (MESSAGE_LEAD, COMMAND_LAG) and the driver's
    # gravity compensation at the continuous state (the law removes it at the sample): a few
    # tenths of a millinewton (0.27-0.34 mN measured on the probe arm and the iiwa; a command
    # one period late, as published at the sample itself, gave 19-20 mN).
    assert direct.max() > 1.5  # the approach has made contact and the force rose
    assert difference.max() < 2e-3
    settled = direct_times > 0.2
    assert difference[settled].max() < 1e-3
    # Without a link fault the watchdog never fired.
    assert logs["link_status"][1][1, -1] == 0


def periodic_heart(controller: str, arm: str):
    """0.3 s of the heart's motion under a periodic ``controller`` on known constant rates."""
    scenario = apply_controller(preset("heart"), controller)
    scenario.controller.rates.heart_rate, scenario.controller.rates.respiration_rate = 1.2, 0.25
    scenario.arm.model = arm
    scenario.duration, scenario.metrics_start = 0.3, 0.0
    scenario.safety.enabled = True
    return scenario


@pytest.mark.parametrize("arm", ["probe_arm", "iiwa14"])
def test_lockstep_runs_the_periodic_aob_on_known_rates_as_the_single_diagram(arm):
    # The fused cycle (run's sample: the periodic kernels) against simulate's compiled station.
    scenario = periodic_heart("aob_periodic", arm)
    direct_times, direct = simulate(scenario).signal("contact_force")
    logs = simulate_lockstep(scenario, robot_driver(arm), cycle="fused").signals
    times, force = logs["contact_force"][0], logs["contact_force"][1][0]
    difference = np.abs(np.interp(direct_times, times, force) - direct)
    assert direct.max() > 1.0
    # As the breathing loop's (the wire's transport and the driver's gravity compensation).
    assert difference.max() < 2e-3
    assert difference[direct_times > 0.2].max() < 1e-3


def test_lockstep_fused_periodic_feedforward_is_the_composed_half():
    # With the feed-forward on the heart's motion the pair and simulate differ by more than
    # the wire's transport (8 mN here, 15 mN with the plain AOB and the feed-forward: not the
    # periodic AOB's), so the fused cycle is held to the composed half in the same loop.
    scenario = periodic_heart("aob_feedforward", "probe_arm")
    fused, composed = (
        simulate_lockstep(scenario, PROBE_ARM, cycle=cycle).signals
        for cycle in ("fused", "composed")
    )
    assert fused["contact_force"][1].max() > 1.0
    for name in ("contact_force", "supervisor_status", "link_status"):
        np.testing.assert_allclose(fused[name][1], composed[name][1], rtol=0, atol=1e-9)
    direct_times, direct = simulate(scenario).signal("contact_force")
    times, force = fused["contact_force"][0], fused["contact_force"][1][0]
    assert np.abs(np.interp(direct_times, times, force) - direct).max() < 1e-2


def test_lockstep_applies_commands_without_a_step_of_their_own():
    scenario = short_breathing()
    lockstep = build_lockstep(scenario, PROBE_ARM)
    simulator = Simulator(lockstep.diagram, lockstep.create_context())
    ApplySimulatorConfig(scenario.simulator, simulator)

    def carry(context):
        lockstep.pump(context.get_time())
        return EventStatus.Succeeded()

    simulator.set_monitor(carry)
    simulator.Initialize()
    simulator.AdvanceTo(0.02)
    # Per period: up to the messages' lead, the controller's subscribers' update at it, to the
    # sample, to the command's publication just after; the robot's command (a fixed input set
    # by pump) adds no fifth.
    assert simulator.get_num_steps_taken() == 4 * 20


def test_lockstep_dropped_status_makes_the_supervisor_hold():
    scenario = short_breathing()
    logs = run_lockstep(scenario, ["drop-status:start=0.15,duration=0.02"])
    link_times, link = logs["link_status"]
    stale_times = link_times[link[0] == 1]
    assert link[1, -1] == 1 and 0.155 < stale_times[0] < 0.16  # 5 ms after the last status
    status_times, status = logs["supervisor_status"]
    held = status_times[status[0] == HOLD]
    assert held.size and held[0] > stale_times[0]
    assert MODES[int(status[0, -1])] == "engaged"  # back once the link is fresh


def fix_reading(watchdog, context, force: float, stamp: float) -> None:
    """Fix the watchdog's force reading as a subscriber's [fz (N); timestamp (s)]."""
    reading = AbstractValue.Make(BasicVector([force, stamp]))
    watchdog.GetInputPort("force_torque_reading").FixValue(context, reading)


def watchdog_outputs(status_stamps, force_stamps, stale_after=5e-3):
    """The watchdog's (force, link_status) at each 1 ms sample for the given stamp series."""
    watchdog = LinkWatchdog(1e-3, stale_after)
    context = watchdog.CreateDefaultContext()
    watchdog.GetInputPort("shutdown").FixValue(context, [0.0])
    outputs = []
    for k, (status, force) in enumerate(zip(status_stamps, force_stamps, strict=True)):
        context.SetTime(k * 1e-3)
        watchdog.GetInputPort("status_time").FixValue(context, [status])
        fix_reading(watchdog, context, 1.5, force)
        outputs.append(
            (
                watchdog.GetOutputPort("measured_force").Eval(context)[0],
                watchdog.GetOutputPort("link_status").Eval(context).copy(),
            )
        )
        # What ``run`` reads each cycle instead of the port.
        assert watchdog.link_status(context) == outputs[-1][1].tolist()
        updated = watchdog.EvalUniquePeriodicDiscreteUpdate(context)
        context.SetDiscreteState(updated.get_vector().CopyToVector())
    return outputs


def test_watchdog_passes_fresh_samples_and_holds_on_a_frozen_stream():
    fresh = [1.0 + k * 1e-3 for k in range(40)]
    frozen = fresh[:10] + [fresh[9]] * 30  # the force stream freezes at sample 9
    outputs = watchdog_outputs(fresh, frozen)
    assert all(force == 1.5 for force, _ in outputs[:15])
    # Stale once 5 ms have passed without a new force sample (decided at the update of
    # sample 15, read from sample 16 on).
    assert math.isnan(outputs[16][0]) and outputs[16][1][0] == 1.0
    assert outputs[-1][1][1] == 1  # one stale event


def test_watchdog_refuses_out_of_order_stamps():
    status = [1.0 + k * 1e-3 for k in range(20)]
    status[8], status[9] = status[9], status[8]  # two messages swapped
    outputs = watchdog_outputs(status, [1.0 + k * 1e-3 for k in range(20)])
    assert outputs[-1][1][2] == 1  # the older one, after the newer, is refused
    assert all(force == 1.5 for force, _ in outputs)  # a 2 ms gap is not stale


def test_watchdog_shutdown_makes_the_reading_nan():
    watchdog = LinkWatchdog()
    context = watchdog.CreateDefaultContext()
    fix_reading(watchdog, context, 2.0, 1.0)
    watchdog.GetInputPort("status_time").FixValue(context, [1.0])
    watchdog.GetInputPort("shutdown").FixValue(context, [0.0])
    assert watchdog.GetOutputPort("measured_force").Eval(context)[0] == 2.0
    watchdog.GetInputPort("shutdown").FixValue(context, [1.0])
    assert math.isnan(watchdog.GetOutputPort("measured_force").Eval(context)[0])


def forwarded(faults, count=200, period=1e-3):
    """What a FaultyLink forwards of ``count`` status messages numbered 0, 1, ..."""
    sent = []
    link = FaultyLink(
        [parse_link_fault(f) for f in faults],
        {"S": "status", "F": "force"},
        lambda channel, data: sent.append((channel, data)),
        seed=1,
    )
    for k in range(count):
        # Mid-period stamps: no message sits on a fault's boundary.
        link.send("S", k.to_bytes(2, "big"), (k + 0.5) * period)
        link.flush((k + 0.5) * period)
    return [int.from_bytes(data, "big") for _, data in sent]


def test_supervisor_status_read_from_the_state_is_the_status_port():
    supervisor = SafetySupervisor(SafetyLimits(), velocity_gain=10.0)
    context = supervisor.CreateDefaultContext()
    for mode, fault in ((ENGAGED, 0), (HOLD, MISSING), (RETRACT, OVER_LIMIT)):
        # Drake invalidates the outputs when the mutable state is taken, not on each write.
        state = context.get_mutable_discrete_state_vector()
        state.SetAtIndex(MODE, mode)
        state.SetAtIndex(FAULT, fault)
        port = supervisor.GetOutputPort("status").Eval(context).tolist()
        assert supervisor.status(context) == port == [mode, fault]


def test_faulty_link_faults():
    assert forwarded([]) == list(range(200))
    dropped = forwarded(["drop-status:start=0.05,duration=0.01"])
    assert dropped == [k for k in range(200) if not 50 <= k < 60]
    assert forwarded(["drop-force:start=0.05,duration=0.01"]) == list(range(200))
    frozen = forwarded(["freeze-status:start=0.05,duration=0.01"])
    assert frozen[50:60] == [49] * 10 and frozen[60] == 60
    swapped = forwarded(["out-of-order:start=0.05,duration=0.01"])
    assert swapped[50:54] == [51, 50, 53, 52] and sorted(swapped) == list(range(200))
    # A 3 ms delay from 50 ms: messages 50.. leave 3 periods late, none is lost before 197.
    delayed = forwarded(["delay:start=0.05,duration=1,delay=0.003"])
    assert delayed[:50] == list(range(50)) and delayed[50:] == list(range(50, 197))
    half = forwarded(["drop-status:start=0,duration=10,probability=0.5"], count=2000)
    assert 900 < len(half) < 1100 and half == forwarded(
        ["drop-status:start=0,duration=10,probability=0.5"], count=2000
    )


def test_link_fault_errors_name_the_field():
    with pytest.raises(InvalidParameterError, match="drop-status, drop-force"):
        parse_link_fault("drop-everything")
    with pytest.raises(InvalidParameterError, match=r"probability.*0\.0 to 1\.0"):
        parse_link_fault("drop-force:probability=2")


class ReflectingRobot:
    """A robot that answers each command with a status at its pose and a zero force (off the
    tissue), on the controller's own memq bus; records the commands with their times."""

    def __init__(self, lcm: DrakeLcm, positions: np.ndarray):
        self.lcm, self.positions = lcm, positions
        self.commands: list[tuple[float, lcmt_iiwa_command]] = []
        # Objects in the collector's frozen generation at every 25th command: counting them
        # walks the frozen heap (13 ms here), which at every command would be the robot's
        # whole cycle and late answers.
        self.frozen: list[int] = []
        self.first_status = time.perf_counter()
        lcm.Subscribe("IIWA_COMMAND", self._answer)
        self.publish()

    def publish(self):
        utime = round(time.time() * 1e6)
        self.lcm.Publish("IIWA_STATUS", iiwa_status_message(self.positions, utime))
        force = lcmt_force_torque()
        force.timestamp = utime
        self.lcm.Publish("FORCE_TORQUE", force.encode())

    def _answer(self, data: bytes):
        self.commands.append((time.perf_counter(), lcmt_iiwa_command.decode(data)))
        if len(self.commands) % 25 == 1:
            self.frozen.append(gc.get_freeze_count())
        self.publish()


def test_startup_holds_then_approaches_then_retracts(tmp_path):
    scenario = preset("breathing")
    lcm = DrakeLcm("memq://")
    process = build_controller_process(scenario, PROBE_ARM, lcm, Channels.of(PROBE_ARM))
    _, p_WoEo_W = initial_contact(scenario, simulated_tissue(scenario))
    p_WoEo_W[2] += 0.01  # 1 cm above the tissue: it reads no force
    positions = solve_tool_tip_position(process.arm_model, p_WoEo_W)
    robot = ReflectingRobot(lcm, positions)
    log = tmp_path / "run.lcmlog"
    report = run_controller(process, 0.2, retract_time=0.3, log=log).summary()
    times = np.array([t - robot.first_status for t, _ in robot.commands])
    torques = np.array([command.joint_torque for _, command in robot.commands])
    held = np.all(torques == 0.0, axis=1)
    # The pose is held (measured positions, no torque beyond the driver's gravity) for at
    # least 0.25 s from the first status, and only then does the Diagram command.
    assert times[held].min() < 0.1 and times[~held].min() >= HOLD_TIME
    assert np.allclose(robot.commands[0][1].joint_position, positions)
    events = [(e["event"], e.get("mode")) for e in report["events"]]
    # Off the tissue the supervisor approaches; at shutdown the reading is withheld: hold.
    assert events[0] == ("supervisor", "reapproach") and ("supervisor", "hold") in events
    assert report["cycles"] >= 0.5 / scenario.sample_period and not report["interrupted"]
    assert report["compensation_ratio"] is None and report["max_force_N"] == 0.0
    assert report["statuses_answered"] > 0.5 * report["cycles"]
    assert report["cycle"] == "compiled"  # the AOB's control sample in one compiled call
    channels = {channel for _, channel, _ in read_lcm_log(log)}
    assert channels == {"IIWA_STATUS", "IIWA_COMMAND", "FORCE_TORQUE", CONTROLLER_CHANNEL}
    # The controller's own signals, one sample a cycle: off the tissue it reapproaches.
    _, trace = read_controller_trace(log)
    assert trace["measured_force"].size == report["cycles"]
    assert MODES[int(trace["supervisor_mode"][0])] == "reapproach"
    assert np.all(trace["desired_force"] == scenario.controller.desired_force)
    # The heap frozen from the first command on (no full collection scans pydrake's objects in
    # the loop), then thawed; the collections that ran are timed.
    assert len(robot.frozen) >= 10 and min(robot.frozen) > 10_000 and gc.get_freeze_count() == 0
    assert report["gc_collections"] > 0 and report["gc_pause_ms_max"] > 0.0


def test_run_without_status_is_one_line_and_exit_2(run_cli):
    code, out, err = run_cli(
        "run", "--robot", "probe_arm", "--lcm", "memq://", "--status-timeout", "0.2"
    )
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and "IIWA_STATUS" in err and "memq://" in err


def test_run_refuses_an_existing_log(run_cli, tmp_path):
    existing = tmp_path / "old.lcmlog"
    existing.write_bytes(b"kept")
    code, _, err = run_cli(
        "run", "--robot", "probe_arm", "--lcm", "memq://", "--log", str(existing)
    )
    assert code == 2 and "--overwrite" in err and existing.read_bytes() == b"kept"


def test_force_reading_decodes_as_the_generated_decoder():
    serializer = ForceTorqueSerializer()
    rng = np.random.default_rng(4)
    for _ in range(20):
        message = lcmt_force_torque()
        message.timestamp = int(rng.integers(0, 2**62))
        message.fx, message.fy, message.fz, message.tx, message.ty, message.tz = (
            rng.standard_normal(6) * 100.0
        ).tolist()
        value = serializer.CreateDefaultValue()
        serializer.Deserialize(message.encode(), value)
        decoded = lcmt_force_torque.decode(message.encode())
        assert value.get_value().get_value().tolist() == [decoded.fz, decoded.timestamp * 1e-6]
    with pytest.raises(ValueError, match="lcmt_force_torque"):
        serializer.Deserialize(iiwa_status_message(np.zeros(3), 1), value)


def test_force_reading_encodes_as_the_generated_lcm_encoder_does():
    serializer = ForceTorqueSerializer()
    data = serializer.Serialize(AbstractValue.Make(BasicVector([1.625, 1_700_000_000.123456])))
    message = lcmt_force_torque()
    message.timestamp, message.fz = 1_700_000_000_123_456, 1.625
    assert data == message.encode()
    decoded = serializer.CreateDefaultValue()
    serializer.Deserialize(data, decoded)
    assert list(decoded.get_value().get_value()) == [1.625, 1_700_000_000.123456]


def test_restamping_replaces_only_the_utime():
    command = lcmt_panda_command()
    command.utime, command.num_joint_torque, command.joint_torque = 5, 2, [1.5, -2.0]
    data = restamped(command.encode(), 1_700_000_000_123_456)
    assert message_utime(data) == 1_700_000_000_123_456
    decoded = lcmt_panda_command.decode(data)
    assert decoded.utime == 1_700_000_000_123_456 and list(decoded.joint_torque) == [1.5, -2.0]


def test_panda_commands_are_torques_stamped_with_the_wall_clock():
    panda = robot_driver("panda")
    scenario = preset("breathing")
    scenario.arm.model = "panda"
    lcm = DrakeLcm("memq://")
    process = build_controller_process(scenario, panda, lcm, Channels.of(panda))
    commands = []
    lcm.Subscribe("PANDA_COMMAND", lambda data: commands.append(lcmt_panda_command.decode(data)))
    status = lcmt_panda_status()
    status.utime, status.num_joints = round(time.time() * 1e6), 7
    for name in lcmt_panda_status.__slots__[2:10]:
        setattr(status, name, [0.0] * 7)
    status.joint_position = list(process.sample.law.posture)
    force = lcmt_force_torque()
    force.timestamp, force.fz = status.utime, 1.0
    process.take_status(status.encode())
    process.take_force(force.encode())
    process.start()
    for k in range(3):
        process.step(k * scenario.sample_period)
    lcm.HandleSubscriptions(0)
    assert len(commands) == 3
    now = time.time() * 1e6
    for command in commands:
        # Torque mode (PandaControlMode.kTorque), 7 torques, the wall clock's utime (the
        # sample time would be a few ms after the epoch).
        assert command.control_mode_expected == 4 and command.num_joint_torque == 7
        assert command.num_joint_position == 0 and np.all(np.isfinite(command.joint_torque))
        assert abs(command.utime - now) < 5e6
    assert process.status_utime == status.utime


def command_bytes(driver, k: int, n: int) -> bytes:
    """A driver's command numbered ``k``: torques that change every period (N m)."""
    torque = [0.3 * math.sin(0.1 * k + j) for j in range(n)]
    if driver.messages == "iiwa":
        command = lcmt_iiwa_command()
        command.utime, command.num_joints, command.joint_position = k, n, [0.0] * n
        command.num_torques, command.joint_torque = n, torque
    else:
        command = lcmt_panda_command()
        command.utime, command.control_mode_expected = k, 4  # PandaControlMode.kTorque
        command.num_joint_torque, command.joint_torque = n, torque
    return command.encode()


@pytest.mark.parametrize("arm", ["probe_arm", "panda"])
def test_stand_in_applies_commands_as_drakes_subscriber_in_one_step_a_period(arm):
    scenario = preset("breathing")
    scenario.arm.model = arm
    driver, cycles = robot_driver(arm), 40
    channels = Channels.of(driver)
    T = scenario.sample_period
    # The reference: Drake's LcmSubscriberSystem feeding the command receiver.
    bus, builder = DrakeLcm("memq://"), DiagramBuilder()
    builder.AddNamedSystem("lcm_interface", LcmInterfaceSystem(bus))
    side = add_robot_side(
        builder,
        scenario,
        driver,
        bus,
        DrakeLcm("memq://"),
        channels,
        unbounded=True,
        message_lead=0.0,
    )
    reference = Simulator(builder.Build())
    ApplySimulatorConfig(scenario.simulator, reference)
    side.set_initial_conditions(reference.get_mutable_context())
    reference.Initialize()
    lcm = DrakeLcm("memq://")
    # Stamped k us, far off the wall clock: the Panda's command timeout would hold the arm.
    process = build_robot_process(scenario, driver, lcm, channels, expire_commands=False)
    process.side.set_initial_conditions(process.simulator.get_mutable_context())
    process.simulator.Initialize()
    n = side.plant.arm.num_positions()
    for k in range(1, cycles + 1):
        bus.Publish(channels.command, command_bytes(driver, k, n))
        lcm.Publish(channels.command, command_bytes(driver, k, n))
        reference.AdvanceTo(k * T)
        assert process.step(k * T) and process.command.stamp == k * 1e-6
    states = [
        system.plant.arm.GetPositionsAndVelocities(
            system.plant.arm.GetMyContextFromRoot(simulator.get_context())
        )
        for system, simulator in ((side, reference), (process.side, process.simulator))
    ]
    assert np.abs(states[0][n:]).max() > 1e-3  # the torques moved the arm
    np.testing.assert_allclose(states[1], states[0], rtol=0, atol=1e-9)
    # The subscriber's update is a step of its own each period; the fixed input is not.
    assert process.simulator.get_num_steps_taken() == cycles
    assert reference.get_num_steps_taken() == 2 * cycles
    assert not process.step((cycles + 1) * T)  # no new command: none applied


def python_classes(system) -> set[type]:
    """The project's Python classes among ``system``'s subsystems, nested Diagrams included."""
    classes = set()
    for subsystem in system.GetSystems():
        if type(subsystem).__module__.startswith("drake_aob"):
            classes.add(type(subsystem))
        if hasattr(subsystem, "GetSystems"):
            classes |= python_classes(subsystem)
    return classes


@pytest.mark.parametrize("arm", ["probe_arm", "iiwa14", "panda"])
def test_stand_in_runs_its_python_once_a_period_not_at_each_integrator_stage(arm, monkeypatch):
    scenario = preset("breathing")
    scenario.arm.model = arm
    driver = robot_driver(arm)

    def build():
        lcm = DrakeLcm("memq://")
        return build_robot_process(scenario, driver, lcm, Channels.of(driver))

    # Every callback of the project's systems (and of the force message's serializer),
    # counted; wrapped on the classes, then the Diagram built again (a system binds its
    # callbacks when it is made).
    calls: dict[str, int] = {}

    def counted(label, function):
        def count(*args, **kwargs):
            calls[label] = calls.get(label, 0) + 1
            return function(*args, **kwargs)

        return count

    classes = python_classes(build().simulator.get_system()) | {ForceTorqueSerializer}
    for cls in classes:
        for name, function in list(vars(cls).items()):
            callback = name.startswith(("_calc", "_update")) or name in (
                "DoCalcTimeDerivatives",
                "Serialize",
                "sample",
            )
            if callable(function) and callback:
                monkeypatch.setattr(cls, name, counted(f"{cls.__name__}.{name}", function))
    process = build()
    process.start()
    calls.clear()
    periods = 30
    for k in range(1, periods + 1):
        process.step(k * scenario.sample_period)
    # RK3: three derivative evaluations a step, one step a period.
    assert process.simulator.get_num_steps_taken() == periods
    assert calls and max(calls.values()) <= periods, calls


def test_stand_in_motion_and_noise_go_on_past_the_scenario_duration():
    scenario = preset("breathing")
    scenario.duration, scenario.metrics_start = 1.0, 0.5
    process = build_robot_process(scenario, PROBE_ARM, DrakeLcm("memq://"), Channels.of(PROBE_ARM))
    plant = process.side.plant
    disturbance, sensor = plant.systems["disturbance"], plant.systems["sensor"]
    surface, readings = [], []
    for t in (2.0, 2.5):
        context = disturbance.CreateDefaultContext()
        context.SetTime(t)
        surface.append(disturbance.GetOutputPort("surface_state").Eval(context)[0])
        context = sensor.CreateDefaultContext()
        context.SetTime(t)
        sensor.GetInputPort("contact_force").FixValue(context, [1.0])
        readings.append(sensor.GetOutputPort("measured_force").Eval(context)[0])
    nominal = scenario.tissue.surface_height
    expected = [nominal + plant.motion.surface_state(t)[0] for t in (2.0, 2.5)]
    np.testing.assert_allclose(surface, expected, rtol=0, atol=1e-12)
    assert surface[0] != surface[1] and readings[0] != readings[1]


def test_sim_robot_compensation_window_ends_where_the_shutdown_starts():
    from drake_aob.cli.sim_robot import compensation

    scenario = preset("breathing")
    scenario.metrics_start = 0.1
    T, channels = scenario.sample_period, Channels.of(PROBE_ARM)
    ratios, final_forces = [], []
    for retract in (False, True):
        lcm = DrakeLcm("memq://")
        process = build_robot_process(scenario, PROBE_ARM, lcm, channels)
        state = process.start()
        _, _, jacobian = ArmKinematics(process.side.plant.arm).tool_tip(state)
        press = jacobian[2] * -scenario.controller.desired_force  # J^T [0, 0, -f]
        for k in range(1, 701):
            # The last RETRACT_TIME s of commands: off the tissue, or still pressing.
            torque = 0.0 * press if retract and k * T > 0.7 - RETRACT_TIME else press
            command = lcmt_iiwa_command()
            command.utime, command.num_joints = k, 3
            command.joint_position = list(state[:3])
            command.num_torques, command.joint_torque = 3, list(torque)
            lcm.Publish(channels.command, command.encode())
            process.step(k * T)
        report = TimingReport(extra={"first_command_s": T, "last_command_s": 0.7})
        ratios.append(compensation(process, report)["compensation_ratio"])
        log = process.loggers["contact_force"].FindLog(process.simulator.get_context())
        final_forces.append(log.data()[0, -1])
    assert final_forces[0] > 0.5 and final_forces[1] < final_forces[0] - 0.5
    assert ratios[0] is not None and ratios[1] == ratios[0]


def test_sim_robot_reports_no_compensation_where_the_tool_never_touched_the_tissue():
    # 1 cm above the breathing tissue, held: no force control happened, so no ratio (a
    # constant zero force is no "perfect compensation" of the motion it never met).
    from drake_aob.cli.sim_robot import compensation

    scenario = preset("breathing")
    scenario.metrics_start = 0.1
    T, channels = scenario.sample_period, Channels.of(PROBE_ARM)
    lcm = DrakeLcm("memq://")
    process = build_robot_process(scenario, PROBE_ARM, lcm, channels)
    context = process.simulator.get_mutable_context()
    process.side.set_initial_conditions(context)
    _, p_WoEo_W = initial_contact(scenario, simulated_tissue(scenario))
    p_WoEo_W[2] += 0.01
    arm = process.side.plant.arm
    positions = solve_tool_tip_position(arm, p_WoEo_W)
    arm.SetPositions(arm.GetMyMutableContextFromRoot(context), positions)
    process.simulator.Initialize()
    for k in range(1, 701):
        command = lcmt_iiwa_command()
        command.utime, command.num_joints = k, 3
        command.joint_position = list(positions)
        command.num_torques, command.joint_torque = 3, [0.0, 0.0, 0.0]
        lcm.Publish(channels.command, command.encode())
        process.step(k * T)
    report = TimingReport(extra={"first_command_s": T, "last_command_s": 0.7})
    result = compensation(process, report)
    assert result["compensation_ratio"] is None and result["max_force_N"] == 0.0


def namespace_available() -> str | None:
    """None if a private network namespace with multicast on loopback can be made here, or
    the reason it cannot."""
    if shutil.which("unshare") is None or shutil.which("ip") is None:
        return "unshare or ip not installed"
    probe = subprocess.run(
        ["unshare", "-n", "sh", "-c", "ip link set lo up && ip route add 224.0.0.0/4 dev lo"],
        capture_output=True,
        text=True,
    )
    return None if probe.returncode == 0 else f"no private network namespace: {probe.stderr}"


@pytest.mark.slow
@pytest.mark.skipif(namespace_available() is not None, reason=str(namespace_available()))
def test_two_processes_over_udp_multicast_in_a_private_namespace(tmp_path):
    url = "udpm://239.255.76.67:7667?ttl=0"
    command = [sys.executable, "-m", "drake_aob.cli.main"]
    script = (
        "ip link set lo up && ip route add 224.0.0.0/4 dev lo && "
        f"{' '.join(command)} sim-robot --robot probe_arm --lcm '{url}' --json --idle-exit 0.5 "
        f"> {tmp_path}/sim.json & "
        f"{' '.join(command)} run --robot probe_arm --lcm '{url}' --duration 1 --json "
        f"--status-timeout 60 > {tmp_path}/run.json; wait"
    )
    environment = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run(
        ["unshare", "-n", "sh", "-c", script], env=environment, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    run = json.loads((tmp_path / "run.json").read_text())
    robot = json.loads((tmp_path / "sim.json").read_text())
    # The whole sequence over UDP: start-up (the approach), control, shutdown, both processes
    # exiting normally; the stand-in received the commands. Whether the contact is made
    # within the second, and the real-time figures, depend on how busy the machine is: those
    # are the benchmark's (benchmarks/bench_hardware.py), not a pass/fail matter.
    assert run["events"][0]["mode"] == "reapproach" and not run["interrupted"]
    assert run["cycles"] >= 1000 and run["statuses_answered"] > 0
    assert robot["cycles"] > 0 and robot["latency_ms_median"] is not None
    # A run shorter than the metrics window has no compensation ratio, but its largest force.
    assert robot["compensation_ratio"] is None and robot["max_force_N"] >= 0.0


#: Inside a private namespace: a receiver subscribes as ``run`` does, another process publishes
#: one period's messages back to back while the receiver is busy, then the receiver handles
#: the bus once and prints the channels its handler saw.
PERIOD_BURST = """
import subprocess, sys, time
from pydrake.lcm import DrakeLcm
from drake_aob.hardware.processes import Channels
from drake_aob.hardware.sample_loop import subscribe_link
url = sys.argv[1]
lcm, seen = DrakeLcm(url), []
channels = Channels("STATUS", "COMMAND", "FORCE")
subscribe_link(lcm, channels, lambda channel, _: seen.append(channel), command=True)
publish = "from pydrake.lcm import DrakeLcm; lcm = DrakeLcm(%r); " % url
publish += "[lcm.Publish(c, bytes(64)) for c in ('STATUS', 'FORCE', 'COMMAND')]"
subprocess.run([sys.executable, "-c", publish], check=True)
time.sleep(0.2)  # busy: the messages are in before the next handle
lcm.HandleSubscriptions(0)
print(" ".join(sorted(seen)))
"""


@pytest.mark.slow
@pytest.mark.skipif(namespace_available() is not None, reason=str(namespace_available()))
def test_a_period_s_status_and_force_over_udp_both_reach_the_controller(tmp_path):
    # On UDP a DrakeLcm subscription keeps one message between two handles: one subscription
    # for all channels saw the status and lost the force sent with it (and the controller,
    # waiting for the force, ran every second period). memq:// keeps every message, so this
    # runs over UDP multicast in a namespace with only loopback.
    url = "udpm://239.255.76.67:7667?ttl=0"
    (tmp_path / "burst.py").write_text(PERIOD_BURST)
    script = (
        "ip link set lo up && ip route add 224.0.0.0/4 dev lo && "
        f"{sys.executable} {tmp_path}/burst.py '{url}'"
    )
    done = subprocess.run(
        ["unshare", "-n", "sh", "-c", script],
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["COMMAND", "FORCE", "STATUS"]


def _catches(status: Path, number: int) -> bool:
    for line in status.read_text().splitlines():
        if line.startswith("SigCgt:"):
            return bool(int(line.split()[1], 16) >> (number - 1) & 1)
    return False


def test_sim_robot_exits_143_on_sigterm():
    command = [sys.executable, "-m", "drake_aob.cli.main", "sim-robot", "--robot", "probe_arm"]
    robot = subprocess.Popen(
        [*command, "--lcm", "memq://", "--duration", "600", "--json"],
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        # SIGTERM is the CLI's to handle once it has installed its handler (before, Python's
        # default would end the process with -15, which is not what is tested): the kernel
        # lists the signals a process catches in SigCgt.
        status = Path(f"/proc/{robot.pid}/status")
        deadline = time.monotonic() + 60.0
        while not _catches(status, signal.SIGTERM):
            assert time.monotonic() < deadline and robot.poll() is None
            time.sleep(0.05)
        time.sleep(1.0)
        robot.terminate()
        out, err = robot.communicate(timeout=60)
    finally:
        robot.kill()
    assert robot.returncode == 143, err
    assert "Traceback" not in err
    if out:  # stopped in its loop: the report, marked interrupted
        assert json.loads(out)["interrupted"] is True
    else:  # stopped while building: one line
        assert err.count("\n") == 1 and "interrupted" in err
