"""The parts Drake's C++ systems carry (``Scenario.implementation = "compiled"``) against their
Python references: the symbolic tissue contact, the sampled surface motion and sensor."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from drake_aob.errors import InvalidParameterError
from drake_aob.motion import Breathing, HeartMotion
from drake_aob.robots import ARMS
from drake_aob.scenarios import experiment
from drake_aob.scenarios.scenario import preset
from drake_aob.scenarios.stations import build_closed_loop
from drake_aob.systems.arm import PROBE_DOWN_CONFIGURATION, ArmKinematics, add_arm, add_probe_arm
from drake_aob.systems.disturbance import (
    DisturbanceSource,
    SampledDisturbance,
    SinusoidalDisturbance,
)
from drake_aob.systems.force_sensor import (
    ForceSensor,
    SampledForceSensor,
    sensor_noise,
    sensor_noise_samples,
)
from drake_aob.systems.symbolic_tissue_contact import (
    SymbolicTissueContact,
    ToolTipSampler,
    supports_symbolic_contact,
)
from drake_aob.systems.tissue_contact import TissueContactForce
from drake_aob.tissue.models import (
    Elastic,
    Fractional,
    HuntCrossley,
    KelvinBoltzmann,
    KelvinVoigt,
    Maxwell,
    Prony,
)

CONTACT_OUTPUTS = ("contact_force", "generalized_contact_force", "tool_tip_state", "deformation")


@pytest.fixture(scope="module")
def arm():
    return add_probe_arm(DiagramBuilder())


def contact_outputs(system, arm_state, surface_state, tissue_state) -> np.ndarray:
    """The outputs and the tissue state's derivative (the placeholders' states: zero)."""
    context = system.CreateDefaultContext()
    system.GetInputPort("arm_state").FixValue(context, arm_state)
    system.GetInputPort("surface_state").FixValue(context, surface_state)
    if system.num_continuous_states():
        state = np.zeros(system.num_continuous_states())
        state[: len(tissue_state)] = tissue_state
        context.SetContinuousState(state)
    outputs = [system.GetOutputPort(name).Eval(context) for name in CONTACT_OUTPUTS]
    derivative = system.EvalTimeDerivatives(context).CopyToVector()[: len(tissue_state)]
    return np.concatenate([*outputs, derivative])


@pytest.mark.parametrize(
    "model",
    [
        KelvinBoltzmann(34.3, 200.0, 0.024),
        Maxwell(k=300.0, b=10.0),
        Prony(k_inf=100.0, k1=50.0, k2=20.0, tau1=0.05, tau2=5.0),
        HuntCrossley(k=1000.0, lam=50.0),
        Elastic(k=300.0),
        KelvinVoigt(k=300.0, b=5.0),
    ],
    ids=lambda model: model.name,
)
def test_symbolic_contact_is_the_python_contact_on_and_off_the_tissue(arm, model):
    symbolic, reference = SymbolicTissueContact(arm, model), TissueContactForce(arm, model)
    # The model's state (a stateless law's placeholder), then the kinematics' two placeholders.
    assert symbolic.num_continuous_states() == max(model.num_states, 1) + 2
    rng = np.random.default_rng(0)
    touching = 0
    for _ in range(40):
        q = PROBE_DOWN_CONFIGURATION + 0.1 * rng.standard_normal(3)
        arm_state = np.concatenate([q, 0.5 * rng.standard_normal(3)])
        # Surfaces from 10 mm above the tip to 10 mm below it, moving either way.
        context = reference.CreateDefaultContext()
        reference.GetInputPort("arm_state").FixValue(context, arm_state)
        reference.GetInputPort("surface_state").FixValue(context, [0.0, 0.0])
        if model.num_states:
            context.SetContinuousState(np.zeros(model.num_states))
        z = reference.GetOutputPort("tool_tip_state").Eval(context)[2]
        surface_state = [z + rng.uniform(-0.01, 0.01), rng.standard_normal()]
        tissue_state = 0.5 * rng.standard_normal(model.num_states)
        expected = contact_outputs(reference, arm_state, surface_state, tissue_state)
        np.testing.assert_allclose(
            contact_outputs(symbolic, arm_state, surface_state, tissue_state),
            expected,
            rtol=1e-12,
            atol=1e-12,
        )
        touching += expected[0] > 0.0
    assert 5 < touching < 35  # both branches of the unilateral law were compared


def test_symbolic_contact_ports_and_refusals(arm):
    system = SymbolicTissueContact(arm, KelvinBoltzmann(34.3, 200.0, 0.024))
    inputs = {system.get_input_port(i).get_name() for i in range(system.num_input_ports())}
    outputs = {
        system.get_output_port(i).get_name(): system.get_output_port(i).size()
        for i in range(system.num_output_ports())
    }
    assert inputs == {"arm_state", "surface_state"}
    assert outputs == {
        "contact_force": 1,
        "generalized_contact_force": 3,
        "tool_tip_state": 6,
        "deformation": 1,
    }
    # A C++ diagram: it converts to AutoDiffXd (Drake's linearisation).
    assert system.ToAutoDiffXd().num_continuous_states() == 3
    fractional = Fractional(G=150.0, memory_length=0.05)
    assert not supports_symbolic_contact(fractional)
    with pytest.raises(InvalidParameterError, match="model"):
        SymbolicTissueContact(arm, fractional)
    # A stateless law carries one constant placeholder state, as the kinematics do.
    stateless = SymbolicTissueContact(arm, HuntCrossley(k=1000.0, lam=0.0))
    assert stateless.num_continuous_states() == 3
    np.testing.assert_array_equal(stateless.initial_state(0.003), [0.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def iiwa():
    plant = add_arm(DiagramBuilder(), ARMS["iiwa14"])
    plant.SetDefaultPositions(ARMS["iiwa14"].start_guess)
    return plant


def test_sampled_contact_is_the_python_contact_at_its_sample_and_first_order_off_it(iiwa):
    model = KelvinBoltzmann(34.3, 200.0, 0.024)
    sampled, reference = SymbolicTissueContact(iiwa, model, 1e-3), TissueContactForce(iiwa, model)
    n = iiwa.num_positions()
    q0 = iiwa.GetDefaultPositions()
    z = ArmKinematics(iiwa).tool_tip(np.concatenate([q0, np.zeros(n)]))[0][2]
    surface_state, tissue_state = [z + 0.004, 0.02], [0.1]
    rng = np.random.default_rng(3)
    at_sample = np.concatenate([q0, rng.uniform(-0.2, 0.2, n)])
    # The sampler starts at the plant's default positions: the plant's contact there, to
    # the rounding of p_s + J (q - q_s) (the derivative is about 200 N/s).
    np.testing.assert_allclose(
        contact_outputs(sampled, at_sample, surface_state, tissue_state),
        contact_outputs(reference, at_sample, surface_state, tissue_state),
        rtol=1e-12,
        atol=1e-12,
    )
    # 0.1 mrad on each joint (a period at 0.1 rad/s): the tip's position off by tens of
    # nanometres, second order (a quarter at half the step); each other output by under 5e-4
    # of its largest entry (the Jacobian's first order).
    step = np.concatenate([rng.choice([-1e-4, 1e-4], n), np.zeros(n)])
    position = slice(1 + n, 4 + n)
    # force, generalized force, p, v, deformation, the tissue state's derivative
    blocks = np.split(np.arange(n + 9), np.cumsum([1, n, 3, 3, 1]))
    errors = []
    for moved in (at_sample + step / 2, at_sample + step):
        off = contact_outputs(sampled, moved, surface_state, tissue_state)
        exact = contact_outputs(reference, moved, surface_state, tissue_state)
        errors.append(np.abs(off[position] - exact[position]).max())
        for block in blocks:
            assert np.abs(off[block] - exact[block]).max() <= 5e-4 * np.abs(exact[block]).max()
    assert errors[1] < 5e-8 and 3.5 < errors[1] / errors[0] < 4.5
    # The periodic update samples the arm state it reads: exact there again.
    context = sampled.CreateDefaultContext()
    sampled.GetInputPort("arm_state").FixValue(context, moved)
    sampled.GetInputPort("surface_state").FixValue(context, surface_state)
    context.SetContinuousState(tissue_state)
    update = sampled.EvalUniquePeriodicDiscreteUpdate(context)
    context.SetDiscreteState(update)
    np.testing.assert_allclose(
        [sampled.GetOutputPort(name).Eval(context) for name in ("contact_force", "deformation")],
        [exact[:1], exact[-2:-1]],
        rtol=0,
        atol=1e-12,
    )


def test_sampled_contact_runs_python_once_a_period_and_refuses_exact_7_dof_kinematics(
    monkeypatch,
):
    model = KelvinBoltzmann(34.3, 200.0, 0.024)
    samples = []
    sample = ToolTipSampler.sample
    monkeypatch.setattr(ToolTipSampler, "sample", lambda *a: samples.append(1) or sample(*a))
    # The arm on the tissue under the scenarios' integrator (RK3: 3 stages a 1 ms step).
    builder = DiagramBuilder()
    plant = add_arm(builder, ARMS["iiwa14"])
    plant.SetDefaultPositions(ARMS["iiwa14"].start_guess)
    with pytest.raises(InvalidParameterError, match="arm joints=7"):
        SymbolicTissueContact(plant, model)
    contact = builder.AddSystem(SymbolicTissueContact(plant, model, 1e-3))
    python = [s for s in contact.GetSystems() if not type(s).__module__.startswith("pydrake")]
    assert [type(system) for system in python] == [ToolTipSampler]
    outputs = {
        contact.get_output_port(i).get_name(): contact.get_output_port(i).size()
        for i in range(contact.num_output_ports())
    }
    assert outputs == {
        "contact_force": 1,
        "generalized_contact_force": 7,
        "tool_tip_state": 6,
        "deformation": 1,
    }
    assert contact.num_continuous_states() == 1 and contact.num_discrete_state_groups() == 1
    start = np.concatenate([plant.GetDefaultPositions(), np.zeros(7)])
    surface = builder.AddSystem(
        ConstantVectorSource([ArmKinematics(plant).tool_tip(start)[0][2] + 0.004, 0.0])
    )
    builder.Connect(plant.get_state_output_port(), contact.GetInputPort("arm_state"))
    builder.Connect(surface.get_output_port(), contact.GetInputPort("surface_state"))
    builder.Connect(
        contact.GetOutputPort("generalized_contact_force"),
        plant.get_applied_generalized_force_input_port(),
    )
    builder.Connect(
        builder.AddSystem(ConstantVectorSource(np.zeros(7))).get_output_port(),
        plant.get_actuation_input_port(),
    )
    plant.mutable_gravity_field().set_gravity_vector(np.zeros(3))
    simulator = Simulator(builder.Build())
    ApplySimulatorConfig(preset("breathing").simulator, simulator)
    simulator.Initialize()
    samples.clear()
    simulator.AdvanceTo(0.02)
    assert simulator.get_num_steps_taken() == 20 and len(samples) == 20
    arm = plant.GetMyContextFromRoot(simulator.get_context())
    assert np.abs(plant.GetVelocities(arm)).max() > 1e-4  # the tissue pushed the arm


def test_sampled_disturbance_is_the_motion_at_every_sample_and_close_between():
    motion = HeartMotion()
    sampled, reference = (
        SampledDisturbance(motion, 0.04, 2.0, 1e-3),
        DisturbanceSource(motion, 0.04),
    )
    contexts = sampled.CreateDefaultContext(), reference.CreateDefaultContext()

    def surface(system, context, time):
        context.SetTime(time)
        return system.GetOutputPort("surface_state").Eval(context)

    for time in (0.0, 0.001, 0.517, 1.999, 2.0):
        np.testing.assert_allclose(
            surface(sampled, contexts[0], time), surface(reference, contexts[1], time), atol=1e-15
        )
    # Between samples (an integrator's inner stage): the cubic, within 1 nm and 1 um/s.
    for time in np.arange(0.0005, 2.0, 0.0371):
        difference = surface(sampled, contexts[0], time) - surface(reference, contexts[1], time)
        assert abs(difference[0]) < 1e-9 and abs(difference[1]) < 1e-6


def test_sinusoidal_disturbance_is_the_breathing_motion_at_any_time():
    motion = Breathing(amplitude=0.004, frequency=0.3)
    compiled, reference = SinusoidalDisturbance(motion, 0.04), DisturbanceSource(motion, 0.04)
    contexts = compiled.CreateDefaultContext(), reference.CreateDefaultContext()
    # Inner stages and samples alike, and long past any precomputed horizon.
    for time in (0.0, 0.0005, 0.517, 1.999, 61.2345, 3600.0):
        surfaces = []
        for system, context in zip((compiled, reference), contexts, strict=True):
            context.SetTime(time)
            surfaces.append(system.GetOutputPort("surface_state").Eval(context))
        np.testing.assert_allclose(surfaces[0], surfaces[1], rtol=0, atol=1e-15)


def test_sampled_sensor_reads_what_the_python_sensor_reads_at_every_tick():
    sampled = SampledForceSensor(0.02, 0.1, 1e-3, 7, duration=1.0)
    reference = ForceSensor(0.02, 0.1, 1e-3, 7)
    readings = []
    for system in (sampled, reference):
        context = system.CreateDefaultContext()
        system.GetInputPort("contact_force").FixValue(context, [1.5])
        row = []
        for k in range(1001):
            context.SetTime(k * 1e-3)
            row.append(system.GetOutputPort("measured_force").Eval(context)[0])
        readings.append(row)
    np.testing.assert_allclose(readings[0], readings[1], rtol=0.0, atol=1e-15)
    assert np.std(readings[0]) == pytest.approx(0.02, rel=0.1)
    np.testing.assert_array_equal(
        sensor_noise_samples(7, 9000)[[0, 8191, 8192, 8999]],
        [sensor_noise(7, k) for k in (0, 8191, 8192, 8999)],
    )


@pytest.mark.parametrize(
    ("name", "tissue"),
    [
        ("breathing", None),
        ("heart", None),
        ("breathing", ("hunt_crossley", {"k": 2000.0, "lambda": 20.0, "n": 1.2})),
    ],
)
def test_a_compiled_closed_loop_gives_the_python_loops_metrics(name, tissue):
    runs = {}
    for implementation in ("python", "compiled"):
        scenario = preset(name)
        scenario.duration, scenario.metrics_start = 3.0, 1.0
        scenario.implementation = implementation
        if tissue is not None:
            scenario.tissue.model, scenario.tissue.parameters = tissue
        runs[implementation] = experiment.simulate(scenario)
    loop = build_closed_loop(runs["compiled"].scenario)
    assert isinstance(loop.systems["tissue"], SymbolicTissueContact)
    assert isinstance(loop.systems["sensor"], SampledForceSensor)
    for signal, (_, data) in runs["python"].signals.items():
        np.testing.assert_allclose(
            runs["compiled"].signals[signal][1], data, rtol=1e-6, atol=1e-9, err_msg=signal
        )
