"""The compiled controller station (drake_aob.systems.compiled_controller): which controllers it
runs, behind which ports, and that the closed loop logs with it what it logs with the composed
station, supervisor transitions, faults, the estimator's re-designs and the periodic AOB's
re-tuning included."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from drake_aob.kernels import periodic, safety
from drake_aob.scenarios.controllers import PERIODIC_CONTROLLERS, apply_controller
from drake_aob.scenarios.experiment import simulate
from drake_aob.scenarios.scenario import preset
from drake_aob.scenarios.sections import RATE_SOURCES
from drake_aob.scenarios.stations import build_closed_loop
from drake_aob.systems.compiled_controller import CompiledController

#: Signals in newtons, held to 1e-9 N; the others to 1e-9 of their own scale (at least 1).
FORCES = ("contact_force", "measured_force", "reading", "tangential_force")
TOLERANCE = 1e-9


def short(scenario, duration: float = 0.3):
    scenario.duration, scenario.metrics_start = duration, 0.0
    return scenario


def compiled_and_composed(scenario):
    """The runs of ``scenario`` with the compiled station and with the composed one."""
    runs = []
    for composed in (False, True):
        loop = build_closed_loop(scenario, composed_controller=composed)
        assert ("compiled_controller" in loop.systems) is not composed
        runs.append(simulate(scenario, loop=loop))
    return runs


def assert_same_logs(compiled, composed) -> None:
    assert sorted(compiled.signals) == sorted(composed.signals)
    for name, (times, rows) in composed.signals.items():
        logged_times, logged = compiled.signals[name]
        np.testing.assert_array_equal(logged_times, times, err_msg=name)
        assert logged.shape == rows.shape, name
        if name == "supervisor_status":
            np.testing.assert_array_equal(logged, rows)  # modes and faults, sample by sample
            continue
        finite = rows[np.isfinite(rows)]
        scale = 1.0 if name in FORCES or finite.size == 0 else max(1.0, np.abs(finite).max())
        np.testing.assert_allclose(logged, rows, rtol=0, atol=TOLERANCE * scale, err_msg=name)


@pytest.mark.parametrize("controller", ["aob", "aob_tuned", "aob_elastic"])
@pytest.mark.parametrize("name", ["static", "breathing", "heart"])
def test_each_preset_logs_with_the_compiled_station_what_it_logs_with_the_composed(
    name, controller
):
    assert_same_logs(*compiled_and_composed(short(apply_controller(preset(name), controller))))


@pytest.mark.parametrize("arm", ["iiwa14", "panda"])
def test_a_redundant_arm_logs_the_same_with_both_stations(arm):
    scenario = short(preset("breathing"), 0.2)
    scenario.arm.model = arm
    compiled, composed = compiled_and_composed(scenario)
    assert {"orientation_error", "null_space_drift"} <= set(compiled.signals)
    assert_same_logs(compiled, composed)


@pytest.mark.parametrize("controller", ["aob", "aob_periodic"])
@pytest.mark.parametrize("fault", ["spike", "dropout", "nan", "stuck", "contact-loss"])
def test_faults_and_the_supervisors_transitions_are_the_same_with_both_stations(fault, controller):
    scenario = short(apply_controller(preset("heart"), controller), 0.6)
    scenario.faults = [f"{fault}:start=0.2"]
    compiled, composed = compiled_and_composed(scenario)
    modes = composed.signals["supervisor_status"][1][0]
    assert np.any(modes != safety.ENGAGED), "the fault moved the supervisor"
    assert_same_logs(compiled, composed)


def test_the_estimators_redesigns_are_the_same_with_both_stations():
    # The benchmark's loop: the on-line beta estimator re-designs the AOB every 0.1 s.
    scenario = short(preset("breathing"), 0.5)
    scenario.estimator.enabled = True
    compiled, composed = compiled_and_composed(scenario)
    assert_same_logs(compiled, composed)
    # The run re-designed: the AOB's beta in use moved from the nominal design's.
    loop = build_closed_loop(scenario)
    context = loop.create_context()
    Simulator(loop.diagram, context).AdvanceTo(scenario.duration)
    system = loop.systems["compiled_controller"]
    aob = system.state_of(system.GetMyContextFromRoot(context), "aob")
    design = system.aob.design
    assert aob[design.num_states + 1] != design.plant.stiffness


def test_the_redesign_of_a_resting_aob_rests_in_the_new_design():
    # Approaching the tissue again through re-design samples (the surface lost): the AOB the
    # supervisor rests is re-designed, then rested in the design now in use, as the composed
    # AOB does.
    scenario = short(preset("breathing"), 1.0)
    scenario.estimator.enabled = True
    scenario.faults = ["contact-loss:start=0.15"]
    loop = build_closed_loop(scenario)
    aob, rested = loop.systems["aob"], []
    rest = aob.rest
    aob.rest = lambda *arguments: rested.append(arguments) or rest(*arguments)
    compiled = simulate(scenario, loop=loop)
    assert rested, "a re-design while resting"
    composed = simulate(scenario, loop=build_closed_loop(scenario, composed_controller=True))
    assert_same_logs(compiled, composed)


def test_the_compiled_station_has_the_composed_stations_ports():
    scenario = short(apply_controller(preset("breathing"), "aob"))
    scenario.estimator.enabled = True
    stations = [
        build_closed_loop(scenario, composed_controller=composed).controller_station.diagram
        for composed in (False, True)
    ]
    for kind in ("input", "output"):
        names = [
            {
                getattr(station, f"get_{kind}_port")(i).get_name()
                for i in range(getattr(station, f"num_{kind}_ports")())
            }
            for station in stations
        ]
        assert names[0] == names[1], kind


def final_aob_state(scenario) -> tuple[np.ndarray, CompiledController]:
    """The compiled station's AOB state at the end of ``scenario``, and the station."""
    loop = build_closed_loop(scenario)
    context = loop.create_context()
    Simulator(loop.diagram, context).AdvanceTo(scenario.duration)
    system = loop.systems["compiled_controller"]
    return system.state_of(system.GetMyContextFromRoot(context), "aob"), system


#: The named periodic controllers the compiled station runs (the adaptive one switches tissue
#: designs: the composed station runs it).
COMPILED_PERIODIC = tuple(c for c in PERIODIC_CONTROLLERS if c != "aob_feedforward_adaptive")


@pytest.mark.parametrize("controller", COMPILED_PERIODIC)
def test_the_periodic_controllers_log_the_same_with_both_stations(controller):
    # The heart preset's ECG moves the heart rate every sample: the phasors are carried and
    # the oscillators turned at rates that are not the gain's.
    assert_same_logs(*compiled_and_composed(short(apply_controller(preset("heart"), controller))))


def rate_step(rates: str, duration: float = 0.45):
    """The heart with a +20 % heart-rate step at 0.15 s, the periodic AOB on ``rates``."""
    scenario = short(apply_controller(preset("heart"), "aob_periodic"), duration)
    scenario.controller.rates = RATE_SOURCES[rates]()
    scenario.motion.heart_rate_steps = [[0.15, 1.44]]
    return scenario


def test_a_rate_step_recomputes_the_gain_and_boosts_the_same_with_both_stations():
    # The synthetic heart's own rate steps at once: the next re-tune sample (0.2 s) finds it
    # 20 % from the gain's rates, recomputes the gain and boosts the oscillators.
    scenario = rate_step("true")
    compiled, composed = compiled_and_composed(scenario)
    assert_same_logs(compiled, composed)
    aob, system = final_aob_state(scenario)
    retune = system.aob.design.num_states + 2
    gains = aob[retune + periodic.GAIN_RATES : retune + periodic.GAIN_RATES + periodic.NUM_RATES]
    assert gains[1] == pytest.approx(1.44), "the gain recomputed at the new heart rate"
    assert aob[retune + periodic.BOOST_END] == pytest.approx(0.2 + 1.5), "boosted at 0.2 s"
    assert aob[retune + periodic.TURNED_RATES + 1] == pytest.approx(1.44), "phasors carried"


@pytest.mark.parametrize(
    ("rates", "feedforward"),
    [("known", False), ("tracked", True), ("tracked", False), ("estimated", False)],
)
def test_the_rate_sources_feed_both_stations_alike(rates, feedforward):
    # known: the ECG's beat-to-beat rate across the step; tracked: the rate tracker on the
    # feed-forward's surface estimate, or on a surface estimator of its own on the safe force
    # (its prior until its windows fill: a change from the design's rates at the first
    # sample, carried and re-tuned); estimated: blind, from the safe force and the command.
    scenario = rate_step(rates)
    if feedforward:
        apply_controller(scenario, "aob_feedforward")
        scenario.controller.rates = RATE_SOURCES[rates]()
    compiled, composed = compiled_and_composed(scenario)
    assert {"respiration_rate", "heart_rate"} <= set(compiled.signals)
    assert_same_logs(compiled, composed)


def test_the_periodic_aobs_redesigns_for_beta_are_the_same_with_both_stations():
    scenario = short(apply_controller(preset("heart"), "aob_periodic"), 0.5)
    scenario.estimator.enabled = True
    assert_same_logs(*compiled_and_composed(scenario))


@pytest.mark.parametrize(
    ("change", "compiled"),
    [
        (lambda s: None, True),
        (lambda s: setattr(s, "implementation", "python"), False),
        (lambda s: apply_controller(s, "aob_periodic"), True),
        (
            lambda s: setattr(
                apply_controller(s, "aob_periodic").controller, "rates", RATE_SOURCES["estimated"]()
            ),
            True,
        ),
        (
            lambda s: setattr(
                apply_controller(s, "aob_periodic").controller, "rates", RATE_SOURCES["tracked"]()
            ),
            True,
        ),
        (lambda s: apply_controller(s, "aob_feedforward_adaptive"), False),
        (lambda s: apply_controller(s, "pi"), False),
        (lambda s: setattr(s.safety, "enabled", False), False),
        (lambda s: setattr(s.estimator, "parameters", "all"), False),
        (lambda s: setattr(s.surface, "friction", 0.1), False),
    ],
    ids=[
        "aob",
        "python",
        "periodic",
        "periodic-blind",
        "periodic-tracked-alone",
        "adaptive",
        "pi",
        "unsupervised",
        "all-parameters",
        "3-D surface",
    ],
)
def test_one_choice_picks_the_compiled_station_where_it_runs_the_controller(change, compiled):
    scenario = short(preset("heart"))
    scenario.estimator.enabled = True
    change(scenario)
    loop = build_closed_loop(scenario)
    assert isinstance(loop.systems.get("compiled_controller"), CompiledController) is compiled
    assert (
        "compiled_controller" not in build_closed_loop(scenario, composed_controller=True).systems
    )
