"""run's loop without a Diagram (drake_aob.hardware.sample_loop): its codecs against Drake's
generated ones, its sample against the fused cycle's on the same inputs, its reference filter,
the controllers it refuses, and ``run --warm-up``. (Its commands against the recorded
reference: tests/test_kernels_reference.py; its start-up and shutdown: tests/test_hardware.py.)"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from drake import (
    lcmt_force_torque,
    lcmt_iiwa_command,
    lcmt_iiwa_status,
    lcmt_panda_command,
    lcmt_panda_status,
)
from pydrake.lcm import DrakeLcm

from drake_aob.design.safety import ENGAGED, HOLD, REAPPROACH, RETRACT
from drake_aob.errors import InvalidParameterError
from drake_aob.hardware.cycle import known_rates
from drake_aob.hardware.messages import iiwa_status_message, panda_status_message
from drake_aob.hardware.processes import Channels
from drake_aob.hardware.robots import robot_driver
from drake_aob.hardware.sample_loop import (
    MessageError,
    StatusCodec,
    build_controller_process,
    read_force,
    reference_force,
)
from drake_aob.scenarios.controllers import apply_controller
from drake_aob.scenarios.models import (
    initial_contact,
    reference_time_constant,
    simulated_tissue,
)
from drake_aob.scenarios.scenario import Scenario, preset
from drake_aob.systems.arm import solve_tool_tip_position


@pytest.mark.parametrize("messages", ["iiwa", "panda"])
def test_status_decodes_as_the_generated_decoder(messages):
    rng = np.random.default_rng(2)
    codec = StatusCodec(messages, 7)
    for _ in range(10):
        q, v = rng.standard_normal(7), rng.standard_normal(7)
        utime = int(rng.integers(0, 2**62))
        if messages == "iiwa":
            data = iiwa_status_message(q, utime, v)
            decoded = lcmt_iiwa_status.decode(data)
            expected = [*decoded.joint_position_measured, *decoded.joint_velocity_estimated]
        else:
            status = lcmt_panda_status.decode(panda_status_message(q, utime, v))
            # Other arrays nonzero: the codec reads the right ones.
            status.joint_position_desired = list(rng.standard_normal(7))
            status.joint_velocity_desired = list(rng.standard_normal(7))
            data = status.encode()
            expected = [*status.joint_position, *status.joint_velocity]
        arm_state = np.empty(14)
        assert codec.read_status(data, arm_state) == utime
        assert arm_state.tolist() == expected
    with pytest.raises(MessageError, match="6 joints, the arm 7"):
        codec.read_status(
            (iiwa_status_message if messages == "iiwa" else panda_status_message)(np.zeros(6), 1),
            arm_state,
        )
    with pytest.raises(MessageError, match="status"):
        codec.read_status(lcmt_force_torque().encode(), arm_state)


@pytest.mark.parametrize("messages", ["iiwa", "panda"])
def test_command_encodes_as_the_generated_encoder(messages):
    rng = np.random.default_rng(3)
    codec = StatusCodec(messages, 7)
    for _ in range(5):
        q, tau, utime = rng.standard_normal(7), rng.standard_normal(7), int(rng.integers(2**62))
        if messages == "iiwa":
            command = lcmt_iiwa_command()
            command.utime, command.num_joints, command.joint_position = utime, 7, list(q)
            command.num_torques, command.joint_torque = 7, list(tau)
        else:
            command = lcmt_panda_command()
            command.utime, command.control_mode_expected = utime, 4  # kTorque
            command.num_joint_torque, command.joint_torque = 7, list(tau)
        assert codec.command(utime, q, tau) == command.encode()


def test_force_reading_decodes_as_the_generated_decoder():
    message = lcmt_force_torque()
    message.timestamp, message.fx, message.fz, message.tz = 1_700_000_000_123_456, 3.0, 1.625, 2.0
    assert read_force(message.encode()) == (1.625, 1_700_000_000.123456)
    with pytest.raises(MessageError, match="lcmt_force_torque"):
        read_force(iiwa_status_message(np.zeros(3), 1))


def test_reference_force_is_the_filters_exact_response():
    scenario = preset("breathing")
    force = reference_force(scenario)
    r = scenario.controller.desired_force
    assert force(0.0) == 0.0 and force(10.0) == pytest.approx(r, abs=1e-12)
    # A first-order step response: after one time constant, 1 - 1/e of the way.
    tau = reference_time_constant(scenario)
    assert tau > 0.0
    assert force(tau) == pytest.approx(r * (1.0 - math.exp(-1.0)), rel=1e-15)
    scenario.controller.reference_time_constant = 0.0
    assert reference_force(scenario)(0.0) == r


def periodic_scenario(controller: str) -> Scenario:
    """The heart experiment with a periodic ``controller`` on known constant rates."""
    scenario = apply_controller(preset("heart"), controller)
    scenario.controller.rates.heart_rate, scenario.controller.rates.respiration_rate = 1.2, 0.25
    return scenario


@pytest.mark.parametrize(
    ("robot", "controller"),
    [
        ("probe_arm", None),
        ("iiwa14", None),
        ("probe_arm", "aob_feedforward"),
        ("iiwa14", "aob_feedforward"),
        ("iiwa14", "aob_periodic"),
    ],
)
def test_a_sample_of_the_loop_is_the_fused_cycles(robot, controller):
    """The loop (arm kernel) and the fused cycle (the plant's terms) on the same inputs, sample
    by sample: the same commands to rounding, the same modes; a periodic AOB on constant
    rates designs nothing inside the loop (its one design looked up at start)."""
    from drake_aob.hardware.cycle import CompiledSample
    from drake_aob.hardware.watchdog import LinkWatchdog

    scenario = preset("breathing") if controller is None else periodic_scenario(controller)
    scenario.arm.model = robot
    driver = robot_driver(robot)
    process = build_controller_process(scenario, driver, DrakeLcm("memq://"), Channels.of(driver))
    assert process.sample.periodic == (controller is not None)
    plant = CompiledSample(
        process.sample.parts,
        LinkWatchdog(scenario.sample_period),
        process.arm_model,
        rates=known_rates(scenario),
        compiled_arm=False,
    )
    _, p_WoEo_W = initial_contact(scenario, simulated_tissue(scenario))
    q = (
        solve_tool_tip_position(process.arm_model, p_WoEo_W)
        if robot == "probe_arm"
        else (process.sample.law.posture)
    )
    n = len(q)
    rng = np.random.default_rng(5)
    arm_state = np.concatenate([q, np.zeros(n)])
    states = [sample.initial_state(arm_state)[0] for sample in (process.sample, plant)]
    aob = process.sample.aob
    designs = aob._cached_design.cache_info().misses
    lookups = aob._cached_step_parameters.cache_info().misses
    commands = np.empty((2, n))
    modes = set()
    status_stamp = 0.0
    for k in range(420):
        now = k * scenario.sample_period
        arm_state[n:] = 0.01 * rng.standard_normal(n)
        # Off the tissue, then in contact; a status dropout (stale link: hold), a force spike
        # (over the limit: retract).
        force = (0.0 if k < 40 else 2.0) + 0.05 * rng.standard_normal()
        force = 3.0 * scenario.safety.force_limit if 300 <= k < 304 else force
        status_stamp = status_stamp if 180 <= k < 200 else now
        for i, sample in enumerate((process.sample, plant)):
            new = np.empty_like(states[i])
            sample(
                *(states[i], now, arm_state, status_stamp, force, now, 0.0, 2.0),
                *(new, np.empty(6), commands[i]),
            )
            states[i] = new
        assert np.max(np.abs(commands[0] - commands[1])) < 1e-9
        status = process.sample.supervisor_status(states[0])
        assert status == plant.supervisor_status(states[1])
        assert process.sample.link_status(states[0]) == plant.link_status(states[1])
        modes.add(int(status[0]))
    assert {REAPPROACH, ENGAGED, HOLD, RETRACT} <= modes, modes
    # Four re-tune checks (every 0.1 s) and no design, no new parameters: the gain's rates
    # are the constants'.
    assert aob._cached_design.cache_info().misses == designs
    assert aob._cached_step_parameters.cache_info().misses == lookups
    if controller is not None:
        # The gain's rates, the design's (to its rounding), and the rates turned at.
        aob_state = states[0][process.sample.slices["aob"]]
        np.testing.assert_allclose(aob_state[-5:-3], [0.25, 1.2], rtol=1e-15)
        assert aob_state[-3:-1].tolist() == [0.25, 1.2]


@pytest.mark.parametrize("controller", ["pi", "impedance", "off"])
def test_run_refuses_a_controller_it_does_not_compile_naming_the_ones_it_does(controller):
    scenario = apply_controller(preset("breathing"), controller)
    driver = robot_driver("probe_arm")
    with pytest.raises(InvalidParameterError, match=f"controller='{controller}") as error:
        build_controller_process(scenario, driver, DrakeLcm("memq://"), Channels.of(driver))
    # The AOBs, the periodic ones on the breathing experiment's known rates (its frequency,
    # the heart's nominal rate); not the baselines.
    names = str(error.value).split("compiled: ")[1].split(" (")[0].split(", ")
    assert names == [
        "aob",
        "aob_tuned",
        "aob_periodic",
        "aob_feedforward",
        "aob_feedforward_robust",
        "aob_feedforward_identified",
        "aob_feedforward_adaptive",
        "aob_elastic",
    ]


@pytest.mark.parametrize("rates", ["ecg", "tracked", "blind", "true"])
def test_run_refuses_a_periodic_aob_on_rates_the_robot_does_not_know(rates):
    from drake_aob.scenarios.sections import EstimatedRates, KnownRates, TrackedRates, TrueRates

    scenario = apply_controller(preset("heart"), "aob_feedforward")
    source = {"ecg": KnownRates, "tracked": TrackedRates, "blind": EstimatedRates}
    scenario.controller.rates = source.get(rates, TrueRates)()
    driver = robot_driver("probe_arm")
    with pytest.raises(InvalidParameterError, match="known constant rates") as error:
        build_controller_process(scenario, driver, DrakeLcm("memq://"), Channels.of(driver))
    # On the heart experiment (its ECG): the AOBs that need no rates.
    assert "compiled: aob, aob_tuned, aob_elastic (" in str(error.value)


def test_run_refuses_the_on_line_estimator():
    scenario = preset("breathing")
    scenario.estimator.enabled = True
    driver = robot_driver("probe_arm")
    with pytest.raises(InvalidParameterError, match="on-line estimator"):
        build_controller_process(scenario, driver, DrakeLcm("memq://"), Channels.of(driver))


def test_run_on_the_command_line_refuses_in_one_line(run_cli, tmp_path):
    scenario = tmp_path / "pi.yaml"
    scenario.write_text("controller:\n  law: !Pi {}\n")
    code, out, err = run_cli(
        "run", "--robot", "probe_arm", "--lcm", "memq://", "--scenario", str(scenario)
    )
    assert code == 2 and out == "" and err.count("\n") == 1
    assert "aob, aob_tuned, aob_periodic, aob_feedforward," in err


def test_run_on_the_command_line_refuses_an_ecg_and_takes_constant_rates(run_cli):
    # The heart experiment's rates come from its ECG, which the robot does not send.
    arguments = ("run", "--robot", "probe_arm", "--lcm", "memq://", "--experiment", "heart")
    code, out, err = run_cli(*arguments, "--controller", "aob_feedforward")
    assert code == 2 and out == "" and err.count("\n") == 1
    assert "known constant rates: --heart-rate and --respiration-rate" in err
    # Constant rates: the controller is built, and waits for a status that never comes.
    rates = ("--heart-rate", "1.2", "--respiration-rate", "0.25", "--status-timeout", "0.05")
    code, out, err = run_cli(*arguments, "--controller", "aob_feedforward", *rates)
    assert code == 2 and "status" in err and "known constant rates" not in err


def test_run_warm_up_reports_the_kernels_and_exits(run_cli):
    code, out, err = run_cli("run", "--warm-up", "--json")
    assert code == 0, err
    summary = json.loads(out)
    assert summary["kernels"] > 20 and summary["kernels_s"] >= 0.0
    assert summary["import_s"] >= 0.0
    code, out, _ = run_cli("run", "--warm-up")
    assert code == 0 and "kernels compiled or loaded from the cache" in out


def test_run_without_robot_is_one_line_and_exit_2(run_cli):
    code, out, err = run_cli("run", "--lcm", "memq://")
    assert code == 2 and out == "" and err.count("\n") == 1 and "--robot" in err
