"""Simulator-based tests of the closed loop (drake_aob.scenarios)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from drake_aob.errors import InvalidDataError, InvalidParameterError
from drake_aob.scenarios import experiment
from drake_aob.scenarios.controllers import apply_controller
from drake_aob.scenarios.experiment import references_in_workers, run_experiment, simulate
from drake_aob.scenarios.scenario import dump_scenario, load_scenario, preset
from drake_aob.scenarios.sections import Off, Recorded
from drake_aob.scenarios.stations import build_closed_loop


def short(name: str, duration: float, metrics_start: float, **changes):
    scenario = preset(name)
    scenario.duration = duration
    scenario.metrics_start = metrics_start
    for key, value in changes.items():
        section, field = key.split("__")
        setattr(getattr(scenario, section), field, value)
    return scenario


def test_static_step_has_no_overshoot_and_no_static_error():
    metrics = run_experiment(short("static", 5.0, 3.0)).metrics
    assert metrics["overshoot_pct"] < 2.0
    assert abs(metrics["steady_state_error_N"]) < 0.01 * 2.0
    assert metrics["compensation_ratio"] is None


def test_unshaped_step_overshoots_as_the_design_predicts():
    # The paper's s = -10 design has a 2.0 % overshoot from the tissue zero -beta/alpha.
    scenario = short(
        "static",
        4.0,
        3.0,
        sensor__noise_std=0.0,
        controller__reference_time_constant=0.0,
        estimator__enabled=False,
    )
    run = run_experiment(scenario)
    assert run.metrics["overshoot_pct"] == pytest.approx(
        run.run.loop.design.metrics.overshoot_pct, abs=0.3
    )


def test_beta_estimate_converges_to_the_simulated_tissue_within_five_percent():
    scenario = short("static", 5.0, 3.0)
    scenario.tissue.parameters = {"alpha": 34.3, "beta": 240.0, "gamma": 0.024}
    run = simulate(scenario)
    times, beta = run.signal("stiffness_estimate")
    assert times[-1] == pytest.approx(5.0, abs=0.011)
    assert beta[-1] == pytest.approx(240.0, rel=0.05)
    # The re-designed controller still holds the force.
    _, force = run.signal("contact_force")
    assert np.mean(force[-1000:]) == pytest.approx(2.0, abs=0.02)


@pytest.mark.slow
def test_moving_tissue_runs_give_a_compensation_ratio_and_breathing_the_better_one():
    ratios = {}
    for name in ("breathing", "heart"):
        result = run_experiment(short(name, 8.0, 3.0))
        metrics = result.metrics
        assert 0.0 < metrics["compensation_ratio"] < 1.0
        assert metrics["force_error_p2p_N_uncontrolled"] > metrics["force_error_p2p_N"] > 0.0
        for run in (result.run, result.reference):
            for _, data in run.signals.values():
                assert np.all(np.isfinite(data))
        ratios[name] = metrics["compensation_ratio"]
    # The AOB amplifies the heartbeat harmonics (2-10 Hz).
    assert ratios["breathing"] > 0.9 > ratios["heart"]


def test_references_go_to_workers_only_when_long_enough_and_a_core_is_free(monkeypatch):
    threshold = experiment.PARALLEL_REFERENCES_MIN_SECONDS
    one = {"uncontrolled": short("breathing", threshold / 2, 1.0)}
    two = {"uncontrolled": short("heart", threshold / 2, 1.0), "paper_aob": preset("heart")}
    two["paper_aob"].duration = threshold / 2
    monkeypatch.setattr(experiment.os, "cpu_count", lambda: 2)
    # This process alone on two cores: a load about 1.
    monkeypatch.setattr(experiment.os, "getloadavg", lambda: (1.4, 1.2, 1.0))
    assert not references_in_workers({})
    assert not references_in_workers(one)
    assert references_in_workers(two)
    # Another job beside it.
    monkeypatch.setattr(experiment.os, "getloadavg", lambda: (1.6, 1.2, 1.0))
    assert not references_in_workers(two)


def test_short_references_run_here_with_parallel_asked_for(monkeypatch):
    def no_workers(workers):
        raise AssertionError(f"{workers} worker processes started for a 2 s reference")

    monkeypatch.setattr(experiment, "process_pool", no_workers)
    scenario = short("breathing", 2.0, 1.0)
    asked = run_experiment(scenario, parallel=True).metrics
    assert _figures(asked) == _figures(run_experiment(scenario).metrics)


@pytest.mark.slow
def test_references_in_workers_give_the_figures_run_here(monkeypatch):
    # Two references: the uncontrolled one and the paper's AOB.
    scenario = apply_controller(short("heart", 2.0, 1.0), "aob_periodic")
    here = run_experiment(scenario).metrics
    monkeypatch.setattr(experiment, "references_in_workers", lambda references: True)
    assert _figures(run_experiment(scenario, parallel=True).metrics) == _figures(here)


def _figures(metrics: dict) -> dict:
    """The metrics but the run's speed."""
    return {key: value for key, value in metrics.items() if key != "realtime_factor"}


@pytest.mark.slow
def test_runs_are_deterministic_per_seed():
    run = simulate(_seeded("breathing", 2.0, 3))
    first = run.signal("contact_force")[1]
    # The cost of a run as the benchmarks state it: CPU seconds in AdvanceTo, one thread.
    assert 0.0 < run.cpu_time <= 1.5 * run.wall_time + 0.05
    again = simulate(_seeded("breathing", 2.0, 3)).signal("contact_force")[1]
    other = simulate(_seeded("breathing", 2.0, 4)).signal("contact_force")[1]
    np.testing.assert_array_equal(first, again)
    assert not np.array_equal(first, other)


def _seeded(name: str, duration: float, seed: int):
    scenario = short(name, duration, 1.0)
    scenario.seed = seed
    return scenario


def test_contact_is_lost_and_regained_without_a_jump():
    # Robot holding its depth (6.9 mm preload) while the surface drops by up to 12 mm.
    scenario = short("breathing", 7.0, 1.0, controller__law=Off(), motion__amplitude=0.012)
    run = simulate(scenario)
    _, force = run.signal("contact_force")
    off = force == 0.0
    assert off.any() and not off.all()
    # The tool leaves and meets the tissue again, later: contact comes back in the run.
    first_loss = int(np.argmax(off))
    assert (~off[first_loss:]).any()
    # No jump: from zero the force grows smoothly (largest one-sample change ~ beta * dz).
    assert np.max(np.abs(np.diff(force))) < 0.02
    assert np.all(force >= 0.0)


def test_model_mismatch_simulates_one_model_and_designs_with_another():
    scenario = short("breathing", 4.0, 2.0)
    scenario.tissue.model = "hunt_crossley"
    scenario.tissue.parameters = {"k": 1.5e3, "lambda": 200.0, "n": 1.26}
    run = simulate(scenario)
    assert run.loop.tissue_model.name == "hunt_crossley"
    _, force = run.signal("contact_force")
    assert np.mean(force[-500:]) == pytest.approx(2.0, abs=0.05)


def test_inhomogeneous_tissue_changes_the_local_stiffness():
    scenario = short("static", 2.0, 1.0, tissue__stiffness_gradient=100.0)
    scenario.arm.tip_xy = [0.30, 0.0]
    loop = build_closed_loop(scenario)
    stiffness_map = loop.systems["tissue"].stiffness_map
    assert stiffness_map(0.30, 0.0) == pytest.approx(1.0)
    assert stiffness_map(0.31, 0.0) == pytest.approx(2.0)


def test_recorded_motion_playback(tmp_path):
    time = np.arange(0.0, 3.0, 0.004)
    path = tmp_path / "motion.csv"
    rows = "\n".join(f"{t:.4f},{3.0 * np.sin(2 * np.pi * 0.5 * t):.5f}" for t in time)
    path.write_text("t,z_mm\n" + rows + "\n")
    scenario = short("heart", 4.0, 2.0)
    scenario.motion = Recorded(file=str(path), lowpass_hz=5.0)
    result = run_experiment(scenario)
    assert 0.0 < result.metrics["compensation_ratio"] < 1.0
    _, surface = result.run.signal("surface_state")
    assert np.ptp(surface) == pytest.approx(6e-3, rel=0.05)


def test_yaml_scenarios_override_presets(tmp_path):
    path = tmp_path / "scenario.yaml"
    path.write_text(
        "duration: 3.0\nsensor: {noise_std: 0.0}\n"
        "tissue: {parameters: {alpha: 5.0, beta: 350.0, gamma: 0.02}}\n"
    )
    scenario = load_scenario(path, defaults=preset("breathing"))
    assert scenario.duration == 3.0 and scenario.sensor.noise_std == 0.0
    assert scenario.tissue.parameters == {"alpha": 5.0, "beta": 350.0, "gamma": 0.02}
    assert scenario.motion.kind == "breathing"
    text = dump_scenario(scenario)
    assert dump_scenario(load_scenario_text(tmp_path, text)) == text


def load_scenario_text(tmp_path, text: str):
    path = tmp_path / "round_trip.yaml"
    path.write_text(text)
    return load_scenario(path)


@pytest.mark.parametrize(
    ("text", "error", "message"),
    [
        ("durration: 3.0\n", InvalidDataError, "durration"),
        ("tissue: {model: ogden}\n", InvalidParameterError, "model"),
        ("controller: {kind: pid}\n", InvalidDataError, "controller.kind"),
        ("controller: {desired_force: -1.0}\n", InvalidParameterError, "desired_force"),
        ("motion: {kind: recorded}\n", InvalidParameterError, "motion.file"),
        ("tissue: {parameters: {k: 1.0}}\n", InvalidParameterError, "tissue.parameters"),
    ],
)
def test_bad_scenarios_are_rejected_naming_the_field(tmp_path, text, error, message):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(error, match=message):
        build_closed_loop(load_scenario(path, defaults=preset("breathing")))


@pytest.mark.parametrize(
    "path", sorted(Path("examples/scenarios").glob("*.yaml")), ids=lambda path: path.stem
)
def test_example_scenarios_load_onto_their_preset_and_build(path):
    # Each file names its command, `drake-aob simulate PRESET --scenario FILE`, in a comment.
    command = re.search(
        r"drake-aob simulate (\w+) --scenario " + re.escape(str(path)), path.read_text()
    )
    assert command, f"{path} does not name its drake-aob simulate command"
    scenario = load_scenario(path, preset(command.group(1)))
    assert dump_scenario(scenario) != dump_scenario(preset(command.group(1)))  # it overrides
    build_closed_loop(scenario)  # and what it overrides builds (a bad field raises)


def test_every_logged_row_is_one_consistent_sample():
    # The AOB replayed on the logged measured force gives the logged control at the same times:
    # u_k sits beside the y_k it was computed from (a logger publishes before the update).
    from drake_aob.design.active_observer import AobController

    scenario = preset("static")
    scenario.duration, scenario.metrics_start = 0.5, 0.0
    scenario.estimator.enabled = False
    scenario.controller.reference_time_constant = 0.0  # r_k = 2 N exactly
    run = simulate(scenario)
    force_times, measured = run.signal("measured_force")
    control_times, control = run.signal("control")
    controller = AobController(run.loop.design)
    replayed = np.array([controller.step(y, 2.0) for y in measured])
    at = np.searchsorted(force_times, control_times)
    np.testing.assert_allclose(force_times[at], control_times, atol=1e-9)
    np.testing.assert_allclose(control, replayed[at], rtol=1e-9, atol=1e-12)
    # Logged every 10 ms from the first publish after t = 0, dated back one period; the initial
    # state (before any update) is not a sample.
    np.testing.assert_allclose(np.diff(control_times), 0.01, atol=1e-12)
    assert control_times[0] == pytest.approx(0.009)


def test_a_meshcat_run_draws_the_arm_and_the_tissue_and_simulates_the_same_loop():
    from pydrake.geometry import StartMeshcat

    scenario = preset("breathing")
    scenario.duration, scenario.metrics_start = 0.3, 0.1
    meshcat = StartMeshcat()
    shown = simulate(scenario, meshcat=meshcat)
    names = {system.get_name() for system in shown.loop.plant_station.diagram.GetSystems()}
    assert {"scene_graph", "tissue_surface_visualizer"} <= names
    assert any("meshcat" in name.lower() for name in names)
    plain = simulate(scenario)
    # The visualizer publishes every 1/64 s, off the 1 ms grid: the integrator's steps split
    # there, which moves the force by about 1e-8 N.
    np.testing.assert_allclose(
        shown.signals["contact_force"][1], plain.signals["contact_force"][1], atol=1e-6
    )


def test_a_diverging_loop_is_a_simulation_error_naming_the_tissue_not_a_system_exit(monkeypatch):
    from drake_aob.scenarios.experiment import SimulationError

    # A tissue 1000 times too stiff, past the plausibility check (which refuses it before any
    # run): the loop diverges until Drake refuses a non-finite state (the composed station's
    # law, on its plant's context) or torque (the compiled station's, on the arm's actuation),
    # which pydrake raises as SystemExit; Drake 1.58 names the generalized force port.
    monkeypatch.setattr(
        "drake_aob.scenarios.scenario.require_plausible_tissue", lambda *_, **__: None
    )
    scenario = preset("breathing")
    scenario.tissue.parameters = {"alpha": 5.0, "beta": 290000.0, "gamma": 0.02}
    scenario.duration, scenario.metrics_start = 1.0, 0.5
    with pytest.raises(SimulationError) as raised:
        run_experiment(scenario)
    message = str(raised.value)
    assert "\n" not in message
    assert re.match(
        r"the simulation failed at t = 0\.\d+ s "
        r"\((SetPositionsAndVelocities|Detected NaN in (the actuation|applied generalized force) "
        r"input port)",
        message,
    )
    assert "the closed loop diverged, the contact force past 50 N from t = 0." in message
    assert "tissue.parameters.beta = 290000 N/m is 1000 times controller.design_tissue.beta" in (
        message
    )
