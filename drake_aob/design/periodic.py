"""The periodic Active Observer: the AOB's disturbance model made to know physiological rhythm.

The paper's AOB models the input-equivalent disturbance as a random walk. Heart and breathing
motion are quasi-periodic, so by the internal-model principle the AOB can do far better if its
disturbance model contains them: here the disturbance is

    d = p + sum_i [1 0] xi_i,   p_k = p_{k-1} + w_p,   xi_i,k = R(2 pi h_i f_s(i) T) xi_i,k-1 + w_i

a random walk ``p`` (what is not periodic: model mismatch, drift) plus one 2-state oscillator per
harmonic ``h_i`` of the respiration or heart rate ``f_{s(i)}``, a rotation of the phasor by the
harmonic's phase advance per sample, perturbed by white noise of covariance ``q_i I`` (amplitude
and phase may wander). The surface motion enters the force as the input-equivalent disturbance
``d = z_s'' + kv z_s'``, a sum of sinusoids at the same frequencies. The same Kalman machinery
(:func:`~drake_aob.design.active_observer.design_active_observer`) estimates ``[x; p; xi]`` and
the law ``u = N r - [L H_d] x_hat_a`` cancels all of ``d``.

The oscillators' covariance grows with their frequency, ``q_i = q_per_hz * h_i f``: the
input-equivalent amplitudes grow with frequency too (``d ~ omega^2 z``), and this keeps the
harmonics' convergence times comparable. The default tuning (a 0.040 s rise time, Qp 1e-10,
q_per_hz 1e-8 m^2/s^4 per sample per Hz, with the paper's Qx 1e-11 and R 1e-2) was chosen on the
PVC phantom by a grid search for the best compensation of the synthetic heart motion whose loop
keeps PM >= 30 deg and GM >= 2 on the nominal tissue and with beta doubled
(``python examples/periodic_aob.py --tune`` repeats that search).

When the rates change the transition is rebuilt from the current rates every sample (the phasors
keep their amplitude and phase: no jump), and the Kalman gain is recomputed when a rate has moved
by more than a tolerance from the rates it was computed for.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import block_diag
from scipy.optimize import minimize_scalar

from drake_aob.design.active_observer import (
    ActiveObserverDesign,
    Covariances,
    DisturbanceModel,
    design_active_observer,
)
from drake_aob.design.plant import ContactPlant
from drake_aob.errors import InvalidParameterError, require_positive
from drake_aob.kernels import periodic as periodic_kernel

FloatArray = NDArray[np.float64]

#: The rhythms the periodic AOB knows, in the order of its rate inputs.
RATE_SOURCES = ("respiration", "heart")


@dataclass(frozen=True)
class HarmonicLayout:
    """Which disturbance states oscillate at which harmonic of which rate.

    State 0 of the disturbance is the random walk; oscillator ``i`` occupies states ``1 + 2 i``
    and ``2 + 2 i`` and turns at ``harmonics[i]`` times the rate of ``sources[i]``.
    """

    sources: tuple[str, ...]
    harmonics: tuple[int, ...]

    @property
    def num_oscillators(self) -> int:
        return len(self.harmonics)

    def frequencies(self, rates: Mapping[str, float]) -> FloatArray:
        """Frequency of each oscillator, Hz."""
        return np.array([h * rates[s] for s, h in zip(self.sources, self.harmonics, strict=True)])


@dataclass(frozen=True)
class PeriodicTuning:
    """Structure and tuning of the periodic AOB's disturbance model.

    Args:
        respiration_harmonics, heart_harmonics: Oscillators per rhythm (>= 0; the defaults cover the
            synthetic heart motion up to 4.8 Hz: 0.2 and 0.4 Hz, and 1.2 to 4.8 Hz).
        oscillator_covariance_per_hz: ``q_i / (h_i f)``, m^2/s^4 per sample per Hz of oscillator
            frequency.
    """

    respiration_harmonics: int = 2
    heart_harmonics: int = 4
    oscillator_covariance_per_hz: float = 1e-8

    def __post_init__(self) -> None:
        for name in ("respiration_harmonics", "heart_harmonics"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 0 or value > 12:
                raise InvalidParameterError(name, value, "an integer in [0, 12]")
        require_positive("oscillator_covariance_per_hz", self.oscillator_covariance_per_hz)

    def layout(self) -> HarmonicLayout:
        sources, harmonics = [], []
        for source, count in (
            ("respiration", self.respiration_harmonics),
            ("heart", self.heart_harmonics),
        ):
            sources += [source] * count
            harmonics += list(range(1, count + 1))
        return HarmonicLayout(tuple(sources), tuple(harmonics))


#: The base design of the periodic AOB (see the module docstring).
PERIODIC_RISE_TIME = 0.040
PERIODIC_COVARIANCES = Covariances(Qx=1e-11, Qp=1e-10, R=1e-2)


def rotation(angle: float) -> FloatArray:
    """2x2 rotation by ``angle`` rad."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


def check_rates(rates: Mapping[str, float], sample_period: float) -> dict[str, float]:
    """Validated ``{"respiration": Hz, "heart": Hz}``."""
    checked = {}
    for source in RATE_SOURCES:
        if source not in rates:
            raise InvalidParameterError("rates", sorted(rates), f"a {source} rate")
        value = require_positive(f"{source} rate", rates[source], "Hz")
        if value >= 0.5 / sample_period:
            raise InvalidParameterError(f"{source} rate", value, "below the Nyquist frequency")
        checked[source] = value
    return checked


def periodic_disturbance(
    active_state_covariance: float,
    rates: Mapping[str, float],
    tuning: PeriodicTuning,
    sample_period: float,
) -> DisturbanceModel:
    """The random walk plus harmonic oscillators at ``rates`` (Hz)."""
    require_positive("Qp", active_state_covariance)
    rates = check_rates(rates, sample_period)
    layout = tuning.layout()
    frequencies = layout.frequencies(rates)
    if np.any(frequencies >= 0.5 / sample_period):
        raise InvalidParameterError("harmonics", frequencies.max(), "below the Nyquist frequency")
    blocks = [np.eye(1)] + [rotation(2 * math.pi * f * sample_period) for f in frequencies]
    covariances = [np.array([[active_state_covariance]])] + [
        tuning.oscillator_covariance_per_hz * f * np.eye(2) for f in frequencies
    ]
    output = np.concatenate([[1.0], np.tile([1.0, 0.0], layout.num_oscillators)])
    return DisturbanceModel(block_diag(*blocks), output, block_diag(*covariances), layout)


def periodic_parameters(
    design: ActiveObserverDesign,
    *,
    gain_tolerance: float = 0.0,
    boost_threshold: float = 0.0,
    boost_duration: float = 0.0,
    rate_limits: Sequence[tuple[float, float]] = ((0.0, math.inf), (0.0, math.inf)),
) -> FloatArray:
    """The parameter vector of the periodic kernels (:mod:`drake_aob.kernels.periodic`) of
    the periodic ``design``: its oscillators, and a re-tune policy's tolerances (relative),
    boost duration (s) and rate limits (Hz, one ``(low, high)`` per rate of
    :data:`RATE_SOURCES`)."""
    layout: HarmonicLayout | None = design.disturbance.layout
    if layout is None:
        raise InvalidParameterError("design", "random-walk AOB", "a periodic AOB design")
    if len(rate_limits) != len(RATE_SOURCES):
        raise InvalidParameterError(
            "rate_limits", rate_limits, f"one (low, high) per rate of {RATE_SOURCES}"
        )
    return np.concatenate(
        [
            [
                gain_tolerance,
                boost_threshold,
                boost_duration,
                design.plant.velocity_gain,
                design.plant.sample_period,
                design.plant.discrete.num_states + 1,
                layout.num_oscillators,
            ],
            np.ravel(np.asarray(rate_limits, dtype=float)),
            [RATE_SOURCES.index(source) for source in layout.sources],
            layout.harmonics,
        ]
    ).astype(float)


def _rates_vector(rates: Mapping[str, float]) -> FloatArray:
    return np.array([rates[source] for source in RATE_SOURCES], dtype=float)


def periodic_transition(design: ActiveObserverDesign, rates: Mapping[str, float]) -> FloatArray:
    """``Phi_a`` of ``design`` with its oscillators turned at ``rates`` (a new array;
    :func:`~drake_aob.kernels.periodic.turned_transition`)."""
    Phi_a = np.ascontiguousarray(design.Phi_a, dtype=float)
    transition = np.empty_like(Phi_a)
    periodic_kernel.turned_transition(
        periodic_parameters(design), Phi_a, _rates_vector(rates), transition
    )
    return transition


def design_periodic_aob(
    plant: ContactPlant,
    rates: Mapping[str, float],
    *,
    poles: FloatArray | None = None,
    covariances: Covariances = PERIODIC_COVARIANCES,
    tuning: PeriodicTuning = PeriodicTuning(),
) -> ActiveObserverDesign:
    """The periodic AOB for ``plant`` at the given respiration and heart rates (Hz).

    ``poles`` default to the triple pole with the 0.040 s rise time of the default tuning.
    """
    from drake_aob.design.active_observer import poles_from_specification

    if poles is None:
        poles = poles_from_specification(plant, rise_time=PERIODIC_RISE_TIME)
    disturbance = periodic_disturbance(covariances.Qp, rates, tuning, plant.sample_period)
    return design_active_observer(plant, poles, covariances, disturbance)


def design_rates(design: ActiveObserverDesign) -> dict[str, float]:
    """The rates (Hz) a periodic design's oscillators turn at, read back from ``Phi_a``."""
    layout: HarmonicLayout | None = design.disturbance.layout
    if layout is None:
        raise InvalidParameterError("design", "random-walk AOB", "a periodic AOB design")
    first = design.plant.discrete.num_states + 1
    T = design.plant.sample_period
    rates: dict[str, float] = {}
    for index, (source, harmonic) in enumerate(zip(layout.sources, layout.harmonics, strict=True)):
        if source in rates:
            continue
        row = first + 2 * index
        angle = math.atan2(design.Phi_a[row + 1, row], design.Phi_a[row, row])
        rates[source] = angle / (2 * math.pi * T * harmonic)
    return rates


def _baseline(times: FloatArray, nuisance: Sequence[float]) -> FloatArray:
    """Regressors of what is not the rhythm: a line (drift) and the nuisance sinusoids."""
    known = 2 * np.pi * np.outer(times, np.asarray(nuisance, dtype=float))
    return np.column_stack(
        [np.ones_like(times), times - times.mean(), np.cos(known), np.sin(known)]
    )


def _harmonic_residual(
    raw, times, line, fundamental, harmonics, max_frequency, sample_rate
) -> tuple[float, int]:
    """Residual energy of the least-squares fit on ``line`` plus the harmonics, and their count."""
    orders = np.arange(1, harmonics + 1)
    limit = 0.5 * sample_rate if max_frequency is None else max_frequency
    used = orders[orders * fundamental <= limit]
    angles = 2 * np.pi * np.outer(times, used * fundamental)
    basis = np.column_stack([line, np.cos(angles), np.sin(angles)])
    residual = raw - basis @ np.linalg.lstsq(basis, raw, rcond=None)[0]
    return float(np.sum(residual**2)), 2 * used.size


def harmonic_fit_energy(
    signal: FloatArray,
    sample_rate: float,
    fundamental: float,
    harmonics: int,
    *,
    nuisance: Sequence[float] = (),
) -> float:
    """Energy the harmonics of ``fundamental`` explain in ``signal`` beyond the baseline."""
    raw = np.asarray(signal, dtype=float)
    times = np.arange(raw.size) / sample_rate
    line = _baseline(times, nuisance)
    baseline = raw - line @ np.linalg.lstsq(line, raw, rcond=None)[0]
    residual, _ = _harmonic_residual(raw, times, line, fundamental, harmonics, None, sample_rate)
    return float(np.sum(baseline**2)) - residual


def fit_fundamental(
    signal: FloatArray,
    sample_rate: float,
    band: tuple[float, float],
    harmonics: int,
    *,
    nuisance: Sequence[float] = (),
    max_frequency: float | None = None,
    points: int = 121,
) -> tuple[float, float]:
    """Least-squares fundamental (Hz) of a harmonic signal within a narrow ``band``.

    For each candidate the signal is fitted by least squares on a line, sinusoids at the
    ``nuisance`` frequencies and the first ``harmonics`` harmonics of the candidate (those up to
    ``max_frequency``); the candidate whose harmonics explain the most energy wins, searched on a
    grid of ``points`` then bracketed. This is the maximum-likelihood frequency of a harmonic
    signal in white noise, sharper than any spectral peak on a short window.

    Returns:
        ``(frequency, snr)``: the estimate and the energy its harmonics explain over what white
        noise of the residual's variance would explain with as many regressors (about 1-4 for
        pure noise).
    """
    raw = np.asarray(signal, dtype=float)
    times = np.arange(raw.size) / sample_rate
    line = _baseline(times, nuisance)
    baseline = raw - line @ np.linalg.lstsq(line, raw, rcond=None)[0]

    def fit(fundamental: float) -> tuple[float, int]:
        return _harmonic_residual(
            raw, times, line, fundamental, harmonics, max_frequency, sample_rate
        )

    def objective(fundamental: float) -> float:
        return fit(fundamental)[0] - float(np.sum(baseline**2))

    low, high = band
    grid = np.linspace(low, high, points)
    best = int(np.argmin([objective(f) for f in grid]))
    step = grid[1] - grid[0]
    refined = minimize_scalar(
        objective,
        bounds=(max(low, grid[best] - step), min(high, grid[best] + step)),
        method="bounded",
        options={"xatol": 1e-6},
    )
    frequency = float(refined.x) if refined.success else float(grid[best])
    residual, regressors = fit(frequency)
    explained = float(np.sum(baseline**2)) - residual
    noise = residual / max(1, raw.size - line.shape[1] - regressors)
    return frequency, explained / (noise * max(1, regressors)) if noise > 0 else math.inf


def estimate_fundamental(
    signal: FloatArray,
    sample_rate: float,
    band: tuple[float, float],
    harmonics: int,
    *,
    refine_harmonics: int | None = None,
    max_frequency: float | None = None,
    nuisance: Sequence[float] = (),
    padded_length: int = 8192,
) -> tuple[float, float]:
    """Fundamental frequency (Hz) of a periodic signal in a wide ``band``.

    First the harmonic sum of the spectrum, ``S(f) = sum_{h=1..H} |X(h f)|^2`` (Hann window,
    after removing a line and the ``nuisance`` sinusoids by least squares), over candidate
    fundamentals on a zero-padded FFT grid; then :func:`fit_fundamental` with
    ``refine_harmonics`` harmonics (default ``harmonics``) within +-15 % of that peak, which a
    detrend cannot bias and which cannot jump an octave. Harmonics above ``max_frequency`` are
    left out (e.g. the heart band, for the respiration).

    Summing harmonics makes the estimate follow the fundamental whatever the waveform (in the
    input-equivalent disturbance the heartbeat's higher harmonics are as strong as its
    fundamental, which defeats a single-tone tracker such as an adaptive notch), and a candidate
    at half the true rate collects only half the harmonics.

    Returns:
        ``(frequency, prominence)``: the estimate, and the peak of ``S`` over what the harmonics
        would sum to on a white-noise floor (the median of the spectrum): about 3 for pure noise,
        thousands for a clear rhythm.
    """
    raw = np.asarray(signal, dtype=float)
    times = np.arange(raw.size) / sample_rate
    line = _baseline(times, nuisance)
    # What is not rhythm (drift, known components) leaves before the spectrum is taken.
    data = (raw - line @ np.linalg.lstsq(line, raw, rcond=None)[0]) * np.hanning(raw.size)
    spectrum = np.abs(np.fft.rfft(data, padded_length)) ** 2
    resolution = sample_rate / padded_length
    low, high = band
    candidates = np.arange(max(low, resolution), high, resolution)
    frequencies = np.arange(1, harmonics + 1)[:, None] * candidates[None, :]
    bins = frequencies / resolution
    valid = bins < spectrum.size - 1
    if max_frequency is not None:
        valid &= frequencies <= max_frequency
    power = np.where(
        valid, spectrum[np.minimum(np.rint(bins).astype(int), spectrum.size - 1)], 0.0
    ).sum(axis=0)
    peak = int(np.argmax(power))
    coarse = float(candidates[peak])
    # White noise has a flat spectrum: its median is the floor each harmonic's bin stands on.
    floor = float(np.median(spectrum)) * max(1, int(valid[:, peak].sum()))
    prominence = float(power[peak] / floor) if floor > 0 else math.inf
    frequency, _ = fit_fundamental(
        raw,
        sample_rate,
        (max(low, 0.85 * coarse), min(high, 1.15 * coarse)),
        refine_harmonics or harmonics,
        nuisance=nuisance,
        max_frequency=max_frequency,
    )
    return frequency, prominence


def retuned_disturbance(
    disturbance: DisturbanceModel,
    rates: Mapping[str, float],
    sample_period: float,
    covariance_scale: float = 1.0,
) -> DisturbanceModel:
    """``disturbance`` with its oscillators at ``rates``: rotations and covariances rescaled.

    Each oscillator's covariance keeps its proportion to its frequency (``q_per_hz`` of the
    tuning), so a re-tuned design is the one :func:`periodic_disturbance` would build;
    ``covariance_scale`` multiplies the oscillators' covariances on top (a faster observer).
    """
    layout: HarmonicLayout | None = disturbance.layout
    if layout is None:
        raise InvalidParameterError("disturbance", "random walk", "a periodic disturbance model")
    rates = check_rates(rates, sample_period)
    transition = np.array(disturbance.transition)
    covariance = np.array(disturbance.covariance)
    for index, frequency in enumerate(layout.frequencies(rates)):
        row = 1 + 2 * index
        old = math.atan2(transition[row + 1, row], transition[row, row]) / (
            2 * math.pi * sample_period
        )
        transition[row : row + 2, row : row + 2] = rotation(2 * math.pi * frequency * sample_period)
        covariance[row : row + 2, row : row + 2] *= covariance_scale * frequency / old
    return DisturbanceModel(transition, disturbance.output, covariance, layout)


def carry_oscillators(
    design: ActiveObserverDesign,
    estimate: FloatArray,
    old_rates: Mapping[str, float],
    new_rates: Mapping[str, float],
) -> FloatArray:
    """The estimate with each oscillator's phasor carried from ``old_rates`` to ``new_rates``.

    An oscillator holds the input-equivalent disturbance ``d = z'' + kv z'`` of one harmonic of
    the surface motion ``z``: phasor ``D = (-w^2 + j kv w) Z``. When the rate changes and the
    surface keeps its displacement ``Z``, the phasor becomes ``D (-w1^2 + j kv w1) /
    (-w0^2 + j kv w0)``: larger and advanced for a faster beat. Applying that at the change lets
    the re-tuned AOB cancel the new motion at once instead of re-learning it
    (:func:`~drake_aob.kernels.periodic.carry_oscillators`).
    """
    carried = np.array(estimate, dtype=float)
    periodic_kernel.carry_oscillators(
        periodic_parameters(design), carried, _rates_vector(old_rates), _rates_vector(new_rates)
    )
    return carried
