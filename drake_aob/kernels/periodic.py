"""The periodic Active Observer's sample (:mod:`drake_aob.design.periodic`): the AOB step of
:mod:`~drake_aob.kernels.aob` with its oscillators turned at the respiration and heart rates
on its inputs, and the re-tuning that follows them.

Each sample the rates are clipped to their limits (:func:`clipped_rates`). Every re-tune
period :func:`retune_decision` checks their drift from the rates of the Kalman gain in use:
past the gain tolerance the gain's rates become the current ones (the caller then runs the
design with the gain recomputed for them: a Riccati equation, kept in Python), past the boost
threshold the oscillators' covariance is boosted until ``now`` plus the boost duration. The
step (:func:`periodic_step`) carries each phasor to a new rate as the same surface
displacement (:func:`carry_oscillators`, the arithmetic of
:func:`drake_aob.design.periodic.carry_oscillators`), turns the oscillators' rotation blocks of
the design's ``Phi_a`` at the current rates where they are not the gain's
(:func:`turned_transition`), and runs the filter and the law
(:func:`~drake_aob.kernels.aob.aob_observe`).

Parameters (:func:`retune` layout, built by
:meth:`RetunePolicy.parameters <drake_aob.systems.aob_controller.RetunePolicy.parameters>`):
the gain tolerance, the boost threshold, the boost duration (s), the plant's velocity gain
``kv`` (1/s), the sample period (s), the first oscillator state, the oscillators' count ``m``,
the rates' limits ``[low, high]`` per rate (Hz, :data:`NUM_RATES` rates, in the order of
:data:`~drake_aob.design.periodic.RATE_SOURCES`), then each oscillator's rate index (``m``) and
harmonic (``m``). The AOB's state: ``[x_hat_a (n); u; beta; the gain's rates (NUM_RATES); the
rates the oscillators turn at (NUM_RATES); the boost's end (s)]``. Rates in Hz.
"""

from __future__ import annotations

import math

import numpy as np

from drake_aob.kernels.aob import aob_observe, predicted_with, unpack
from drake_aob.kernels.jit import kernel

#: The rates the periodic AOB follows: respiration, heart (drake_aob.design.periodic.RATE_SOURCES).
NUM_RATES = 2
#: Parameter layout (see the module docstring).
(
    GAIN_TOLERANCE,
    BOOST_THRESHOLD,
    BOOST_DURATION,
    VELOCITY_GAIN,
    SAMPLE_PERIOD,
    FIRST_OSCILLATOR,
    NUM_OSCILLATORS,
    RATE_LIMITS,
) = range(8)
OSCILLATORS = RATE_LIMITS + 2 * NUM_RATES
#: The retune entries of the AOB's state, after ``[x_hat_a; u; beta]``: the gain's rates,
#: the rates turned at, the boost's end.
GAIN_RATES, TURNED_RATES, BOOST_END = 0, NUM_RATES, 2 * NUM_RATES
NUM_RETUNE_STATES = 2 * NUM_RATES + 1
#: ``retuned``'s entries (:func:`retune_decision`): the gain's rates, then the boost's end.
NUM_RETUNED = NUM_RATES + 1


def parameter_size(oscillators: int) -> int:
    """The length of the parameter vector of a periodic AOB with this many oscillators."""
    return OSCILLATORS + 2 * oscillators


@kernel
def clipped_rates(periodic, rate_inputs, rates):
    """The ``rate_inputs`` (Hz) clipped to their limits, into ``rates``."""
    for i in range(NUM_RATES):
        low = periodic[RATE_LIMITS + 2 * i]
        high = periodic[RATE_LIMITS + 2 * i + 1]
        rate = rate_inputs[i]
        rate = low if rate < low else rate
        rates[i] = high if rate > high else rate


@kernel
def retune_decision(periodic, state, now, rate_inputs, retuned):
    """At a re-tune sample at ``now`` (s): the gain's rates and the boost's end after it into
    ``retuned`` (:data:`NUM_RETUNED` entries) from the AOB's ``state`` before it and the
    ``rate_inputs`` (Hz). The gain's rates become the clipped rates where one has drifted
    from them by more than the gain tolerance (relative); past the boost threshold the boost
    ends a boost duration from ``now``; otherwise both hold."""
    n = int(periodic[FIRST_OSCILLATOR]) + 2 * int(periodic[NUM_OSCILLATORS])
    retune = n + 2
    rates = np.empty(NUM_RATES)
    clipped_rates(periodic, rate_inputs, rates)
    drift = 0.0
    for i in range(NUM_RATES):
        retuned[i] = state[retune + GAIN_RATES + i]
        change = abs(rates[i] / state[retune + GAIN_RATES + i] - 1.0)
        drift = change if change > drift else drift
    retuned[NUM_RATES] = state[retune + BOOST_END]
    if drift > periodic[GAIN_TOLERANCE]:
        for i in range(NUM_RATES):
            retuned[i] = rates[i]
    if drift > periodic[BOOST_THRESHOLD]:
        retuned[NUM_RATES] = now + periodic[BOOST_DURATION]


@kernel
def _frequency(periodic, rates, oscillator):
    """The oscillator's frequency (Hz) at ``rates``: its harmonic times its rate."""
    m = int(periodic[NUM_OSCILLATORS])
    source = int(periodic[OSCILLATORS + oscillator])
    return periodic[OSCILLATORS + m + oscillator] * rates[source]


@kernel
def _quotient(a, b, c, d):
    """``(a + j b) / (c + j d)`` as ``(real, imag)``, by Smith's method in numpy's order of
    operations (the scale's reciprocal multiplied in), so that the carry is numpy's complex
    arithmetic to the bit; ``c + j d`` nonzero."""
    if abs(c) >= abs(d):
        ratio = d / c
        scale = 1.0 / (c + d * ratio)
        return (a + b * ratio) * scale, (b - a * ratio) * scale
    ratio = c / d
    scale = 1.0 / (d + c * ratio)
    return (a * ratio + b) * scale, (b * ratio - a) * scale


@kernel
def carry_oscillators(periodic, estimate, old_rates, new_rates):
    """Each oscillator's phasor of the augmented ``estimate`` (in place) carried from
    ``old_rates`` to ``new_rates`` as the same surface displacement: multiplied by
    ``(-w1^2 + j kv w1) / (-w0^2 + j kv w0)`` (:func:`drake_aob.design.periodic.
    carry_oscillators` states why)."""
    kv = periodic[VELOCITY_GAIN]
    first = int(periodic[FIRST_OSCILLATOR])
    for i in range(int(periodic[NUM_OSCILLATORS])):
        w0 = 2 * math.pi * _frequency(periodic, old_rates, i)
        w1 = 2 * math.pi * _frequency(periodic, new_rates, i)
        ratio_real, ratio_imag = _quotient(-w1 * w1, kv * w1, -w0 * w0, kv * w0)
        row = first + 2 * i
        real, imag = estimate[row], estimate[row + 1]
        estimate[row] = real * ratio_real - imag * ratio_imag
        estimate[row + 1] = real * ratio_imag + imag * ratio_real


@kernel
def turned_transition(periodic, Phi_a, rates, transition):
    """``Phi_a`` with the oscillators' rotation blocks turned at ``rates`` into
    ``transition``: each block a rotation by ``2 pi f T``, ``f`` the oscillator's frequency
    (:func:`drake_aob.design.periodic.periodic_transition`)."""
    n = Phi_a.shape[0]
    for i in range(n):
        for j in range(n):
            transition[i, j] = Phi_a[i, j]
    step = 2 * math.pi * periodic[SAMPLE_PERIOD]
    first = int(periodic[FIRST_OSCILLATOR])
    for i in range(int(periodic[NUM_OSCILLATORS])):
        angle = step * _frequency(periodic, rates, i)
        cosine, sine = np.cos(angle), np.sin(angle)
        row = first + 2 * i
        transition[row, row] = cosine
        transition[row, row + 1] = -sine
        transition[row + 1, row] = sine
        transition[row + 1, row + 1] = cosine


@kernel
def periodic_step(parameters, periodic, state, rates, y, r, applied, new):
    """One sample of the periodic AOB: its ``state`` after it into ``new``.

    ``parameters``: the AOB kernels' (:mod:`~drake_aob.kernels.aob`) of the design whose
    Kalman gain is in use (at the gain's rates, boosted or not: the caller's choice from
    ``rates``); ``rates``: the rate inputs (Hz, :data:`NUM_RATES`), then the gain's rates and
    the boost's end after the sample (:data:`NUM_RETUNED`: :func:`retune_decision`'s at a
    re-tune sample, the state's between). ``y``, ``r`` (N) and ``applied`` (m/s^2; NaN:
    none) as :func:`~drake_aob.kernels.aob.aob_step`'s; a supervisor's rest is the caller's
    (in the design of the tissue in use, :func:`~drake_aob.kernels.aob.resting_estimate`).
    """
    n, _, N, Phi_a, Gamma_a, C_a, K, feedback, _ = unpack(parameters)
    retune = n + 2
    for i in range(state.shape[0]):
        new[i] = state[i]
    current = np.empty(NUM_RATES)
    clipped_rates(periodic, rates, current)
    held, at_gain = True, True
    for i in range(NUM_RATES):
        gain_rate = rates[NUM_RATES + i]
        new[retune + GAIN_RATES + i] = gain_rate
        held = held and current[i] == state[retune + TURNED_RATES + i]
        at_gain = at_gain and current[i] == gain_rate
    new[retune + BOOST_END] = rates[2 * NUM_RATES]
    estimate = np.empty(n)
    for i in range(n):
        estimate[i] = state[i]
    if not held:
        carry_oscillators(periodic, estimate, state[retune + TURNED_RATES :], current)
        for i in range(NUM_RATES):
            new[retune + TURNED_RATES + i] = current[i]
    control = predicted_with(state[n], applied)
    if at_gain:
        # The oscillators turn at the gain's rates: the design's own Phi_a.
        new[n] = aob_observe(Phi_a, Gamma_a, C_a, K, feedback, N, estimate, control, y, r, new)
    else:
        transition = np.empty((n, n))
        turned_transition(periodic, Phi_a, current, transition)
        new[n] = aob_observe(transition, Gamma_a, C_a, K, feedback, N, estimate, control, y, r, new)
