"""The adaptation in the running loop (drake_aob.systems.tissue_adaptation) and what it drives:
the AOB and the feed-forward switched to the design it accepts."""

from __future__ import annotations

import math

import numpy as np
import pytest
from drake_reference import ON_REFERENCE_DRAKE
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from drake_aob.cli.simulate import format_metrics
from drake_aob.design.active_observer import (
    aob_parameters,
    carried_estimate,
    held_input_response,
    observability_matrix,
)
from drake_aob.design.adaptation import AdaptedDesigns, EstimateGate, Outcome, TissueAdaptation
from drake_aob.design.motion_feedforward import switched_state
from drake_aob.design.robustness import scaled_tissue
from drake_aob.errors import InvalidParameterError
from drake_aob.kernels import aob as aob_kernel
from drake_aob.kernels import feedforward as feedforward_kernel
from drake_aob.scenarios import experiment
from drake_aob.scenarios.controllers import apply_controller
from drake_aob.scenarios.scenario import Scenario, preset, validate_scenario
from drake_aob.scenarios.stations import build_closed_loop
from drake_aob.studies.design_search import PHANTOM_PLANT, Candidate
from drake_aob.systems.aob_controller import AobForceController, RedesignPolicy
from drake_aob.systems.motion_feedforward import SurfaceMotionFeedforward
from drake_aob.systems.tissue_adaptation import (
    ACCEPTED,
    GAIN_MARGIN,
    LAST_OUTCOME,
    OUTCOME_CODES,
    PHASE_MARGIN,
    REFUSED,
    REFUSED_ESTIMATE,
    WITHHELD,
    TissueAdaptationSystem,
)
from drake_aob.tissue.models import KelvinBoltzmann

#: The periodic AOB with the feed-forward, on the phantom at 1.2 Hz (the identified design's
#: tuning).
DESIGN, FEEDFORWARD = Candidate.of(
    "aob_periodic",
    1e5,
    model_beta_factor=0.8,
    model_alpha_factor=0.9,
    rise_time=0.03,
    qp=1e-10,
    oscillator_covariance_per_hz=1e-8,
).build(PHANTOM_PLANT, {"respiration": 0.2, "heart": 1.2})
NOMINAL = PHANTOM_PLANT.tissue
#: Softer and more viscous than the design tissue: a design for it keeps the criterion.
SOFTER = scaled_tissue(NOMINAL, (1.3, 0.8, 1.1))
PERIOD = 0.1


def shared_designs(**policy) -> AdaptedDesigns:
    # The estimate alone (tolerance 1) keeps the tests fast; the neighbourhood is the policy's.
    policy.setdefault("tolerance", 1.0)
    return AdaptedDesigns(TissueAdaptation.of(DESIGN, FEEDFORWARD, **policy), FEEDFORWARD)


def run_adaptation(designs: AdaptedDesigns, estimate, until: float):
    """The adaptation alone on a constant estimate: its outputs at ``until``."""
    builder = DiagramBuilder()
    source = builder.AddSystem(ConstantVectorSource(np.asarray(estimate, float)))
    system = builder.AddNamedSystem("adaptation", TissueAdaptationSystem(designs, PERIOD))
    builder.Connect(source.get_output_port(), system.GetInputPort("tissue_estimate"))
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(until)
    context = system.GetMyContextFromRoot(simulator.get_context())
    return (
        system.GetOutputPort("tissue_in_use").Eval(context),
        system.GetOutputPort("adaptation_status").Eval(context),
        system.design_in_use(simulator.get_context()),
    )


def run_gated(designs: AdaptedDesigns, estimate, innovation: float, spread, until: float):
    """The adaptation with the default gate on constant estimator outputs: its status and the
    tissue in use at ``until``."""
    builder = DiagramBuilder()
    system = builder.AddSystem(TissueAdaptationSystem(designs, PERIOD, gate=EstimateGate()))
    for port, value in (
        ("tissue_estimate", estimate),
        ("normalised_innovation", [innovation]),
        ("excitation", [0.01, 0.001, 0.01]),
        ("estimate_spread", spread),
    ):
        source = builder.AddSystem(ConstantVectorSource(np.asarray(value, float)))
        builder.Connect(source.get_output_port(), system.GetInputPort(port))
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(until)
    context = system.GetMyContextFromRoot(simulator.get_context())
    return (
        system.GetOutputPort("tissue_in_use").Eval(context),
        system.GetOutputPort("adaptation_status").Eval(context),
    )


def kb(tissue) -> list[float]:
    return [tissue.alpha, tissue.beta, tissue.gamma]


def test_ports_state_and_the_design_in_use_at_the_start():
    designs = shared_designs()
    system = TissueAdaptationSystem(designs, PERIOD)
    assert [system.get_input_port(i).get_name() for i in range(system.num_input_ports())] == [
        "tissue_estimate"
    ]
    assert system.GetOutputPort("tissue_in_use").size() == 3
    context = system.CreateDefaultContext()
    assert context.num_discrete_state_groups() == 1 and context.num_continuous_states() == 0
    np.testing.assert_array_equal(system.GetOutputPort("tissue_in_use").Eval(context), kb(NOMINAL))
    # Until a change is accepted the loop runs the base design and its feed-forward themselves.
    assert system.design_in_use(context).controller is DESIGN
    assert system.design_in_use(context).feedforward is FEEDFORWARD
    status = system.GetOutputPort("adaptation_status").Eval(context)
    assert status[ACCEPTED] == status[REFUSED] == 0 and status[LAST_OUTCOME] == 0
    assert not status[REFUSED_ESTIMATE:].any()
    with pytest.raises(InvalidParameterError, match="adaptation period"):
        TissueAdaptationSystem(designs, 0.0)


def test_the_parameters_not_adapted_stay_the_design_tissues():
    designs = shared_designs()
    builder = DiagramBuilder()
    source = builder.AddSystem(ConstantVectorSource(np.asarray(kb(SOFTER), float)))
    system = builder.AddSystem(TissueAdaptationSystem(designs, PERIOD, adapted=("beta",)))
    builder.Connect(source.get_output_port(), system.GetInputPort("tissue_estimate"))
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(1.5 * PERIOD)
    in_use = system.GetOutputPort("tissue_in_use").Eval(
        system.GetMyContextFromRoot(simulator.get_context())
    )
    np.testing.assert_array_equal(in_use, [NOMINAL.alpha, SOFTER.beta, NOMINAL.gamma])
    with pytest.raises(InvalidParameterError, match="adapted parameters"):
        TissueAdaptationSystem(designs, PERIOD, adapted=("stiffness",))


def test_an_estimate_whose_design_keeps_the_criterion_is_accepted_once():
    designs = shared_designs()
    # Before the first decision (one period in) nothing changes.
    in_use, status, _ = run_adaptation(designs, kb(SOFTER), 0.5 * PERIOD)
    np.testing.assert_array_equal(in_use, kb(NOMINAL))
    in_use, status, design = run_adaptation(designs, kb(SOFTER), 3.5 * PERIOD)
    np.testing.assert_array_equal(in_use, kb(SOFTER))
    # Three decisions: accepted, then the same estimate twice within the dead band.
    assert status[ACCEPTED] == 1 and status[REFUSED] == 0
    assert status[LAST_OUTCOME] == OUTCOME_CODES[Outcome.UNCHANGED]
    assert design is designs.design(SOFTER)
    assert design.controller.plant.tissue == SOFTER and design.feedforward.tissue.beta == (
        pytest.approx(0.8 * SOFTER.beta)
    )
    # The margins reported are the ones the policy checked on the design in use.
    assert status[PHASE_MARGIN] == design.margins.phase_margin_deg
    assert status[GAIN_MARGIN] == design.margins.gain_margin
    assert status[PHASE_MARGIN] >= 30.0 and status[GAIN_MARGIN] >= 2.0


@pytest.mark.parametrize(
    ("policy", "estimate", "reason"),
    [
        ({}, scaled_tissue(NOMINAL, (1.0, 5.0, 1.0)), "outside the trusted"),
        ({"min_phase_margin": 80.0}, SOFTER, "the criterion is PM >= 80 deg"),
    ],
)
def test_an_estimate_below_the_criterion_is_refused_and_reported(policy, estimate, reason):
    designs = shared_designs(**policy)
    in_use, status, design = run_adaptation(designs, kb(estimate), 2.5 * PERIOD)
    np.testing.assert_array_equal(in_use, kb(NOMINAL))
    assert design is designs.initial
    assert status[ACCEPTED] == 0 and status[REFUSED] == 2
    assert status[LAST_OUTCOME] == OUTCOME_CODES[Outcome.REFUSED]
    np.testing.assert_array_equal(status[REFUSED_ESTIMATE:], kb(estimate))
    decision = designs.decide(estimate, design)
    assert decision.outcome is Outcome.REFUSED and reason in decision.reason


@pytest.mark.parametrize(
    ("innovation", "spread"), [(3.0, [0.01, 0.01, 0.01]), (1.0, [0.01, 0.3, 0.01])]
)
def test_the_gate_withholds_an_inconsistent_or_wandering_estimate(innovation, spread):
    """An estimate whose design would keep the criterion is not even proposed while the
    estimator's innovation says it does not explain the force, or while it still wanders."""
    designs = shared_designs()
    system = TissueAdaptationSystem(designs, PERIOD, gate=EstimateGate())
    assert [system.get_input_port(i).get_name() for i in range(system.num_input_ports())] == [
        "tissue_estimate",
        "normalised_innovation",
        "excitation",
        "estimate_spread",
    ]
    in_use, status = run_gated(designs, kb(SOFTER), innovation, spread, 2.5 * PERIOD)
    np.testing.assert_array_equal(in_use, kb(NOMINAL))
    assert status[WITHHELD] == 2 and status[ACCEPTED] == status[REFUSED] == 0
    assert status[LAST_OUTCOME] == OUTCOME_CODES[Outcome.WITHHELD]
    # The same estimate, consistent and settled, is accepted at the first decision.
    in_use, status = run_gated(designs, kb(SOFTER), 1.0, [0.01] * 3, 2.5 * PERIOD)
    np.testing.assert_array_equal(in_use, kb(SOFTER))
    assert status[WITHHELD] == 0 and status[ACCEPTED] == 1


def test_the_shared_designs_decide_as_the_policy_and_make_each_design_once():
    designs = shared_designs(tolerance=1.25)
    policy = designs.policy
    decision = designs.decide(SOFTER, designs.initial)
    expected = policy.decide(SOFTER, designs.initial)
    assert (decision.outcome, decision.reason) == (expected.outcome, expected.reason)
    assert decision.design.margins == expected.design.margins
    assert designs.design(SOFTER) is decision.design is designs.design(kb(SOFTER))
    with pytest.raises(InvalidParameterError, match="feedforward"):
        AdaptedDesigns(policy)


def adaptive_aob(designs: AdaptedDesigns, tissue) -> tuple[AobForceController, object]:
    system = AobForceController(DESIGN, adaptation=designs)
    context = system.CreateDefaultContext()
    for port, value in (("measured_force", [0.9]), ("desired_force", [1.0])):
        system.GetInputPort(port).FixValue(context, value)
    system.GetInputPort("tissue_in_use").FixValue(context, kb(tissue))
    return system, context


def test_the_aob_switches_bumplessly_to_the_design_the_adaptation_checked():
    designs = shared_designs()
    system, context = adaptive_aob(designs, SOFTER)
    n = DESIGN.num_states
    state = context.get_discrete_state_vector().CopyToVector()
    state[: n + 1] = np.random.default_rng(3).normal(0.0, 1e-3, n + 1)
    context.SetDiscreteState(state)
    # The switch sample: the step with the design in use, then the estimate carried to the
    # adapted plant (the same next forces predicted) and shifted so that its law gives the
    # same u.
    stepped = np.empty_like(state)
    aob_kernel.aob_step(aob_parameters(DESIGN), state, 0.9, 1.0, math.nan, True, stepped)
    adapted = designs.design(SOFTER).controller
    switched = system.EvalUniquePeriodicDiscreteUpdate(context).value()
    np.testing.assert_allclose(
        switched[:n], carried_estimate(DESIGN, adapted, stepped[:n], 1.0), rtol=1e-12
    )
    # The next forces predicted under the plant input held (u and the active state) agree.
    p = DESIGN.plant.discrete.num_states

    def forces(design, state):
        held = design.reference_gain * 1.0 - design.feedback_gain @ state[:p]
        discrete = design.plant.discrete
        return observability_matrix(discrete) @ state[:p] + held_input_response(discrete) * held

    np.testing.assert_allclose(forces(adapted, switched), forces(DESIGN, stepped), rtol=1e-9)
    assert switched[n] == stepped[n]
    assert system._tissue_of(switched) == tuple(kb(SOFTER))
    law = adapted.reference_gain * 1.0 - adapted.augmented_feedback @ switched[:n]
    assert law == pytest.approx(stepped[n], rel=1e-9)
    # What the supervisor checks the reading against is the adapted design's prediction.
    assert system.force_prediction(switched) == aob_kernel.force_prediction(
        aob_parameters(adapted), switched
    )
    # The next sample runs the adapted design's own parameters.
    context.SetDiscreteState(switched)
    expected = np.empty_like(switched)
    aob_kernel.aob_step(aob_parameters(adapted), switched, 0.9, 1.0, math.nan, True, expected)
    np.testing.assert_allclose(
        system.EvalUniquePeriodicDiscreteUpdate(context).value(), expected, rtol=1e-12
    )


def test_the_aob_takes_adaptation_or_a_redesign_policy_not_both():
    designs = shared_designs()
    assert AobForceController(DESIGN, adaptation=designs).HasInputPort("tissue_in_use")
    assert not AobForceController(DESIGN).HasInputPort("tissue_in_use")
    with pytest.raises(InvalidParameterError, match="one of the two"):
        AobForceController(DESIGN, RedesignPolicy(), adaptation=designs)
    other = AdaptedDesigns(TissueAdaptation(DESIGN.retuned(), tolerance=1.0))
    with pytest.raises(InvalidParameterError, match="another base design"):
        AobForceController(DESIGN, adaptation=other)
    with pytest.raises(InvalidParameterError, match="AutoDiffXd"):
        AobForceController(DESIGN, adaptation=designs).ToAutoDiffXd()


def settled_feedforward_state(force: float, penetration: float) -> np.ndarray:
    """The feed-forward engaged and at rest under a constant force and tool penetration."""
    state = FEEDFORWARD.initial_state()
    for _ in range(2000):
        new = np.empty_like(state)
        feedforward_kernel.feedforward_sample(
            FEEDFORWARD.parameters, state, force, penetration, new
        )
        state = new
    return state


def test_a_feedforward_switched_at_rest_stays_at_rest():
    softer = shared_designs().design(SOFTER).feedforward
    state = settled_feedforward_state(1.0, 0.003)
    for switched, moves in ((switched_state(FEEDFORWARD, softer, state), False), (state, True)):
        new = np.empty_like(switched)
        feedforward_kernel.feedforward_sample(softer.parameters, switched, 1.0, 0.003, new)
        # Continued: the tracker sees the surface where it was; not continued, a model
        # switch reads as a jump of the surface, and the feed-forward kicks the tool.
        jump = abs(new[feedforward_kernel.FEEDFORWARD])
        assert (jump > 1e-3) if moves else (jump < 1e-9)


def test_the_feedforward_system_runs_the_adapted_feedforward_after_a_switch():
    designs = shared_designs()
    system = SurfaceMotionFeedforward(FEEDFORWARD, designs)
    context = system.CreateDefaultContext()
    size = FEEDFORWARD.initial_state().size
    state = settled_feedforward_state(1.0, 0.003)
    context.SetDiscreteState(np.concatenate([state, kb(NOMINAL)]))
    system.GetInputPort("measured_force").FixValue(context, [1.0])
    system.GetInputPort("tool_tip_state").FixValue(context, [0, 0, -0.003, 0, 0, 0])
    system.GetInputPort("tissue_in_use").FixValue(context, kb(SOFTER))
    updated = system.EvalUniquePeriodicDiscreteUpdate(context).value()
    softer = designs.design(SOFTER).feedforward
    expected = np.empty(size)
    feedforward_kernel.feedforward_sample(
        softer.parameters, switched_state(FEEDFORWARD, softer, state), 1.0, 0.003, expected
    )
    np.testing.assert_allclose(updated[:size], expected, rtol=1e-12)
    np.testing.assert_array_equal(updated[size:], kb(SOFTER))
    with pytest.raises(InvalidParameterError, match="another feed-forward"):
        SurfaceMotionFeedforward(softer, designs)


def adaptive_heart(duration: float) -> Scenario:
    scenario = apply_controller(preset("heart"), "aob_feedforward_adaptive")
    scenario.duration, scenario.metrics_start = duration, 0.5 * duration
    scenario.estimator.adapt_period = 0.25
    scenario.estimator.adapt_parameters = "beta"
    tissue = KelvinBoltzmann.from_parameters(scenario.tissue.parameters)
    scenario.tissue.parameters = scaled_tissue(tissue, (1.0, 0.7, 1.0)).parameters()
    return scenario


def test_the_loop_adapts_the_aob_and_the_feedforward_to_the_estimate_and_reports_it():
    scenario = adaptive_heart(1.3)
    scenario.estimator.adapt_gate = False  # every estimate proposed: the ungated machinery
    loop = build_closed_loop(scenario)
    systems = loop.systems
    adaptation, aob, feedforward = systems["adaptation"], systems["aob"], systems["feedforward"]
    # One set of designs: the adaptation's is the one the AOB and the feed-forward run.
    assert aob.adaptation is adaptation.designs is feedforward.adaptation
    assert not aob.HasInputPort("stiffness_estimate")
    run = experiment.simulate(scenario, loop=loop)
    times, in_use = run.signals["tissue_in_use"]
    _, estimate = run.signals["tissue_estimate"]
    metrics = experiment.compute_metrics(run, None)["adaptation"]
    # The estimate falls towards the softer tissue; the design follows it at the decisions.
    assert metrics["accepted"] >= 1 and metrics["refused"] == 0
    assert in_use[1, -1] < 0.9 * 290.0 and in_use[1, -1] == pytest.approx(estimate[1, -1], rel=0.1)
    # Adapting beta alone: alpha and gamma stay the design's.
    np.testing.assert_array_equal(in_use[[0, 2], -1], [5.0, 0.02])
    assert np.all(in_use[:, times < scenario.estimator.adapt_period] == [[5.0], [290.0], [0.02]])
    assert metrics["worst_phase_margin_deg"] >= 30.0 and metrics["worst_gain_margin"] >= 2.0
    context = loop.diagram.CreateDefaultContext()
    assert adaptation.design_in_use(context).controller is loop.design


def test_a_refused_estimate_is_reported_with_its_reason():
    scenario = adaptive_heart(0.6)
    scenario.estimator.adapt_gate = False
    scenario.estimator.adapt_tolerance = 4.0  # no design keeps the criterion over x0.25-x4
    run = experiment.simulate(scenario)
    metrics = experiment.compute_metrics(run, None)["adaptation"]
    assert metrics["accepted"] == 0 and metrics["refused"] >= 1
    assert (
        "the criterion is PM >= 30 deg" in metrics["last_refusal"]
        or "unstable" in (metrics["last_refusal"])
    )
    text = format_metrics(
        {**experiment.compute_metrics(run, None), "scenario": "heart", "controller_built_from": ""}
    )
    assert "estimates refused" in text and "last refusal" in text


def test_the_gated_loop_reads_the_estimators_consistency_and_says_what_it_withheld():
    """In the loop the gate reads the estimator's own ports: on the heart the estimate of beta
    settles within half a second (its spread below the bound) but 20-30 % above the truth, and
    the force's innovation against the sensor's noise says so: every decision is withheld."""
    scenario = adaptive_heart(1.3)
    loop = build_closed_loop(scenario)
    assert loop.systems["adaptation"].gate == EstimateGate()
    run = experiment.simulate(scenario, loop=loop)
    metrics = experiment.compute_metrics(run, None)
    adaptation = metrics["adaptation"]
    # Decisions at 0.25, 0.5, 0.75, 1.0 and 1.25 s.
    assert adaptation["withheld"] == 5 and adaptation["accepted"] == adaptation["refused"] == 0
    assert metrics["normalised_innovation_final"] > EstimateGate().max_normalised_innovation
    # The estimate of all three parameters, barely excited, grows another Drake's rounding past
    # these figures (as the assembly reference's ill-conditioned cases): on Drake 1.58 the
    # spread settles by 0.86 s and beta ends 9 % above the truth (16 % on 1.51). Held on the
    # reference's Drake.
    if ON_REFERENCE_DRAKE:
        times, spread = run.signals["estimate_spread"]
        assert np.all(spread[1, times > 0.5] < EstimateGate().max_relative_std)
        assert metrics["tissue_estimate_final"]["beta"] > 1.15 * 0.7 * 290.0
    text = format_metrics({**metrics, "scenario": "heart", "controller_built_from": ""})
    assert "5 withheld (not consistent or not converged)" in text


@pytest.mark.parametrize(
    ("settings", "field"),
    [
        ({"parameters": "beta"}, "estimator.adapt"),
        ({"adapt_period": 0.0}, "estimator.adapt_period"),
        ({"adapt_tolerance": 0.9}, "estimator.adapt_tolerance"),
        ({"adapt_parameters": "gamma"}, "estimator.adapt_parameters"),
        ({"adapt_tolerance": 1.0}, "estimator.adapt_tolerance"),
        ({"adapt_max_normalised_innovation": 0.0}, "estimator.adapt_max_normalised_innovation"),
    ],
)
def test_bad_adaptation_settings_name_their_field(settings, field):
    scenario = apply_controller(preset("heart"), "aob_feedforward_adaptive")
    for name, value in settings.items():
        setattr(scenario.estimator, name, value)
    with pytest.raises(InvalidParameterError, match=field):
        validate_scenario(scenario)
