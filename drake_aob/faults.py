"""Faults to inject into a simulation: what can go wrong at a beating heart, and when.

A fault is ``NAME[:key=value,...]`` on the command line (``drake-aob simulate ... --fault
spike:start=8,magnitude=4``), a :class:`FaultSpec` in Python. Every fault has a ``start`` time
and a ``duration`` (s); the rest depends on its kind (defaults in :data:`FAULT_KINDS`):

==================  =========================================================================
``spike``           the force reading jumps by ``magnitude`` N (default 4 N, 2 ms)
``dropout``         no new sample: the reading holds its last value (default 50 ms)
``nan``             the reading is NaN (default 20 ms)
``stuck``           the reading is stuck at ``value`` N (default: the last reading; 200 ms)
``bias-drift``      the reading drifts by ``rate`` N/s (default 0.5 N/s, 2 s)
``noise-burst``     ``std`` N of extra white noise (default 0.3 N, 0.5 s)
``stiffness-jump``  the tissue's stiffness times ``factor`` (default 4, 2 s)
``contact-loss``    the surface jumps ``depth`` m away from the tool in 5 ms (default 10 mm), and
                    comes back over 0.2 s after ``duration`` (default 0.5 s)
``arrhythmia``      the heart rate times ``factor`` (default 1.3, 3 s; synthetic heart only)
``tool-position``   the measured tool position (what the feed-forward, the estimators, the
                    impedance law and the supervisor read; not the arm's joint state) is off
                    by ``bias`` m along z and ``noise_std`` m of white noise per axis and
                    sample (default 0.5 mm and 0.02 mm, 2 s): a kinematic calibration shift
                    and encoder or link-flexibility error
==================  =========================================================================

This module parses and validates them; :mod:`drake_aob.systems.faults` injects them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from drake_aob.errors import InvalidParameterError

#: Fault kind -> its parameters with their defaults (start and duration first).
FAULT_KINDS: dict[str, dict[str, float | None]] = {
    "spike": {"start": 8.0, "duration": 0.002, "magnitude": 4.0},
    "dropout": {"start": 8.0, "duration": 0.05},
    "nan": {"start": 8.0, "duration": 0.02},
    "stuck": {"start": 8.0, "duration": 0.2, "value": None},
    "bias-drift": {"start": 8.0, "duration": 2.0, "rate": 0.5},
    "noise-burst": {"start": 8.0, "duration": 0.5, "std": 0.3},
    "stiffness-jump": {"start": 8.0, "duration": 2.0, "factor": 4.0},
    "contact-loss": {"start": 8.0, "duration": 0.5, "depth": 0.01},
    "arrhythmia": {"start": 8.0, "duration": 3.0, "factor": 1.3},
    "tool-position": {"start": 8.0, "duration": 2.0, "bias": 5e-4, "noise_std": 2e-5},
}
#: Faults of the force reading (the sensor path), as opposed to the tissue or its motion.
SENSOR_FAULTS = ("spike", "dropout", "nan", "stuck", "bias-drift", "noise-burst")
#: Faults of the measured tool position.
POSITION_FAULTS = ("tool-position",)
#: Allowed range of each parameter (inclusive bounds; None: unbounded).
RANGES = {
    "start": (0.0, None),
    "duration": (1e-3, None),
    "magnitude": (-50.0, 50.0),
    "value": (-50.0, 50.0),
    "rate": (-10.0, 10.0),
    "std": (0.0, 10.0),
    "factor": (0.05, 20.0),
    "depth": (0.0, 0.1),
    # Tool-position errors, m: beyond a centimetre it is not a measurement error.
    "bias": (-0.01, 0.01),
    "noise_std": (0.0, 0.005),
}


@dataclass(frozen=True)
class FaultSpec:
    """One fault: its kind and parameters (SI units), all validated.

    Attributes:
        kind: one of :data:`FAULT_KINDS`.
        parameters: every parameter of the kind (defaults filled in).
    """

    kind: str
    parameters: dict[str, float | None] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.kind not in FAULT_KINDS:
            raise InvalidParameterError("fault", self.kind, f"one of {', '.join(FAULT_KINDS)}")
        known = FAULT_KINDS[self.kind]
        unknown = sorted(set(self.parameters) - set(known))
        if unknown:
            raise InvalidParameterError(
                f"fault {self.kind}", unknown[0], f"one of its parameters: {', '.join(known)}"
            )
        merged = {**known, **self.parameters}
        for name, value in merged.items():
            if value is None:
                continue
            if not (isinstance(value, int | float) and math.isfinite(value)):
                raise InvalidParameterError(f"fault {self.kind} {name}", value, "a finite number")
            low, high = RANGES[name]
            if value < low or (high is not None and value > high):
                bound = f"in [{low:g}, {high:g}]" if high is not None else f">= {low:g}"
                raise InvalidParameterError(f"fault {self.kind} {name}", value, bound)
        object.__setattr__(self, "parameters", merged)

    @property
    def start(self) -> float:
        return float(self.parameters["start"])

    @property
    def end(self) -> float:
        return self.start + float(self.parameters["duration"])

    def active(self, time: float) -> bool:
        return self.start <= time < self.end

    def describe(self) -> dict[str, float | str | None]:
        """JSON-ready: the kind and every parameter."""
        return {"kind": self.kind, **self.parameters}


def parse_fault(text: str) -> FaultSpec:
    """``NAME[:key=value,...]`` -> :class:`FaultSpec` (errors name the part that is wrong)."""
    name, _, rest = text.strip().partition(":")
    parameters: dict[str, float | None] = {}
    if rest.strip():
        for item in rest.split(","):
            key, separator, value = item.partition("=")
            key = key.strip()
            if not separator or not key:
                raise InvalidParameterError("--fault", text, "NAME[:key=value,...]")
            try:
                parameters[key] = float(value)
            except ValueError:
                raise InvalidParameterError(
                    f"fault {name} {key}", value.strip(), "a number"
                ) from None
    return FaultSpec(name.strip(), parameters)
