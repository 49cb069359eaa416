"""The fused control sample of ``run`` (drake_aob.hardware.cycle) against the composed
controller station it stands for: the same commands, to the bit, through every supervisor mode."""

from __future__ import annotations

import numpy as np
import pytest
from drake import lcmt_force_torque, lcmt_iiwa_command
from pydrake.lcm import DrakeLcm

from drake_aob.design.safety import ENGAGED, HOLD, MODES, REAPPROACH, RETRACT
from drake_aob.errors import InvalidParameterError
from drake_aob.hardware.cycle import ControllerCycle, fused_cycle_supported, known_rates
from drake_aob.hardware.messages import iiwa_status_message
from drake_aob.hardware.processes import (
    Channels,
    build_controller_diagram,
    command_time,
    load_arm_model,
)
from drake_aob.hardware.robots import robot_driver
from drake_aob.hardware.watchdog import LinkWatchdog
from drake_aob.robots import arm_model
from drake_aob.scenarios.controllers import apply_controller
from drake_aob.scenarios.models import initial_contact, simulated_tissue
from drake_aob.scenarios.scenario import Scenario, preset
from drake_aob.scenarios.stations import make_controller_parts
from drake_aob.systems.arm import start_pose

SAMPLES = 420


def force_message(force: float, utime: int) -> bytes:
    message = lcmt_force_torque()
    message.timestamp, message.fz = utime, force
    return message.encode()


def periodic_scenario(controller: str) -> Scenario:
    """The heart experiment with a periodic ``controller`` on known constant rates (the
    ventilator's setting and a heart rate the robot's side is given)."""
    scenario = apply_controller(preset("heart"), controller)
    scenario.controller.rates.heart_rate, scenario.controller.rates.respiration_rate = 1.2, 0.25
    return scenario


def commands(
    robot: str, cycle: str, feedforward: bool, controller: str | None = None
) -> tuple[np.ndarray, list[int]]:
    """The joint torques the controller's Diagram commands, and the supervisor's mode, over a
    scripted robot: off the tissue, then a noisy contact force on an arm that sways about the
    contact pose, a status dropout (stale link: hold), a force spike (over the limit: retract).
    ``controller``: a periodic one on the heart experiment (:func:`periodic_scenario`), or the
    breathing experiment's AOB."""
    scenario = preset("breathing") if controller is None else periodic_scenario(controller)
    scenario.arm.model = robot
    scenario.controller.feedforward.enabled = feedforward
    driver = robot_driver(robot)
    lcm = DrakeLcm("memq://")
    channels = Channels.of(driver)
    simulator, side = build_controller_diagram(scenario, driver, lcm, channels, cycle=cycle)
    received = []
    lcm.Subscribe(channels.command, received.append)
    _, p_WoEo_W = initial_contact(scenario, simulated_tissue(scenario))
    pose = start_pose(side.arm_model, arm_model(robot, scenario.arm.tool_frame), p_WoEo_W)
    rng = np.random.default_rng(7)
    desired = scenario.controller.desired_force
    force = np.where(np.arange(SAMPLES + 1) < 40, 0.0, desired) + 0.05 * rng.standard_normal(
        SAMPLES + 1
    )
    force[300:304] = 3.0 * scenario.safety.force_limit
    T = scenario.sample_period
    context = simulator.get_mutable_context()
    side.set_initial_conditions(context, np.concatenate([pose, 0.0 * pose]))
    lcm.Publish(channels.status, iiwa_status_message(pose, 1))
    lcm.Publish(channels.force, force_message(force[0], 1))
    lcm.HandleSubscriptions(0)
    simulator.Initialize()
    _, supervisor_status = side.status_readers(context)
    modes = []
    for k in range(1, SAMPLES + 1):
        stamp = 1 + k * 1000
        sway = 2e-3 * np.sin(2 * np.pi * k * T * (1.0 + np.arange(pose.size)))
        if not 180 <= k < 200:  # the status dropout: the watchdog finds the link stale
            lcm.Publish(channels.status, iiwa_status_message(pose + sway, stamp, 10 * sway))
        lcm.Publish(channels.force, force_message(force[k], stamp))
        lcm.HandleSubscriptions(0)  # as run's loop, before the cycle's step
        simulator.AdvanceTo(command_time(k, T))
        modes.append(int(supervisor_status()[0]))
    lcm.HandleSubscriptions(0)  # the last command
    torques = np.array([lcmt_iiwa_command.decode(data).joint_torque for data in received])
    return torques, modes


@pytest.mark.parametrize(
    ("robot", "feedforward", "controller"),
    [
        ("probe_arm", False, None),
        ("probe_arm", True, None),
        ("iiwa14", True, None),
        ("probe_arm", False, "aob_periodic"),
        ("probe_arm", True, "aob_feedforward"),
        ("probe_arm", True, "aob_feedforward_robust"),
        ("iiwa14", True, "aob_feedforward_identified"),
    ],
)
def test_fused_cycle_commands_what_the_composed_half_commands(robot, feedforward, controller):
    composed, composed_modes = commands(robot, "composed", feedforward, controller)
    fused, fused_modes = commands(robot, "fused", feedforward, controller)
    # Every mode of the supervisor was visited, in the same samples.
    assert {REAPPROACH, ENGAGED, HOLD, RETRACT} <= set(composed_modes), [
        MODES[m] for m in set(composed_modes)
    ]
    assert fused_modes == composed_modes
    assert composed.shape == (SAMPLES + 1, 3 if robot == "probe_arm" else 7)
    assert np.abs(composed).max() > 1.0  # the law commands torque, not a held zero
    # The first command (the sample at t = 0, published after the next status came in) the
    # composed side compensates gravity at that newer status, the cycle at its sample's.
    assert np.abs(fused[0] - composed[0]).max() < 1e-3
    # Bit for bit on the 3-DOF arm; on the iiwa the cycle takes the tool tip's velocity from
    # the law's spatial Jacobian, the composed side from the translational one: a rounding
    # apart (7e-15 N m at most here).
    if robot == "probe_arm":
        assert np.array_equal(fused[1:], composed[1:])
    assert np.abs(fused[1:] - composed[1:]).max() < 1e-9


def test_periodic_aob_on_rates_the_robot_does_not_know_is_composed_or_refused():
    # The heart experiment's own rate source is its ECG: a signal the robot does not send.
    scenario = apply_controller(preset("heart"), "aob_feedforward")
    assert known_rates(scenario) is None
    assert known_rates(periodic_scenario("aob_feedforward")).tolist() == [0.25, 1.2]
    driver = robot_driver("probe_arm")
    channels = Channels.of(driver)
    _, side = build_controller_diagram(scenario, driver, DrakeLcm("memq://"), channels)
    assert side.cycle is None
    with pytest.raises(InvalidParameterError, match="known constant rates"):
        build_controller_diagram(scenario, driver, DrakeLcm("memq://"), channels, cycle="fused")


def test_unsupported_controllers_are_composed_or_refused():
    scenario = preset("breathing")
    scenario.estimator.enabled = True  # the on-line estimator: a system the cycle does not run
    driver = robot_driver("probe_arm")
    channels = Channels.of(driver)
    _, side = build_controller_diagram(scenario, driver, DrakeLcm("memq://"), channels)
    assert side.cycle is None and "watchdog" in side.systems
    with pytest.raises(InvalidParameterError, match="controller systems"):
        build_controller_diagram(scenario, driver, DrakeLcm("memq://"), channels, cycle="fused")
    with pytest.raises(InvalidParameterError, match="cycle"):
        build_controller_diagram(scenario, driver, DrakeLcm("memq://"), channels, cycle="fast")


def test_cycle_ports_and_state():
    scenario = preset("breathing")
    plant, _model_owner = load_arm_model(scenario)  # the owner keeps the plant alive
    parts = make_controller_parts(scenario, plant, supervised=True, approach=True)
    assert fused_cycle_supported(parts)
    cycle = ControllerCycle(parts, LinkWatchdog(), plant)
    sizes = {
        cycle.get_output_port(i).get_name(): cycle.get_output_port(i).size()
        for i in range(cycle.num_output_ports())
    }
    assert sizes == {
        "joint_torque": 3,
        "tool_tip_state": 6,
        "link_status": 4,
        "supervisor_status": 2,
        "control": 1,
        "active_state": 1,
    }
    inputs = [cycle.get_input_port(i).get_name() for i in range(cycle.num_input_ports())]
    assert inputs == [
        "arm_state",
        "status_time",
        "force_torque_reading",
        "shutdown",
        "desired_force",
    ]
    context = cycle.CreateDefaultContext()
    assert context.num_continuous_states() == 0 and context.num_discrete_state_groups() == 3
    # The command and the tool tip are their state groups, copied out in C++.
    for name, value in (("joint_torque", [1.0, -2.0, 3.0]), ("tool_tip_state", np.arange(6.0))):
        group = {"joint_torque": 2, "tool_tip_state": 1}[name]
        context.get_mutable_discrete_state(group).SetFromVector(value)
        assert np.array_equal(cycle.GetOutputPort(name).Eval(context), value)
