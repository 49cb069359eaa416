"""The control sample against its recorded reference (tests/data/cycle_reference.npz, written
by tests/data/record_cycle_reference.py from the arithmetic before the kernels): the fused
cycle and ``run``'s compiled loop on the same message sequences (link faults and supervisor
transitions included), the composed controller station's LeafSystems update by update, the
laws at random wide states and the supervisor over a random sequence.

Held to: commands within 1e-10 N m, the supervisor's and the watchdog's states and modes
identical, the other states within rounding."""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from drake import lcmt_force_torque, lcmt_iiwa_command, lcmt_panda_command
from drake_reference import ON_REFERENCE_DRAKE
from pydrake.common.value import AbstractValue
from pydrake.lcm import DrakeLcm
from pydrake.systems.framework import BasicVector, PortDataType

from drake_aob.design.safety import SafetyLimits, supervise
from drake_aob.hardware.cycle import ControllerCycle
from drake_aob.hardware.messages import iiwa_status_message, panda_status_message
from drake_aob.hardware.processes import Channels, load_arm_model
from drake_aob.hardware.robots import robot_driver
from drake_aob.hardware.sample_loop import build_controller_process
from drake_aob.hardware.watchdog import LinkWatchdog
from drake_aob.scenarios.controllers import carried
from drake_aob.scenarios.models import initial_contact, simulated_tissue
from drake_aob.scenarios.scenario import preset
from drake_aob.scenarios.sections import LAWS
from drake_aob.scenarios.stations import make_controller_parts
from drake_aob.systems.operational_space import operational_space_law

REFERENCE_FILE = Path(__file__).resolve().parents[1] / "data" / "cycle_reference.npz"
#: The tolerances' factor. Off the reference's Drake another Drake computes the arm's kinematics
#: and dynamics with other rounding, which the closed loop carries on over the sequence: on Drake
#: 1.58 (Python 3.12, numpy 2.5) the commands came within 1.2e-9 N m of the reference's and the
#: AOB's states within 2.6e-11 of their range, so there every rounding tolerance is x100.
STACK = 1.0 if ON_REFERENCE_DRAKE else 100.0
#: N m: how far a command may be from the reference's.
TORQUE_TOLERANCE = 1e-10 * STACK


@cache
def reference() -> tuple[dict, dict]:
    with np.load(REFERENCE_FILE) as data:
        arrays = {key: data[key] for key in data.files}
    return arrays, json.loads(str(arrays.pop("meta")))["cases"]


def case_names(kind: str | None = None, composed: bool = False) -> list[str]:
    cases = reference()[1]
    return [
        name
        for name, meta in cases.items()
        if (kind is None or meta["kind"] == kind) and (not composed or "composed" in meta)
    ]


def scenario_of(meta: dict):
    scenario = preset("breathing")
    scenario.arm.model = meta["robot"]
    # The reference's kinds (aob, aob_elastic) with the preset's AOB settings, as the old
    # ``controller.kind`` gave them.
    scenario.controller.law = carried(scenario.controller.law, LAWS[meta["controller"]])
    scenario.controller.feedforward.enabled = meta["feedforward"]
    return scenario


def posture(robot: str) -> np.ndarray:
    """The arm's start pose and null-space posture the reference ran with (a parameter of the
    law, which later commits may choose otherwise: the Panda's changed after cf91caa)."""
    return reference()[0][f"postures/{robot}"]


def controller_parts(meta: dict):
    """The controller station's parts ``run`` makes for the case (in no Diagram), with the
    reference's posture, the arm model the law computes with and its owner (kept alive)."""
    scenario = scenario_of(meta)
    plant, plant_owner = load_arm_model(scenario)
    parts = make_controller_parts(
        scenario,
        plant,
        supervised=True,
        approach=meta["kind"] == "scripted",
        posture=posture(meta["robot"]),
    )
    return parts, plant_owner, plant, scenario


def assert_close(actual, expected, tolerance, what, scale=None):
    """Equal within ``tolerance`` (times ``max(1, scale)`` entry by entry, where given), NaN
    and infinities where the reference has them."""
    actual, expected = np.asarray(actual, float), np.asarray(expected, float)
    assert actual.shape == expected.shape, what
    same = (actual == expected) | (np.isnan(actual) & np.isnan(expected))
    with np.errstate(invalid="ignore"):
        error = np.where(same, 0.0, np.abs(actual - expected))
    if scale is not None:
        error = error / np.maximum(1.0, scale)
    assert np.all(error <= tolerance), f"{what}: off by {np.max(error):.3g} (> {tolerance:g})"


def layout_slices(layout: list) -> dict[str, slice]:
    slices, begin = {}, 0
    for name, size in layout:
        slices[name] = slice(begin, begin + size)
        begin += size
    return slices


@pytest.mark.parametrize("name", case_names())
def test_the_fused_cycle_commands_what_the_reference_commands(name):
    arrays, cases = reference()
    meta = cases[name]
    prefix = f"{name}/fused/fused"
    parts, _owner, plant, scenario = controller_parts(meta)
    cycle = ControllerCycle(parts, LinkWatchdog(scenario.sample_period), plant)
    inputs, layout = arrays[f"{prefix}/inputs"], meta["fused"]["layouts"]["fused"]
    ports = layout_slices(layout["inputs"])
    context = cycle.CreateDefaultContext()
    cycle.set_initial_conditions(context, inputs[0, ports["arm_state"]])
    initial = arrays[f"{name}/fused/initial/fused_work"]
    law = slice(*layout["slices"]["law"])
    assert_close(context.get_discrete_state(0).get_value()[law], initial[law], 1e-10 * STACK, "law")
    assert_close(
        context.get_discrete_state(2).get_value(),
        arrays[f"{name}/fused/initial/fused_command"],
        TORQUE_TOLERANCE,
        "initial command",
    )
    states = arrays[f"{prefix}/state"]
    kept = states.shape[1]  # the states but the law's
    # The AOB's and the feed-forward's states within rounding of each one's range over the
    # run (an OCF state swings over decades: the filter's rounding scales with its range).
    ranges = np.max(np.abs(np.nan_to_num(states, posinf=0.0, neginf=0.0)), axis=0)
    for k, time in enumerate(arrays[f"{prefix}/time"]):
        context.SetTime(time)
        row = inputs[k]
        for port in ("arm_state", "status_time", "shutdown", "desired_force"):
            cycle.GetInputPort(port).FixValue(context, row[ports[port]])
        reading = BasicVector(row[ports["force_torque_reading"]])
        cycle.GetInputPort("force_torque_reading").FixValue(context, AbstractValue.Make(reading))
        new = cycle.EvalUniquePeriodicDiscreteUpdate(context)
        context.SetDiscreteState(new)
        where = f"{name}, sample {k}"
        assert_close(
            new.get_vector(2).get_value(),
            arrays[f"{prefix}/command"][k],
            TORQUE_TOLERANCE,
            f"command, {where}",
        )
        work = new.get_vector(0).get_value()
        outputs = arrays[f"{prefix}/outputs"][k]
        # The watchdog's and the supervisor's states (their modes, faults, counts, times) to
        # the bit; the AOB's and the feed-forward's within rounding.
        supervisor = slice(*layout["slices"]["supervisor"])
        assert_close(
            work[: supervisor.stop],
            states[k, : supervisor.stop],
            0.0,
            f"watchdog and supervisor, {where}",
        )
        assert_close(
            work[supervisor.stop : kept],
            states[k, supervisor.stop :],
            1e-11 * STACK,
            f"AOB and feed-forward, {where}",
            scale=ranges[supervisor.stop :],
        )
        assert_close(cycle.link_status(context), outputs[:4], 0.0, f"link status, {where}")
        assert_close(cycle.supervisor_status(context), outputs[4:6], 0.0, f"supervisor, {where}")
        assert_close(
            new.get_vector(1).get_value(),
            arrays[f"{prefix}/tool_tip"][k],
            1e-12 * STACK,
            f"tool tip, {where}",
        )


def composed_systems(meta: dict) -> dict:
    """The composed controller station's systems of the case, by the reference's keys (and the
    arm model's owner, to keep alive)."""
    parts, owner, _, scenario = controller_parts(meta)
    systems = {key: parts.systems[key] for key in ("aob", "supervisor", "feedforward")}
    systems["osc" if meta["robot"] == "probe_arm" else "redundant_osc"] = parts.systems["osc"]
    systems["watchdog"] = LinkWatchdog(scenario.sample_period)
    return systems, owner


def fix_inputs(system, context, values: np.ndarray, layout: list, connected: set) -> None:
    for (name, _), part in zip(layout, layout_slices(layout).values(), strict=True):
        port = system.GetInputPort(name)
        if port.get_data_type() == PortDataType.kAbstractValued:
            port.FixValue(context, AbstractValue.Make(BasicVector(values[part])))
        elif name in connected:
            port.FixValue(context, values[part])


def vector_outputs(system, context) -> np.ndarray:
    values = [
        np.asarray(system.get_output_port(i).Eval(context), float).ravel()
        for i in range(system.num_output_ports())
        if system.get_output_port(i).get_data_type() == PortDataType.kVectorValued
    ]
    return np.concatenate(values)


@pytest.mark.parametrize("name", case_names(composed=True))
def test_each_composed_system_updates_as_the_reference(name):
    arrays, cases = reference()
    meta = cases[name]
    systems, _owner = composed_systems(meta)
    layouts = meta["composed"]["layouts"]
    for key, system in systems.items():
        prefix = f"{name}/composed/{key}"
        states = arrays[f"{prefix}/state"]
        before = np.vstack([arrays[f"{name}/composed/initial/{key}"], states[:-1]])
        # Within rounding of each entry's range over the run, as the fused cycle's states.
        ranges, output_ranges = (
            np.max(np.abs(np.nan_to_num(values, posinf=0.0, neginf=0.0)), axis=0)
            for values in (states, arrays[f"{prefix}/outputs"])
        )
        exact = key in ("watchdog", "supervisor")
        inputs, layout = arrays[f"{prefix}/inputs"], layouts[key]["inputs"]
        # An input NaN at every sample was unconnected (a law's surface normal).
        connected = {
            port
            for port, part in layout_slices(layout).items()
            if not np.isnan(inputs[:, part]).all()
        }
        context = system.CreateDefaultContext()
        for k, time in enumerate(arrays[f"{prefix}/time"]):
            context.SetTime(time)
            context.SetDiscreteState(before[k])
            fix_inputs(system, context, inputs[k], layout, connected)
            where = f"{name}, {key}, sample {k}"
            outputs = arrays[f"{prefix}/outputs"][k]
            # The outputs within rounding of the state they read (a torque within 1e-10 N m).
            assert_close(
                vector_outputs(system, context),
                outputs,
                0.0 if exact else 1e-11 * STACK,
                f"outputs, {where}",
                scale=None if exact else output_ranges,
            )
            new = system.EvalUniquePeriodicDiscreteUpdate(context).get_vector(0).get_value()
            assert_close(
                new,
                states[k],
                0.0 if exact else 1e-11 * STACK,
                f"state, {where}",
                scale=None if exact else ranges,
            )


@pytest.mark.parametrize("robot", ["probe_arm", "iiwa14", "panda"])
@pytest.mark.parametrize("mode", ["force", "position"])
def test_the_laws_hold_what_the_reference_held_at_random_wide_states(robot, mode):
    arrays, _ = reference()
    prefix = f"laws/{robot}/{mode}"
    meta = {"robot": robot, "controller": "aob", "feedforward": False}
    scenario = scenario_of(meta)
    _, p_WoEo_W = initial_contact(scenario, simulated_tissue(scenario))
    plant, _owner = load_arm_model(scenario)
    pose = posture(robot)
    law = operational_space_law(plant, 10.0, p_WoEo_W, pose, axis_mode=mode)
    worst = 0.0
    for state, force, normal, expected in zip(
        *(arrays[f"{prefix}/{name}"] for name in ("arm_state", "force", "normal", "held")),
        strict=True,
    ):
        held = law.held_law(state, force) if pose.size == 3 else law.held_law(state, force, normal)
        n = pose.size
        # The torques (tau_0, and b times a command of 1 m/s^2) within 1e-10 N m of the
        # reference's on torques of up to some 1e4 N m (the inverses' rounding): relative to
        # the largest torque at the state; the interval and the angles within rounding.
        scale = max(1.0, np.max(np.abs(expected[: 2 * n])))
        worst = max(worst, np.max(np.abs(held[: 2 * n] - expected[: 2 * n])) / scale)
        assert_close(held[: 2 * n], expected[: 2 * n], 1e-12 * STACK * scale, f"{prefix} torque")
        assert_close(
            held[2 * n :],
            expected[2 * n :],
            1e-9 * STACK,
            f"{prefix} bounds, angles",
            scale=np.abs(expected[2 * n :]),
        )
    assert worst < 1e-12 * STACK


def test_the_supervisor_decides_as_the_reference_over_a_random_sequence():
    arrays, _ = reference()
    limits = SafetyLimits()
    state = limits.initial_state()
    for row, expected, safe, axis in zip(
        *(arrays[f"supervisor/{name}"] for name in ("inputs", "state", "safe", "axis")),
        strict=True,
    ):
        state, force, command = supervise(limits, state, *row, 10.0, 1e-3)
        np.testing.assert_array_equal(state, expected)
        assert (force, command) == (safe, axis)


def scripted_messages(arrays: dict, name: str, driver) -> list[list[tuple[str, bytes]]]:
    """The messages of each cycle of a scripted case, rebuilt from the inputs its cycles saw:
    a status or force message where the subscriber's value changed (the last one in a cycle
    is what a subscriber keeps)."""
    meta = reference()[1][name]
    inputs = arrays[f"{name}/fused/fused/inputs"]
    ports = layout_slices(meta["fused"]["layouts"]["fused"]["inputs"])
    channels = Channels.of(driver)
    cycles, previous = [], None
    for row in inputs:
        messages = []
        if previous is None or not np.array_equal(
            row[: ports["status_time"].stop], previous[: ports["status_time"].stop]
        ):
            q, v = np.split(row[ports["arm_state"]], 2)
            utime = round(row[ports["status_time"]][0] * 1e6)
            messages.append((channels.status, status_message(driver, q, v, utime)))
        reading = ports["force_torque_reading"]
        if previous is None or not np.array_equal(row[reading], previous[reading], equal_nan=True):
            message = lcmt_force_torque()
            message.fz, stamp = row[reading]
            message.timestamp = round(stamp * 1e6)
            messages.append((channels.force, message.encode()))
        cycles.append(messages)
        previous = row
    return cycles


def status_message(driver, q, v, utime) -> bytes:
    message = iiwa_status_message if driver.messages == "iiwa" else panda_status_message
    return message(q, utime, v)


def recorded_desired_force(inputs: np.ndarray, meta: dict, T: float):
    """The desired force of each of the case's samples, as the recorded Diagram's integrator
    computed its reference filter (N, a function of the sample time)."""
    column = inputs[:, layout_slices(meta["fused"]["layouts"]["fused"]["inputs"])["desired_force"]]
    return lambda now: float(column[round(now / T), 0])


# The arms whose start pose is the reference's (run's loop takes the present one; the Panda's
# fused cycle is held to the reference above, with the reference's posture).
@pytest.mark.parametrize("name", ["scripted_probe_arm_aob_ff", "scripted_iiwa14_aob"])
def test_run_publishes_the_reference_commands_on_the_same_messages(name):
    arrays, cases = reference()
    meta = cases[name]
    scenario = scenario_of(meta)
    driver = robot_driver(meta["robot"])
    lcm = DrakeLcm("memq://")
    channels = Channels.of(driver)
    process = build_controller_process(scenario, driver, lcm, channels)
    law = process.sample.law
    if hasattr(law, "posture"):
        # The start pose comes from an inverse kinematics: Drake's rounding.
        assert_close(law.posture, posture(meta["robot"]), 1e-14 * STACK, "posture")
    T = scenario.sample_period
    inputs = arrays[f"{name}/fused/fused/inputs"]
    # run computes the reference filter's exact response at each sample; the recorded
    # Diagram integrated it (RK3), within some 1e-5 N of it: the loop is given the recorded
    # values, so that the commands compare the sample alone.
    desired = recorded_desired_force(inputs, meta, T)
    exact = np.array([process.desired_force(k * T) for k in range(len(inputs))])
    recorded = np.array([desired(k * T) for k in range(len(inputs))])
    assert 0.0 < np.max(np.abs(exact - recorded)) < 1e-5
    process.desired_force = desired
    decode = lcmt_iiwa_command if driver.messages == "iiwa" else lcmt_panda_command
    published = []
    lcm.Subscribe(channels.command, lambda data: published.append(decode.decode(data).joint_torque))
    take = {channels.status: process.take_status, channels.force: process.take_force}
    for k, messages in enumerate(scripted_messages(arrays, name, driver)):
        for channel, data in messages:
            take[channel](data)
        if k == 0:
            process.start()
        if k == meta["shutdown"]:
            process.request_shutdown()
        process.step(k * T)
    lcm.HandleSubscriptions(0)
    assert_close(np.array(published), arrays[f"{name}/fused/fused/command"], TORQUE_TOLERANCE, name)
