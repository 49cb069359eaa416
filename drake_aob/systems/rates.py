"""Where the periodic AOB's rates come from: an ECG R-peak trigger, a tracker of the surface's
rhythms, or blind estimation from the force."""

from __future__ import annotations

import functools
import math

import numpy as np
from pydrake.systems.framework import LeafSystem

from drake_aob.design.heart_rate import RsaHeartRate
from drake_aob.design.periodic import (
    estimate_fundamental,
    fit_fundamental,
    harmonic_fit_energy,
)
from drake_aob.design.plant import DiscretePlant
from drake_aob.design.rate_tracking import RateTracker
from drake_aob.errors import InvalidParameterError, require_positive
from drake_aob.motion import HeartMotion, Rhythm


class EcgHeartRate(LeafSystem):
    """Heart rate from R-peak times, as a monitor's ECG trigger gives them.

    An R-peak fires each time the motion's :class:`~drake_aob.motion.Rhythm` completes a beat:
    the synthetic heart's phase a cycle, a recording's ``r_peak`` samples, the realistic
    generator's beat onsets (the time quantised to the sample period). Between peaks the rate
    comes from :class:`~drake_aob.design.heart_rate.RsaHeartRate`: a
    respiratory-sinus-arrhythmia model fitted to the last RR intervals and the ventilator's
    respiration rate, used while it predicts the beats better than the last ``1 / RR`` (which
    lags the rate by a beat), else that ``1 / RR``.

    Input ports:   none
    Output ports:  heart_rate (Hz)
    State:         one discrete group [beats seen; the RSA tracker's state], updated every
                   ``sample_period``

    Args:
        rhythm: the R-peaks the ECG sees (a motion's ``rhythm()``); a HeartMotion is accepted
            for its rhythm.
        respiration_rate: the ventilator setting, Hz (default: the rhythm's).
        sample_period: s.
    """

    def __init__(
        self,
        rhythm: Rhythm | HeartMotion,
        respiration_rate: float | None = None,
        sample_period: float = 1e-3,
    ) -> None:
        super().__init__()
        if isinstance(rhythm, HeartMotion):
            rhythm = rhythm.rhythm()
        if not isinstance(rhythm, Rhythm) or rhythm.r_peaks is None:
            raise InvalidParameterError(
                "rhythm", type(rhythm).__name__, "a rhythm with R-peaks (an ECG needs heartbeats)"
            )
        self.rhythm = rhythm
        self.sample_period = require_positive("sample_period", sample_period, "s")
        self.tracker = RsaHeartRate(
            respiration_rate if respiration_rate is not None else rhythm.initial_respiration_rate,
            rhythm.initial_heart_rate,
        )
        # A beat starts at t = 0 (the tracker's initial state).
        self.DeclareDiscreteState(np.concatenate([[0.0], self.tracker.initial_state()]))
        self.DeclarePeriodicDiscreteUpdateEvent(sample_period, 0.0, self._update)
        self.DeclareVectorOutputPort(
            "heart_rate",
            1,
            self._calc_heart_rate,
            prerequisites_of_calc={self.xd_ticket(), self.time_ticket()},
        )

    def _update(self, context, discrete_state) -> None:
        state = context.get_discrete_state_vector().CopyToVector()
        time = context.get_time()
        completed = self.rhythm.beats_completed(time)
        if completed > state[0]:
            state = np.concatenate([[float(completed)], self.tracker.on_peak(state[1:], time)])
        discrete_state.set_value(state)

    def _calc_heart_rate(self, context, output) -> None:
        state = context.get_discrete_state_vector().CopyToVector()
        output.SetAtIndex(0, self.tracker.rate(state[1:], context.get_time()))


class RecordedRate(LeafSystem):
    """A rate channel recorded with the motion (a monitor's heart or respiration rate).

    Input ports:   none
    Output ports:  rate (Hz), the channel at the current time (linear between its samples,
                   repeating with the motion's period)
    State:         none

    Args:
        channel: (times in s, rates in Hz).
        period: the motion's period, s (inf: no repetition).
    """

    def __init__(self, channel: tuple[np.ndarray, np.ndarray], period: float = math.inf) -> None:
        super().__init__()
        self.channel = channel
        self.period = period
        self.DeclareVectorOutputPort(
            "rate", 1, self._calc_rate, prerequisites_of_calc={self.time_ticket()}
        )

    def _calc_rate(self, context, output) -> None:
        time = context.get_time()
        local = math.fmod(time, self.period) if math.isfinite(self.period) else time
        output.SetAtIndex(0, Rhythm.channel_value(self.channel, local))


class TrueHeartRate(LeafSystem):
    """The synthetic heart's instantaneous rate: the bound that no real rate source reaches.

    For simulation studies only (``rates: true``): it tells how much of the periodic AOB's error
    comes from its rate source (an ECG is a beat late, blind estimation a window late) rather
    than from the observer.

    Input ports:   none
    Output ports:  heart_rate (Hz), :meth:`HeartMotion.heart_rate_at` the current time
    State:         none

    Args:
        motion: the synthetic heart motion.
    """

    def __init__(self, motion: HeartMotion) -> None:
        super().__init__()
        if not isinstance(motion, HeartMotion):
            raise InvalidParameterError(
                "motion", type(motion).__name__, "a HeartMotion (true rates exist only for it)"
            )
        self.motion = motion
        self.DeclareVectorOutputPort(
            "heart_rate", 1, self._calc_heart_rate, prerequisites_of_calc={self.time_ticket()}
        )

    def _calc_heart_rate(self, context, output) -> None:
        output.SetAtIndex(0, float(self.motion.heart_rate_at(context.get_time())))


class RateEstimatorSystem(LeafSystem):
    """Blind estimation of the respiration and heart rates from the force and the control.

    The signal is the motion's own effect on the force, ``s = y - P(z) u``: the measured force
    minus what the nominal plant model predicts from the applied control alone. It is what the
    force would have done with the robot still, a strong periodic signal whether the controller
    cancels the motion well (then ``u`` carries it) or badly (then ``y`` does), so the estimate
    does not depend on the rates it is meant to correct. This system averages ``s`` over blocks
    of ``decimation`` samples (50 Hz by default), keeps the last ``respiration_window`` seconds,
    and every ``update_period`` finds each fundamental by the harmonic sum of the spectrum
    (:func:`~drake_aob.design.periodic.estimate_fundamental`, after a linear detrend, which also
    removes the drift of the model's integrator under a constant control error): the heart rate
    over the last ``heart_window`` seconds in ``heart_band`` (or over its last half, when that
    differs by more than ``change_threshold`` and explains the latest beats better: a rate
    step), the respiration rate over the whole
    window in ``respiration_band`` from the dominant peak below the heart band (the breath's
    second harmonic is weak, and summing it would let half the true rate win). An estimate
    replaces the current one only when its peak stands out of the noise floor (prominence above
    ``min_prominence``). The first ``start_time`` seconds (the approach to the desired force) are
    skipped; the prior rates are kept until the heart window has filled and until
    ``first_respiration_estimate`` seconds (more than one breath) are in the respiration window.

    Why this method: the heartbeat is far from sinusoidal, and in ``u`` its harmonics are as
    strong as its fundamental (``d ~ omega^2 z``), so a single-tone tracker (an adaptive notch, a
    frequency-tracking EKF on one oscillator) locks onto whichever harmonic is strongest; summing
    the harmonics follows the fundamental whatever the beat's shape. Why this signal: the force
    residual alone vanishes exactly when the rates are right, and the AOB's own disturbance
    estimate misses the motion exactly when they are wrong (the periodic design's random walk is
    kept slow for robustness).

    Input ports:   measured_force y (N), control u (m/s^2)
    Output ports:  respiration_rate (Hz), heart_rate (Hz)
    State:         one discrete group [respiration rate; heart rate; block sum; samples seen;
                   plant-model state; decimated history], updated every ``sample_period``

    Args:
        plant: the nominal discrete plant of the controller design.
        prior_respiration_rate, prior_heart_rate: Hz, used until the windows have filled.
    """

    def __init__(
        self,
        plant: DiscretePlant,
        prior_respiration_rate: float,
        prior_heart_rate: float,
        *,
        decimation: int = 20,
        heart_window: float = 4.0,
        respiration_window: float = 10.0,
        update_period: float = 0.2,
        heart_band: tuple[float, float] = (0.7, 3.0),
        respiration_band: tuple[float, float] = (0.1, 0.5),
        heart_harmonics: int = 4,
        min_prominence: float = 30.0,
        start_time: float = 1.0,
        first_respiration_estimate: float = 6.0,
        change_threshold: float = 0.02,
    ) -> None:
        super().__init__()
        require_positive("prior_respiration_rate", prior_respiration_rate, "Hz")
        require_positive("prior_heart_rate", prior_heart_rate, "Hz")
        self.plant = plant
        self.sample_period = plant.sample_period
        self.decimation = decimation
        self.decimated_rate = 1.0 / (decimation * self.sample_period)
        self.heart_samples = round(heart_window * self.decimated_rate)
        self.history = round(respiration_window * self.decimated_rate)
        if self.heart_samples > self.history:
            raise InvalidParameterError(
                "heart_window", heart_window, f"<= respiration_window ({respiration_window:g} s)"
            )
        self.update_every = max(1, round(update_period * self.decimated_rate))
        self.heart_band, self.respiration_band = heart_band, respiration_band
        self.heart_harmonics = heart_harmonics
        self.min_prominence = min_prominence
        self.change_threshold = change_threshold
        self.start_sample = round(start_time / self.sample_period)
        self.first_respiration = round(first_respiration_estimate * self.decimated_rate)
        n = plant.num_states
        self._model = slice(4, 4 + n)
        self._history = slice(4 + n, 4 + n + self.history)
        self.DeclareDiscreteState(
            np.concatenate(
                [[prior_respiration_rate, prior_heart_rate, 0.0, 0.0], np.zeros(n + self.history)]
            )
        )
        self.DeclarePeriodicDiscreteUpdateEvent(self.sample_period, 0.0, self._update)
        self._measured_force = self.DeclareVectorInputPort("measured_force", 1)
        self._control = self.DeclareVectorInputPort("control", 1)
        state = {self.xd_ticket()}
        for index, name in enumerate(("respiration_rate", "heart_rate")):
            self.DeclareVectorOutputPort(
                name, 1, functools.partial(self._calc_rate, index), prerequisites_of_calc=state
            )

    def _calc_rate(self, index: int, context, output) -> None:
        output.SetAtIndex(0, context.get_discrete_state_vector().GetAtIndex(index))

    def _update(self, context, discrete_state) -> None:
        state = context.get_discrete_state_vector().CopyToVector()
        # The model sees every control, the approach included: its force must track y's.
        model = (
            self.plant.Phi @ state[self._model]
            + self.plant.Gamma * (self._control.Eval(context)[0])
        )
        state[self._model] = model
        if round(context.get_time() / self.sample_period) >= self.start_sample:
            state[2] += self._measured_force.Eval(context)[0] - self.plant.C @ model
            state[3] += 1.0
            seen = int(state[3])
            if seen % self.decimation == 0:
                history = state[self._history]
                history[:-1] = history[1:]
                history[-1] = state[2] / self.decimation
                state[2] = 0.0
                blocks = seen // self.decimation
                if blocks % self.update_every == 0:
                    self._estimate(state, history, blocks)
        discrete_state.set_value(state)

    def _estimate(self, state: np.ndarray, history: np.ndarray, blocks: int) -> None:
        if blocks >= self.heart_samples:
            # Over a heart window the breath is a slow wave: fit it as a known component.
            breath = (state[0], 2 * state[0])
            rate, prominence = estimate_fundamental(
                history[-self.heart_samples :],
                self.decimated_rate,
                self.heart_band,
                self.heart_harmonics,
                nuisance=breath,
            )
            # A rate step shows first in the most recent beats: the half window is fitted
            # (by least squares, within the +-25 % an arrhythmia spans: half a window is too
            # short for the spectrum to tell a rate from its subharmonic), and if its rate
            # differs by more than change_threshold, whichever of the two explains the recent
            # beats better is the estimate.
            recent_window = history[-self.heart_samples // 2 :]
            near = (max(self.heart_band[0], 0.75 * rate), min(self.heart_band[1], 1.33 * rate))
            recent, snr = fit_fundamental(
                recent_window, self.decimated_rate, near, self.heart_harmonics, nuisance=breath
            )
            if abs(recent / rate - 1.0) > self.change_threshold and snr > self.min_prominence:
                energies = [
                    harmonic_fit_energy(
                        recent_window,
                        self.decimated_rate,
                        candidate,
                        self.heart_harmonics,
                        nuisance=breath,
                    )
                    for candidate in (rate, recent)
                ]
                if energies[1] > energies[0]:
                    rate = recent
            if prominence > self.min_prominence:
                state[1] = rate

        # The respiration changes slowly: every fifth update, from a partly filled window on.
        if blocks >= self.first_respiration and blocks % (5 * self.update_every) == 0:
            available = min(blocks, self.history)
            rate, prominence = estimate_fundamental(
                history[-available:],
                self.decimated_rate,
                self.respiration_band,
                1,
                refine_harmonics=2,
                max_frequency=0.9 * self.heart_band[0],
            )
            if prominence > self.min_prominence:
                state[0] = rate


class RateTrackerSystem(LeafSystem):
    """Heart and respiration rates tracked from the estimated surface motion.

    Runs :class:`~drake_aob.design.rate_tracking.RateTracker` (the tracker's one
    implementation) on the surface height the controller infers from its force and tool
    position (the feed-forward's ``s_hat = K^-1(y) - x``, tracked by its Kalman filter), sampled
    every ``1 / tracker.sample_rate`` s from ``start_time`` on (the approach to the desired force
    left out). In a displacement the heartbeat's fundamental dominates its harmonics and the
    breath is its largest component, whatever the controller does: on the nominal tissue
    ``s_hat`` does not depend on the control at all.

    Each rate output is the tracked rate while that rhythm is locked; before the first lock the
    prior rate, and after a loss the last locked rate (the oscillators keep turning where the
    rhythm was). ``rhythms_locked`` says which rhythms are present: breathing alone leaves the
    heart unlocked ("no heartbeat").

    Input ports:   surface_estimate [s; s'] (m, m/s)
    Output ports:  respiration_rate (Hz), heart_rate (Hz), rhythms_locked [respiration; heart]
                   (1 locked, 0 not)
    State:         one discrete group [respiration rate; heart rate; the tracker's
                   :meth:`~drake_aob.design.rate_tracking.RateTracker.state_vector`], updated
                   every ``1 / tracker.sample_rate`` s

    The system is float only: the rates are a scheduling signal of the periodic AOB, whose
    margins are analysed at the rates in use (:mod:`drake_aob.studies.comparison`), not
    linearised through the tracker.

    Args:
        prior_respiration_rate, prior_heart_rate: Hz, output until the rhythm first locks.
        tracker: the tracker to run, its settings and its state at t = 0 (default: a fresh
            one at 50 Hz, updating every 0.2 s); the system keeps it only as scratch.
        start_time: s before the first sample.
    """

    def __init__(
        self,
        prior_respiration_rate: float,
        prior_heart_rate: float,
        tracker: RateTracker | None = None,
        *,
        start_time: float = 1.0,
    ) -> None:
        super().__init__()
        require_positive("prior_respiration_rate", prior_respiration_rate, "Hz")
        require_positive("prior_heart_rate", prior_heart_rate, "Hz")
        self.tracker = tracker if tracker is not None else RateTracker()
        self.sample_period = 1.0 / self.tracker.sample_rate
        start_time = max(0.0, start_time)
        self.DeclareDiscreteState(
            np.concatenate(
                [[prior_respiration_rate, prior_heart_rate], self.tracker.state_vector()]
            )
        )
        # The first sample at start_time (rounded to a sample), one every sample_period after.
        offset = round(start_time / self.sample_period) * self.sample_period
        self.DeclarePeriodicDiscreteUpdateEvent(self.sample_period, offset, self._update)
        self._surface_estimate = self.DeclareVectorInputPort("surface_estimate", 2)
        state = {self.xd_ticket()}
        for index, name in enumerate(("respiration_rate", "heart_rate")):
            self.DeclareVectorOutputPort(
                name, 1, functools.partial(self._calc_rate, index), prerequisites_of_calc=state
            )
        self.DeclareVectorOutputPort(
            "rhythms_locked", 2, self._calc_rhythms_locked, prerequisites_of_calc=state
        )

    def _calc_rate(self, index: int, context, output) -> None:
        output.SetAtIndex(0, context.get_discrete_state_vector().GetAtIndex(index))

    def _calc_rhythms_locked(self, context, output) -> None:
        self.tracker.load_state(context.get_discrete_state_vector().CopyToVector()[2:])
        output.SetFromVector(
            [
                float(math.isfinite(self.tracker.respiration_rate)),
                float(math.isfinite(self.tracker.heart_rate)),
            ]
        )

    def _update(self, context, discrete_state) -> None:
        state = context.get_discrete_state_vector().CopyToVector()
        # The system's own tracker is scratch: the context's state is the truth.
        self.tracker.load_state(state[2:])
        self.tracker.add(self._surface_estimate.Eval(context)[0])
        for index, rate in enumerate((self.tracker.respiration_rate, self.tracker.heart_rate)):
            if math.isfinite(rate):
                state[index] = rate
        state[2:] = self.tracker.state_vector()
        discrete_state.set_value(state)
