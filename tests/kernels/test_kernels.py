"""The kernels (drake_aob.kernels): the compiled code against its own Python source on random
inputs, the Python source on AutoDiffXd (the values of the float path, the derivatives the
arithmetic implies), the small algebra against numpy, and the disk cache."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.systems.framework import DiagramBuilder

from drake_aob.design.active_observer import aob_parameters, linear_step_matrices
from drake_aob.design.periodic import (
    RATE_SOURCES,
    carry_oscillators,
    design_rates,
    periodic_transition,
    rotation,
)
from drake_aob.design.safety import SafetyLimits
from drake_aob.design.stiffness_estimation import StiffnessEstimator
from drake_aob.kernels import (
    aob,
    feedforward,
    jit,
    linalg,
    operational_space,
    periodic,
    safety,
    sample,
    stiffness,
    watchdog,
)
from drake_aob.kernels.jit import python_source
from drake_aob.kernels.warmup import warm_up
from drake_aob.robots import ARMS
from drake_aob.scenarios.controllers import apply_controller
from drake_aob.scenarios.models import controller_design, feedforward_design
from drake_aob.scenarios.scenario import preset
from drake_aob.systems.aob_controller import RetunePolicy
from drake_aob.systems.arm import add_arm, start_pose
from drake_aob.systems.operational_space import operational_space_law

RNG_SEED = 17


def both(compiled, *arguments):
    """``compiled(*arguments)`` and its Python source's, each on its own copy of the array
    arguments (the outputs)."""
    copies = [[np.array(a) if isinstance(a, np.ndarray) else a for a in arguments] for _ in "01"]
    return (compiled(*copies[0]), copies[0]), (python_source(compiled)(*copies[1]), copies[1])


def assert_same(first, second):
    """Equal to the bit (NaN where NaN), array by array."""
    (result, arrays), (source_result, source_arrays) = first, second
    assert result == source_result or (result != result and source_result != source_result)
    for a, b in zip(arrays, source_arrays, strict=True):
        if isinstance(a, np.ndarray):
            np.testing.assert_array_equal(a, b)


def test_the_watchdog_compiled_is_its_source_over_random_stamps():
    rng = np.random.default_rng(RNG_SEED)
    state = np.zeros(watchdog.NUM_STATES)
    for k in range(2000):
        now = k * 1e-3
        # Stamps that advance, hold, go back or are NaN.
        status, force = (
            now - rng.choice([0.0, 0.0, 0.003, 0.008, -0.001, math.nan]) for _ in range(2)
        )
        first, second = both(
            watchdog.watchdog_step, state, now, status, force, 5e-3, np.zeros(watchdog.NUM_STATES)
        )
        assert_same(first, second)
        state = first[1][-1]
        for shutdown in (0.0, 1.0):
            assert_same(*both(watchdog.passed_force, state, 1.5, shutdown))
    assert state[watchdog.STALE_EVENTS] > 10 and state[watchdog.OUT_OF_ORDER] > 10


def test_the_supervisor_compiled_is_its_source_over_random_readings():
    rng = np.random.default_rng(RNG_SEED)
    parameters = SafetyLimits().parameters(10.0, 1e-3)
    state = SafetyLimits().initial_state()
    modes = set()
    for k in range(5000):
        level = 2.0 if (k // 500) % 2 == 0 else 0.05
        # Clean mostly; missing, spiking or repeated now and then (hold, retract, re-approach).
        choices = [level + 0.02 * rng.standard_normal(), math.nan, 9.0, state[safety.PREVIOUS]]
        reading = rng.choice(choices, p=[0.97, 0.01, 0.01, 0.01])
        prediction = rng.choice(
            [reading + 0.3 * rng.standard_normal(), math.nan, reading + 2], p=[0.9, 0.05, 0.05]
        )
        arguments = (parameters, state, k * 1e-3, reading, prediction, rng.normal(), 0.01)
        first, second = both(safety.supervise, *arguments, np.zeros(safety.NUM_STATES))
        assert_same(first, second)
        state = first[1][-1]
        modes.add(int(state[safety.MODE]))
    assert modes == {safety.ENGAGED, safety.HOLD, safety.RETRACT, safety.REAPPROACH}


@pytest.fixture(scope="module")
def aob_design():
    return controller_design(preset("breathing"))


def test_the_aob_compiled_is_its_source_and_its_autodiff_is_its_step_matrices(aob_design):
    rng = np.random.default_rng(RNG_SEED)
    parameters = aob_parameters(aob_design)
    n = aob_design.num_states
    for _ in range(200):
        state = np.concatenate([rng.normal(size=n) * [1, 10, 100, 1][:n], rng.normal(size=2)])
        applied = rng.choice([math.nan, state[n], state[n] + 1.0])
        for in_contact in (True, False):
            first, second = both(
                aob.aob_step, parameters, state, 2.0, 2.1, applied, in_contact, np.zeros(n + 2)
            )
            np.testing.assert_allclose(first[1][-1], second[1][-1], rtol=1e-15, atol=1e-15)
        np.testing.assert_allclose(
            aob.force_prediction(parameters, state),
            python_source(aob.force_prediction)(parameters, state),
            rtol=1e-15,
        )
    # On AutoDiffXd: the float values, and the derivatives of the (linear) sample are the
    # matrices the loop analysis takes from it.
    M, N = linear_step_matrices(aob_design)
    values = np.concatenate([rng.normal(size=n + 1), [1.7, 2.0]])
    variables = InitializeAutoDiff(values).ravel()
    state = np.concatenate([variables[: n + 1], [AutoDiffXd(290.0, np.zeros(n + 3))]])
    new = np.empty(n + 2, dtype=object)
    python_source(aob.aob_step)(
        parameters, state, variables[n + 1], variables[n + 2], math.nan, True, new
    )
    float_new = np.zeros(n + 2)
    aob.aob_step(
        parameters, np.array([*values[: n + 1], 290.0]), 1.7, 2.0, math.nan, True, float_new
    )
    np.testing.assert_allclose(ExtractValue(new[: n + 1]).ravel(), float_new[: n + 1], rtol=1e-14)
    np.testing.assert_allclose(ExtractGradient(new[: n + 1]), np.hstack([M, N]), atol=1e-12)


def test_the_periodic_aob_compiled_is_its_source_and_turns_carries_and_retunes():
    design = controller_design(apply_controller(preset("heart"), "aob_periodic"))
    retune = RetunePolicy().parameters(design)
    parameters, n = aob_parameters(design), design.num_states
    nominal = np.array([design_rates(design)[source] for source in RATE_SOURCES])
    rng = np.random.default_rng(RNG_SEED)
    for k in range(200):
        # Rates held, moved a little, moved past the boost threshold, out of their limits.
        inputs = nominal * rng.choice([1.0, 1.01, 1.03, 1.2, 10.0], size=2)
        gains = nominal * rng.choice([1.0, 1.1], size=2)
        turned = rng.choice([inputs, gains, nominal])
        state = np.concatenate([rng.normal(size=n + 1), [290.0], gains, turned, [0.5]])
        rates = np.concatenate([inputs, gains, [rng.choice([0.0, 1.0])]])
        applied = rng.choice([math.nan, state[n] + 1.0])
        assert_same(
            *both(
                periodic.periodic_step,
                parameters,
                retune,
                state,
                rates,
                2.0,
                2.1,
                applied,
                np.zeros(state.size),
            )
        )
        assert_same(*both(periodic.retune_decision, retune, state, k * 1e-3, rates, np.zeros(3)))
    # The arithmetic: the oscillators' blocks are rotations by 2 pi f T, nothing else moves.
    rates = {"respiration": 0.3, "heart": 1.44}
    transition = periodic_transition(design, rates)
    first, T = design.plant.discrete.num_states + 1, design.plant.sample_period
    layout = design.disturbance.layout
    expected = np.array(design.Phi_a)
    for index, frequency in enumerate(layout.frequencies(rates)):
        row = first + 2 * index
        expected[row : row + 2, row : row + 2] = rotation(2 * math.pi * frequency * T)
    np.testing.assert_allclose(transition, expected, rtol=0, atol=1e-15)
    # The carry: each phasor times (-w1^2 + j kv w1) / (-w0^2 + j kv w0).
    estimate = rng.normal(size=n)
    carried = carry_oscillators(design, estimate, design_rates(design), rates)
    kv, end = design.plant.velocity_gain, first + 2 * layout.num_oscillators
    w0 = 2 * math.pi * layout.frequencies(design_rates(design))
    w1 = 2 * math.pi * layout.frequencies(rates)
    phasors = (estimate[first:end:2] + 1j * estimate[first + 1 : end : 2]) * (
        (-w1 * w1 + 1j * kv * w1) / (-w0 * w0 + 1j * kv * w0)
    )
    np.testing.assert_allclose(carried[first:end:2], phasors.real, rtol=1e-15, atol=1e-18)
    np.testing.assert_allclose(carried[first + 1 : end : 2], phasors.imag, rtol=1e-15, atol=1e-18)
    np.testing.assert_array_equal(carried[:first], estimate[:first])
    # The re-tune check: 1 % holds, 3 % recomputes the gain, 10 % boosts too (1.5 s).
    state = np.concatenate([np.zeros(n + 1), [290.0], nominal, nominal, [-1.0]])
    for factor, gains, boost_end in ((1.01, nominal, -1.0), (1.03, None, -1.0), (1.1, None, 2.5)):
        retuned = np.zeros(periodic.NUM_RETUNED)
        inputs = nominal * [1.0, factor]
        periodic.retune_decision(retune, state, 1.0, inputs, retuned)
        np.testing.assert_array_equal(retuned[:2], inputs if gains is None else gains)
        assert retuned[2] == boost_end


def test_the_feedforward_compiled_is_its_source_and_differentiates():
    design = feedforward_design(preset("breathing"))
    parameters = design.parameters
    rng = np.random.default_rng(RNG_SEED)
    state = design.initial_state()
    engaged = 0
    for k in range(3000):
        force = max(0.0, 2.0 * math.sin(k * 3e-3)) + 0.02 * rng.standard_normal()
        first, second = both(
            feedforward.feedforward_sample, parameters, state, force, -0.003 * k, np.zeros(7)
        )
        assert_same(first, second)
        state = first[1][-1]
        engaged += state[feedforward.ENGAGED] == 1.0
    assert 0 < engaged < 3000  # in and out of contact
    # AutoDiffXd: d u_ff / d y of an engaged sample is what feedforward_step_matrices says.
    state[feedforward.ENGAGED] = 1.0
    y = AutoDiffXd(1.5, [1.0])
    new = np.empty(7, dtype=object)
    python_source(feedforward.feedforward_step)(parameters, state.astype(object), y, 0.0, True, new)
    from drake_aob.design.motion_feedforward import feedforward_step_matrices

    _, N = feedforward_step_matrices(design)
    assert new[feedforward.FEEDFORWARD].derivatives()[0] == pytest.approx(
        N[feedforward.FEEDFORWARD, 0], rel=1e-12
    )


def test_the_stiffness_estimator_compiled_is_its_source_and_differentiates():
    estimator = StiffnessEstimator(alpha=34.3, gamma=0.024, measurement_variance=4e-4)
    rng = np.random.default_rng(RNG_SEED)
    state = estimator.initial_state(250.0, 1e3)
    for k in range(2000):
        deformation = 0.004 * (1.0 + np.sin(2.0 * np.pi * 0.3 * k * 1e-3)) * (k > 100)
        force = 290.0 * deformation + 0.02 * rng.normal()
        first, second = both(
            stiffness.stiffness_step,
            estimator.parameters,
            state,
            deformation,
            force,
            np.zeros(stiffness.NUM_STATES),
        )
        assert_same(first, second)
        state = first[1][-1]
    assert state[stiffness.VARIANCE] < 1.0  # loaded, the filter learned
    # On AutoDiffXd (the update's generic path): the filtered deformation's derivatives.
    inputs = InitializeAutoDiff(np.array([0.003, 1.0]))[:, 0]
    new = estimator.update(state, inputs[0], inputs[1])
    a, b0, b1 = (estimator.parameters[i] for i in (stiffness.A, stiffness.B0, stiffness.B1))
    assert new[stiffness.FILTERED].value() == a * state[2] + b0 * 0.003 + b1 * state[3]
    np.testing.assert_array_equal(new[stiffness.FILTERED].derivatives(), [b0, 0.0])
    np.testing.assert_array_equal(new[stiffness.PREVIOUS].derivatives(), [1.0, 0.0])
    np.testing.assert_array_equal(estimator.update(state, 0.003, 1.0), ExtractValue(new).ravel())


def test_the_small_algebra_is_numpys():
    rng = np.random.default_rng(RNG_SEED)
    for n in (3, 6, 7, 9):
        A, B = rng.normal(size=(n, n)), rng.normal(size=(n, 4))
        spd = A @ A.T + n * np.eye(n)
        out = np.zeros((n, n))
        assert linalg.spd_inverse(spd, out)
        np.testing.assert_allclose(out, np.linalg.inv(spd), rtol=1e-12, atol=1e-14)
        assert not linalg.spd_inverse(-spd, out)
        for kernel, expected, shape in (
            (linalg.matmul, A @ B, (n, 4)),
            (linalg.transpose_matmul, A.T @ B, (n, 4)),
        ):
            result = np.zeros(shape)
            kernel(A, B, result)
            np.testing.assert_allclose(result, expected, rtol=1e-13, atol=1e-13)
        result = np.zeros((n, n))
        linalg.matmul_transpose(A, A, result)
        np.testing.assert_allclose(result, A @ A.T, rtol=1e-13, atol=1e-13)
        x, y = rng.normal(size=n), np.zeros(n)
        linalg.matvec(A, x, y)
        np.testing.assert_allclose(y, A @ x, rtol=1e-13, atol=1e-13)
        linalg.transpose_matvec(A, x, y)
        np.testing.assert_allclose(y, A.T @ x, rtol=1e-13, atol=1e-13)
    a, b, c = rng.normal(size=3), rng.normal(size=3), np.zeros(3)
    linalg.cross(a, b, c)
    np.testing.assert_allclose(c, np.cross(a, b), rtol=1e-14)
    A, inverse = rng.normal(size=(3, 3)), np.zeros((3, 3))
    assert linalg.inverse3(A, inverse, 1e-9)
    np.testing.assert_allclose(inverse, np.linalg.inv(A), rtol=1e-12)
    assert not linalg.inverse3(np.ones((3, 3)), inverse, 1e-9)


@pytest.fixture(scope="module", params=["probe_arm", "iiwa14", "panda"])
def arm(request):
    model = ARMS[request.param]
    plant = add_arm(DiagramBuilder(), model)
    pose = start_pose(plant, model, np.array([0.3, 0.0, 0.04]))
    return plant, pose


def terms_of(law, state):
    terms = law.kinematic_terms(state)
    return terms if len(terms) == 6 else (np.eye(3), *terms)


def test_the_laws_compiled_are_their_source_and_their_autodiff_differentiates(arm):
    plant, pose = arm
    n = pose.size
    law = operational_space_law(plant, 10.0, [0.3, 0.0, 0.04], pose)
    rng = np.random.default_rng(RNG_SEED)
    normal = np.array([0.1, -0.2, 1.0]) / math.sqrt(1.05)
    for _ in range(50):
        state = np.concatenate([pose + 0.3 * rng.normal(size=n), rng.normal(size=n)])
        R_WE, p, J, bias, M, tau_bias = terms_of(law, state)
        held = np.zeros(2 * n + (2 if n == 3 else 4))
        if n == 3:
            arguments = (law.parameters, p, J, bias, M, tau_bias, state[n:], 1.3, held)
            first, second = both(operational_space.held_position_law, *arguments)
        else:
            arguments = (
                law.parameters,
                R_WE,
                p,
                J,
                bias,
                M,
                tau_bias,
                state[:n],
                state[n:],
                1.3,
                normal,
                held,
            )
            first, second = both(operational_space.held_redundant_law, *arguments)
        assert first[0] and second[0]
        # The sums run in the same order: the same numbers, but for the arctangent's
        # last bits on the redundant arm.
        np.testing.assert_allclose(first[1][-1], second[1][-1], rtol=1e-15, atol=1e-15)
    # On AutoDiffXd, through the plant's own AutoDiffXd terms (the continuous law Drake
    # linearises): the float values, and d tau_0 / d f = -J_v^T n (the force fed forward).
    continuous = operational_space_law(plant, 10.0, [0.3, 0.0, 0.04], pose, update_period=None)
    autodiff = continuous.ToAutoDiffXd()
    state = np.concatenate([pose + 0.01, 0.1 * np.ones(n)])
    force = AutoDiffXd(1.3, [1.0])
    kwargs = {} if n == 3 else {"normal": normal}
    tau_0, b = autodiff.affine_law(state.astype(object) * AutoDiffXd(1.0, [0.0]), force, **kwargs)
    float_tau_0, float_b = continuous.affine_law(state, 1.3, **kwargs)
    np.testing.assert_allclose(ExtractValue(tau_0).ravel(), float_tau_0, rtol=1e-12, atol=1e-10)
    np.testing.assert_allclose(ExtractValue(b).ravel(), float_b, rtol=1e-12, atol=1e-10)
    J = terms_of(continuous, state)[2]
    along = normal if n > 3 else np.array([0.0, 0.0, 1.0])
    np.testing.assert_allclose(
        ExtractGradient(tau_0).ravel(), -J[-3:].T @ along, rtol=1e-10, atol=1e-10
    )


def test_the_composed_sample_compiled_is_its_source(arm):
    plant, pose = arm
    n = pose.size
    scenario = preset("breathing")
    parameters = (
        SafetyLimits().parameters(10.0, 1e-3),
        aob_parameters(controller_design(scenario)),
        feedforward_design(scenario).parameters,
    )
    law = operational_space_law(plant, 10.0, [0.3, 0.0, 0.04], pose)
    held = law.initial_state(np.concatenate([pose, 0 * pose]))
    initial = [np.zeros(8), SafetyLimits().initial_state(), np.zeros(6), np.zeros(7), held]
    layout = np.cumsum([0] + [part.size for part in initial])
    state = np.concatenate(initial)
    state[layout[2] + 5] = 290.0
    rng = np.random.default_rng(RNG_SEED)
    for k in range(100):
        arm_state = np.concatenate([pose + 0.01 * rng.normal(size=n), rng.normal(size=n)])
        terms = (*terms_of(law, arm_state), law.gravity())
        reading = 2.0 + 0.1 * rng.normal() if k > 10 else 0.0
        outputs = (np.zeros(state.size), np.zeros(6), np.zeros(n))
        supervisor, aob, feedforward = parameters
        no_periodic = np.zeros(0)
        arguments = (5e-3, supervisor, aob, no_periodic, aob, no_periodic, feedforward)
        arguments += (law.parameters, layout, state, k * 1e-3, arm_state)
        arguments += (k * 1e-3, reading, k * 1e-3, 0.0, 2.0, *terms, *outputs)
        first, second = both(sample.control_sample, *arguments)
        assert first[0] and second[0]
        for a, b in zip(first[1][-3:], second[1][-3:], strict=True):
            np.testing.assert_allclose(a, b, rtol=1e-15, atol=1e-15)
        state = first[1][-3]


def test_every_kernel_is_keyed_on_the_whole_package_and_survives_the_process(tmp_path, monkeypatch):
    # The locator of a kernel's cache is the package's, whose stamp changes with any file.
    locator = watchdog.watchdog_step._cache._impl._locator
    assert isinstance(locator, jit._KernelsStamp)
    for name in ("linalg.py", "sample.py"):
        (tmp_path / name).write_text((jit.KERNELS_DIR / name).read_text())
    monkeypatch.setattr(jit, "KERNELS_DIR", tmp_path)
    stamp = jit._sources_stamp()
    (tmp_path / "linalg.py").write_text((tmp_path / "linalg.py").read_text() + "\n# edited\n")
    assert jit._sources_stamp() != stamp
    # A new process loads the kernels warm_up compiled here instead of compiling them.
    warm_up()
    script = (
        "from drake_aob.kernels.warmup import warm_up; from drake_aob.kernels import sample; "
        "warm_up(); print(sum(sample.control_sample.stats.cache_hits.values()), "
        "sum(sample.control_sample.stats.cache_misses.values()))"
    )
    hits, misses = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, check=True
    ).stdout.split()
    assert (int(hits), int(misses)) == (1, 0)
