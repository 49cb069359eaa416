"""Physiological motion of the tissue surface: static, breathing, beating heart, recordings.

Each motion gives the surface height ``z_s(t)`` and its rate at time ``t``, as a displacement
from the nominal height that is zero at ``t = 0`` (the tool starts touching the surface there).
The analytic motions are generic in the scalar type (``numpy.sin`` works on AutoDiffXd), so the
Drake disturbance source converts to AutoDiffXd; recordings are float-only.

Synthetic beating heart
-----------------------
The surface of a beating heart moves with the respiration (the ventilator, 0.2-0.3 Hz) and the
heartbeat (1-2 Hz) with harmonics; Ginhoux et al. ("Active filtering of physiological motion in
robotized surgery using predictive control", IEEE T-RO 21(1), 2005) and Cavusoglu et al.
(IEEE T-RO 21(4), 2005) report point motions of several millimetres with spectral content up to
about 5-10 Hz, and the paper low-passes its in-vivo recording at 5 Hz. :class:`HeartMotion`'s
defaults follow that: respiration at 0.2 Hz with 2.5 mm and 0.5 mm on its first two harmonics,
and a heartbeat at 1.2 Hz (72 bpm) with 1.5, 0.8, 0.4 and 0.2 mm on harmonics 1-4 (up to
4.8 Hz), about 9 mm peak to peak in all. The heart rate may vary: a slow sinusoidal modulation
(heart-rate variability) and steps at given times (an arrhythmia); the phase is the integral of
the rate, so a rate change never makes the motion jump.
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import CubicSpline
from scipy.signal import butter, sosfiltfilt

from drake_aob.data_files import check_increasing_time, read_csv_columns
from drake_aob.errors import (
    InvalidDataError,
    InvalidParameterError,
    require_non_negative,
    require_positive,
)

TWO_PI = 2.0 * math.pi


class SurfaceMotion(abc.ABC):
    """Displacement of the tissue surface along the world z axis (m), zero at t = 0."""

    @abc.abstractmethod
    def surface_state(self, time: Any) -> tuple[Any, Any]:
        """``(displacement, rate)`` in m and m/s at ``time`` (s)."""

    def sample(self, time: NDArray[np.float64]) -> tuple[np.ndarray, np.ndarray]:
        """Displacement and rate at an array of times (float)."""
        pairs = [self.surface_state(float(t)) for t in time]
        return np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])


@dataclass(frozen=True)
class StaticSurface(SurfaceMotion):
    """A surface that does not move."""

    def surface_state(self, time):
        return 0.0 * time, 0.0 * time


@dataclass(frozen=True)
class Breathing(SurfaceMotion):
    """Sinusoidal breathing motion (paper Section 5.3.1: 0.2 Hz, 5 mm amplitude).

    Parameters
    ----------
    amplitude : float
        m (>= 0).
    frequency : float
        Hz (> 0).
    """

    amplitude: float = 0.005
    frequency: float = 0.2

    def __post_init__(self) -> None:
        require_non_negative("amplitude", self.amplitude, "m")
        require_positive("frequency", self.frequency, "Hz")

    def surface_state(self, time):
        angle = TWO_PI * self.frequency * time
        return (
            self.amplitude * np.sin(angle),
            self.amplitude * TWO_PI * self.frequency * np.cos(angle),
        )


@dataclass(frozen=True)
class RateStep:
    """The heart rate changes to ``rate`` (Hz) at ``time`` (s)."""

    time: float
    rate: float


@dataclass(frozen=True)
class HeartMotion(SurfaceMotion):
    """Synthetic beating-heart surface motion (see the module docstring).

    Parameters
    ----------
    respiration_rate : float
        Hz.
    respiration_amplitudes : sequence of float
        Amplitude of each respiration harmonic, m.
    heart_rate : float
        Initial heart rate, Hz (1.2 Hz = 72 beats per minute).
    heart_amplitudes : sequence of float
        Amplitude of each heartbeat harmonic, m.
    heart_phases : sequence of float
        Phase of each heartbeat harmonic, rad (a non-sinusoidal beat shape).
    variability : float
        Relative amplitude of a sinusoidal heart-rate modulation (0 = none).
    variability_frequency : float
        Its frequency, Hz (respiratory sinus arrhythmia is near the breathing rate).
    rate_steps : sequence of RateStep
        Sudden heart-rate changes, in time order.
    """

    respiration_rate: float = 0.2
    respiration_amplitudes: tuple[float, ...] = (2.5e-3, 0.5e-3)
    heart_rate: float = 1.2
    heart_amplitudes: tuple[float, ...] = (1.5e-3, 0.8e-3, 0.4e-3, 0.2e-3)
    heart_phases: tuple[float, ...] = (0.0, 0.9, 1.9, 2.8)
    variability: float = 0.0
    variability_frequency: float = 0.2
    rate_steps: tuple[RateStep, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        require_positive("respiration_rate", self.respiration_rate, "Hz")
        require_positive("heart_rate", self.heart_rate, "Hz")
        for amplitude in (*self.respiration_amplitudes, *self.heart_amplitudes):
            require_non_negative("amplitude", amplitude, "m")
        if len(self.heart_phases) < len(self.heart_amplitudes):
            raise InvalidParameterError(
                "heart_phases",
                len(self.heart_phases),
                f">= {len(self.heart_amplitudes)} entries (one a harmonic)",
            )
        if not 0.0 <= self.variability < 0.5:
            raise InvalidParameterError("variability", self.variability, "in [0, 0.5)")
        require_positive("variability_frequency", self.variability_frequency, "Hz")
        times = [step.time for step in self.rate_steps]
        if times != sorted(times):
            raise InvalidParameterError("rate_steps", times, "in increasing time order")
        for step in self.rate_steps:
            require_positive("rate_steps.rate", step.rate, "Hz")
        # All harmonics in one array, so that one sin and one cos call evaluate the motion.
        respiration = np.arange(1, len(self.respiration_amplitudes) + 1, dtype=float)
        heart = np.arange(1, len(self.heart_amplitudes) + 1, dtype=float)
        phases = np.array(self.heart_phases[: len(self.heart_amplitudes)], dtype=float)
        amplitudes = np.concatenate([self.respiration_amplitudes, self.heart_amplitudes])
        is_heart = np.concatenate([np.zeros(respiration.size), np.ones(heart.size)])
        all_phases = np.concatenate([np.zeros(respiration.size), phases])
        object.__setattr__(self, "_harmonics", TWO_PI * np.concatenate([respiration, heart]))
        object.__setattr__(self, "_is_heart", is_heart)
        object.__setattr__(self, "_phases", all_phases)
        object.__setattr__(self, "_amplitudes", amplitudes)
        object.__setattr__(self, "_offset", float(amplitudes @ np.sin(all_phases)))

    def heart_rate_at(self, time: Any) -> Any:
        """Instantaneous heart rate, Hz."""
        rate = self.heart_rate
        for step in self.rate_steps:
            if time >= step.time:
                rate = step.rate
        if self.variability:
            rate = rate * (
                1.0 + self.variability * np.sin(TWO_PI * self.variability_frequency * time)
            )
        return rate

    def heart_phase(self, time: Any) -> Any:
        """Heartbeat phase in cycles: the exact integral of :meth:`heart_rate_at` from 0."""
        cycles, start, rate = 0.0 * time, 0.0, self.heart_rate
        for step in self.rate_steps:
            if time >= step.time:
                cycles = cycles + self._rate_integral(rate, start, step.time)
                start, rate = step.time, step.rate
        return cycles + self._rate_integral(rate, start, time)

    def _rate_integral(self, rate: float, start: Any, stop: Any) -> Any:
        value = rate * (stop - start)
        if self.variability:
            w = TWO_PI * self.variability_frequency
            value = value + rate * self.variability * (np.cos(w * start) - np.cos(w * stop)) / w
        return value

    def surface_state(self, time):
        respiration_cycles = self.respiration_rate * time
        cycles = respiration_cycles + (self.heart_phase(time) - respiration_cycles) * self._is_heart
        rate = (
            self.respiration_rate
            + (self.heart_rate_at(time) - self.respiration_rate) * self._is_heart
        )
        angle = cycles * self._harmonics + self._phases
        displacement = self._amplitudes @ np.sin(angle) - self._offset
        velocity = (self._amplitudes * self._harmonics * rate) @ np.cos(angle)
        return displacement, velocity

    def max_frequency(self) -> float:
        """Highest frequency in the motion, Hz (without variability)."""
        rates = [self.heart_rate, *(step.rate for step in self.rate_steps)]
        return max(
            len(self.heart_amplitudes) * max(rates),
            len(self.respiration_amplitudes) * self.respiration_rate,
        )


#: Seconds over which a looped recording cross-fades from its end into its start.
LOOP_BLEND = 1.0
#: Grid on which recordings are resampled for filtering and looping, s.
PLAYBACK_STEP = 1e-3


def _smootherstep(fraction: NDArray[np.float64]) -> NDArray[np.float64]:
    """``6 t^5 - 15 t^4 + 10 t^3``: 0 to 1 with zero first and second derivatives at both ends."""
    return fraction**3 * (fraction * (6.0 * fraction - 15.0) + 10.0)


@dataclass(frozen=True)
class RecordedMotion(SurfaceMotion):
    """Playback of a recorded surface trajectory, smoothly interpolated.

    Parameters
    ----------
    time : ndarray
        Sample times, s, strictly increasing (need not be uniform).
    height : ndarray
        Surface height samples, m.
    end : {"loop", "hold"}
        After the last sample: start again, or hold the last height.
    lowpass_hz : float or None
        Zero-phase 2nd-order Butterworth low-pass applied (on a 1 kHz resampling) before
        playback, e.g. 5 Hz as the paper's bandwidth; None keeps the recording as is.
    source : str
        File name, for messages.

    The displacement is relative to the first sample played; a cubic spline gives continuous
    position and velocity. A recording's end does not meet its start, and joining them directly
    puts a step into the motion that the loop would see as an impact (a 1.7 m/s spike in the
    phantom recording). A looped recording therefore cross-fades: over its first ``LOOP_BLEND``
    seconds (at most a tenth of the record) it passes smoothly (a C2 smootherstep) from the
    record's last second into its first, and its period is the record's duration minus that
    second. ``end="hold"`` plays the record as it is.
    """

    time: NDArray[np.float64]
    height: NDArray[np.float64]
    end: str = "loop"
    lowpass_hz: float | None = None
    source: str = "<data>"

    def __post_init__(self) -> None:
        time = np.asarray(self.time, dtype=float)
        height = np.asarray(self.height, dtype=float)
        if time.size < 4 or time.shape != height.shape:
            raise InvalidDataError(self.source, f"has {time.size} samples; at least 4 are needed")
        check_increasing_time(self.source, time, None)
        if self.end not in ("loop", "hold"):
            raise InvalidParameterError("end", self.end, "'loop' or 'hold'")
        time = time - time[0]
        displacement = height - height[0]
        if self.lowpass_hz is not None or self.end == "loop":
            grid = np.arange(0.0, time[-1], PLAYBACK_STEP)
            displacement = CubicSpline(time, displacement)(grid)
            time = grid
        if self.lowpass_hz is not None:
            require_positive("lowpass_hz", self.lowpass_hz, "Hz")
            if 2 * self.lowpass_hz >= 1.0 / PLAYBACK_STEP:
                raise InvalidParameterError("lowpass_hz", self.lowpass_hz, "< 500 Hz")
            sections = butter(2, self.lowpass_hz, fs=1.0 / PLAYBACK_STEP, output="sos")
            displacement = sosfiltfilt(sections, displacement)
        if self.end == "loop":
            blend = max(2, round(min(LOOP_BLEND, 0.1 * time[-1]) / PLAYBACK_STEP))
            period_samples = time.size - blend
            weight = _smootherstep(np.arange(blend) / blend)
            looped = displacement[:period_samples].copy()
            looped[:blend] = weight * displacement[:blend] + (1.0 - weight) * (
                displacement[period_samples:]
            )
            looped -= looped[0]
            period = period_samples * PLAYBACK_STEP
            closed_time = np.append(time[:period_samples], period)
            spline = CubicSpline(closed_time, np.append(looped, looped[0]), bc_type="periodic")
        else:
            displacement = displacement - displacement[0]
            period = time[-1]
            spline = CubicSpline(time, displacement, bc_type="clamped")
        object.__setattr__(self, "_spline", spline)
        object.__setattr__(self, "_derivative", spline.derivative())
        object.__setattr__(self, "_period", float(period))

    @property
    def duration(self) -> float:
        return self._period

    def surface_state(self, time):
        if not isinstance(time, float | int):
            raise InvalidParameterError(
                "time",
                type(time).__name__,
                "a float (recorded motion does not convert to AutoDiff)",
            )
        if self.end == "loop":
            local = math.fmod(time, self._period)
        else:
            local = min(time, self._period)
            if time > self._period:
                return float(self._spline(local)), 0.0
        return float(self._spline(local)), float(self._derivative(local))

    def sample(self, time):
        local = np.mod(time, self._period) if self.end == "loop" else np.minimum(time, self._period)
        rate = self._derivative(local)
        if self.end == "hold":
            rate = np.where(time > self._period, 0.0, rate)
        return self._spline(local), rate


def read_motion_csv(
    path: str | Path, *, end: str = "loop", lowpass_hz: float | None = None
) -> RecordedMotion:
    """Read a recorded surface trajectory: columns ``t`` (s) and ``z`` (m) or ``z_mm`` (mm).

    Raises
    ------
    InvalidDataError
        Missing column, non-numeric or non-finite value, non-increasing time, too few samples.
    """
    table = read_csv_columns(path, ["t", ("z", "z_mm")], "t [s] and z [m] or z_mm [mm]")
    time = table.values["t"]
    check_increasing_time(table.source, time, table.lines)
    height = table.values["z"] if "z" in table.values else 1e-3 * table.values["z_mm"]
    return RecordedMotion(time, height, end=end, lowpass_hz=lowpass_hz, source=table.source)
