"""Relaxation tests: the data set of Section 3 and its CSV format.

CSV format
----------
A header row naming the columns time, deformation and force, in any order; extra columns are
ignored. One sample per row, time strictly increasing. Example::

    t,x,f
    0.000,0.0,0.0
    0.001,0.0,0.0012
    ...

The files materials-testing machines write are read as they are:

* **names and units**: ``t``, ``x``, ``f`` in SI units (s, m, N), or with a unit suffix
  (``t_s``/``t_ms``, ``x_m``/``x_mm``/``x_um``, ``f_N``/``f_mN``/``f_kN``), or with a units row
  under the header (``(s),(mm),(N)``), or any header with a ``columns`` mapping
  (``{"t": "Time", "x": "Position", "f": "Load"}``) and ``units`` (``{"x": "mm"}``); a unit
  given twice and differently is an error;
* **separators**: a comma, or a semicolon or tab with a decimal comma (``data_files``);
* **sampling**: a non-uniform clock is an error that names the line, unless resampling is asked
  for (``resample``: an interval in s, or ``"auto"`` for the median interval): the samples are
  then interpolated linearly onto a uniform grid (the discrete-time models take the deformation
  as linear between samples anyway), and the test's ``notes`` say so, with the worst glitch;
* **long records** (``decimate="auto"``, more than ``MAX_FIT_SAMPLES`` samples) are decimated
  by the largest factor that keeps the deformation path within 0.5 % of its range and at least
  20 samples on the loading (the force averaged over each kept sample's neighbourhood, a
  centred window, so without delay); the notes say by how much.

Every problem is an :class:`~drake_aob.errors.InvalidDataError` naming the file, the line and
the problem.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from drake_aob.data_files import CsvHeader, check_increasing_time, read_csv
from drake_aob.errors import InvalidDataError, InvalidParameterError

REQUIRED_COLUMNS = ("t", "x", "f")
#: Fewest samples a relaxation test may have (the KB regression has three unknowns).
MIN_SAMPLES = 20
#: Smallest deformation range (m) that counts as an excitation.
MIN_DEFORMATION_RANGE = 1e-6
#: Largest deformation (m) a soft-tissue test plausibly has: beyond it, the unit is wrong.
MAX_PLAUSIBLE_DEFORMATION = 0.5
#: Default allowed deviation of a sample interval from the median one (fraction).
PERIOD_TOLERANCE = 0.01
#: Records longer than this are decimated for the fit when asked (``decimate="auto"``).
MAX_FIT_SAMPLES = 20000
#: SI factor of each unit a column may be in, by quantity.
UNITS = {
    "t": {"s": 1.0, "ms": 1e-3, "min": 60.0},
    "x": {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6, "µm": 1e-6},
    "f": {"N": 1.0, "mN": 1e-3, "kN": 1e3},
}
QUANTITIES = {"t": "time", "x": "deformation", "f": "force"}


@dataclass(frozen=True)
class RelaxationTest:
    """One relaxation test: uniformly sampled deformation and force.

    Parameters
    ----------
    time : ndarray
        Sample times, s, strictly increasing and uniform.
    deformation : ndarray
        Tool penetration, m.
    force : ndarray
        Measured contact force, N.
    source : str
        Where the data came from (file name), for messages.
    """

    time: NDArray[np.float64]
    deformation: NDArray[np.float64]
    force: NDArray[np.float64]
    source: str = "<data>"
    notes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        for name in ("time", "deformation", "force"):
            object.__setattr__(self, name, np.asarray(getattr(self, name), dtype=float))
        if not self.time.shape == self.deformation.shape == self.force.shape:
            raise InvalidDataError(self.source, "time, deformation and force differ in length")
        validate_samples(self.source, self.time, self.deformation, self.force)

    @property
    def sample_period(self) -> float:
        """Median sample interval, s."""
        return float(np.median(np.diff(self.time)))

    @property
    def num_samples(self) -> int:
        return int(self.time.size)

    @property
    def duration(self) -> float:
        """s, from the first to the last sample."""
        return float(self.time[-1] - self.time[0])

    def loading_mask(self) -> NDArray[np.bool_]:
        """The transient: from the first change of the deformation until 1 s (or five loading
        durations, if longer) after its last change; the rest is the hold."""
        step = np.abs(np.diff(self.deformation, prepend=self.deformation[0]))
        moving = np.flatnonzero(step > 1e-4 * max(float(np.ptp(self.deformation)), 1e-30))
        mask = np.zeros(self.time.size, dtype=bool)
        if moving.size == 0:
            return mask
        end = self.time[moving[-1]]
        settle = max(1.0, 5.0 * (end - self.time[moving[0]]))
        mask[moving[0] : int(np.searchsorted(self.time, end + settle, side="right"))] = True
        return mask


def validate_samples(
    source: str,
    time: NDArray[np.float64],
    deformation: NDArray[np.float64],
    force: NDArray[np.float64],
    *,
    lines: list[int] | None = None,
    period_tolerance: float = PERIOD_TOLERANCE,
) -> None:
    """Raise :class:`InvalidDataError` if the samples cannot be a relaxation test.

    ``lines`` gives the file line of each sample, so that messages name file lines; without it
    they name sample indices.
    """

    def where(index: int) -> str:
        return f"line {lines[index]}" if lines is not None else f"sample {index}"

    if time.size < MIN_SAMPLES:
        raise InvalidDataError(
            source, f"has {time.size} samples; a relaxation test needs at least {MIN_SAMPLES}"
        )
    for name, values in (("t", time), ("x", deformation), ("f", force)):
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise InvalidDataError(source, f"{where(int(bad[0]))}: column '{name}' is not finite")
    check_increasing_time(source, time, lines)
    intervals = np.diff(time)
    period = float(np.median(intervals))
    uneven = np.flatnonzero(np.abs(intervals - period) > period_tolerance * period)
    if uneven.size:
        index = int(uneven[0]) + 1
        raise InvalidDataError(
            source,
            f"{where(index)}: sample interval {intervals[index - 1]:.6g} s differs from the median "
            f"{period:.6g} s by more than {100 * period_tolerance:g} % (time must be uniform; "
            "--resample DT or --resample auto puts the samples on a uniform grid)",
        )
    largest = float(np.max(np.abs(deformation)))
    if largest > MAX_PLAUSIBLE_DEFORMATION:
        index = int(np.argmax(np.abs(deformation)))
        raise InvalidDataError(
            source,
            f"{where(index)}: deformation {deformation[index]:g} m is not plausible for a "
            f"tissue test (> {MAX_PLAUSIBLE_DEFORMATION:g} m): is 'x' in mm? name the column "
            "x_mm, add a units row, or pass --units x=mm",
        )
    spread = float(np.ptp(deformation))
    if spread < MIN_DEFORMATION_RANGE:
        raise InvalidDataError(
            source,
            f"no excitation: deformation 'x' varies by {spread:.3g} m, less than "
            f"{MIN_DEFORMATION_RANGE:g} m (a relaxation test needs a position step)",
        )
    if float(np.ptp(force)) == 0.0:
        raise InvalidDataError(source, "no excitation: force 'f' is constant")
    deepest = int(np.argmax(deformation))
    if (
        deformation[deepest] > 0.0
        and np.median(force[deformation > 0.5 * deformation[deepest]]) < 0
    ):
        raise InvalidDataError(
            source,
            f"{where(deepest)}: force {force[deepest]:g} N is negative where the tool is deepest "
            "(compression is positive here): negate the force column (or the deformation)",
        )


def _canonical_unit(quantity: str, unit: str) -> str:
    """``unit`` spelt as in :data:`UNITS` (matched without case), or as given if unknown."""
    for known in UNITS[quantity]:
        if known.lower() == unit.lower():
            return known
    return unit


def _resolve_columns(
    header: CsvHeader,
    source: str,
    columns: Mapping[str, str] | None,
    units: Mapping[str, str] | None,
) -> tuple[list[str], dict[str, str]]:
    """The file columns of t, x, f and the unit each is in."""
    names, lower = header.names, {name.lower(): name for name in header.names}
    chosen, found_units = [], {}
    for quantity in ("t", "x", "f"):
        if columns and quantity in columns:
            name = columns[quantity]
            if name not in names:
                raise InvalidDataError(
                    source,
                    f"line {header.line}: no column {name!r} (given for {quantity}; found "
                    f"{', '.join(repr(n) for n in names)})",
                )
            unit = None
        elif quantity in names:
            name, unit = quantity, None
        else:
            suffixed = [
                (lower[f"{quantity}_{u}".lower()], u)
                for u in UNITS[quantity]
                if f"{quantity}_{u}".lower() in lower
            ]
            if not suffixed:
                options = ", ".join(f"{quantity}_{u}" for u in UNITS[quantity])
                raise InvalidDataError(
                    source,
                    f"line {header.line}: header lacks a {QUANTITIES[quantity]} column: "
                    f"{quantity} or {options} (found {', '.join(repr(n) for n in names)}; "
                    "or name it with --columns)",
                )
            name, unit = suffixed[0]
        sources = [
            (label, _canonical_unit(quantity, value))
            for label, value in (
                ("column name", unit),
                ("units row", header.units.get(name)),
                ("--units", units.get(quantity) if units else None),
            )
            if value is not None
        ]
        if len({value for _, value in sources}) > 1:
            described = ", ".join(f"{label} says {value}" for label, value in sources)
            raise InvalidDataError(source, f"column {name!r}: conflicting units ({described})")
        unit = sources[0][1] if sources else next(iter(UNITS[quantity]))
        if unit not in UNITS[quantity]:
            raise InvalidDataError(
                source,
                f"column {name!r}: unit {unit!r} is not a {QUANTITIES[quantity]} unit "
                f"(one of {', '.join(UNITS[quantity])})",
            )
        chosen.append(name)
        found_units[quantity] = unit
    return chosen, found_units


def resample_uniformly(
    time: NDArray[np.float64], *signals: NDArray[np.float64], interval: float
) -> tuple[NDArray[np.float64], ...]:
    """``signals`` interpolated linearly onto ``t0, t0 + interval, ...`` (within the record)."""
    grid = time[0] + interval * np.arange(int(np.floor((time[-1] - time[0]) / interval + 1e-9)) + 1)
    return (grid, *(np.interp(grid, time, signal) for signal in signals))


def decimation_factor(
    time: NDArray[np.float64], deformation: NDArray[np.float64], max_samples: int
) -> int:
    """The largest factor (1 for short records) keeping the deformation path within 0.5 % of
    its range under linear interpolation, and >= 20 samples on the loading."""
    if time.size <= max_samples:
        return 1
    spread = float(np.ptp(deformation))
    moving = np.flatnonzero(np.abs(np.diff(deformation)) > 1e-4 * spread)
    loading = int(moving[-1] - moving[0] + 1) if moving.size else time.size
    best = 1
    for factor in range(2, max(2, time.size // max_samples * 4) + 1):
        if loading / factor < 20:
            break
        kept = np.arange(0, time.size, factor)
        path = np.interp(np.arange(time.size), kept, deformation[kept])
        if np.max(np.abs(path - deformation)) > 0.005 * spread:
            break
        best = factor
    return best


def read_relaxation_csv(
    path: str | Path,
    *,
    period_tolerance: float = PERIOD_TOLERANCE,
    columns: Mapping[str, str] | None = None,
    units: Mapping[str, str] | None = None,
    resample: float | str | None = None,
    decimate: str | int | None = None,
) -> RelaxationTest:
    """Read and validate a relaxation-test CSV (see the module docstring for the format).

    Parameters
    ----------
    path : str or Path
        The CSV file.
    period_tolerance : float
        Allowed relative deviation of each sample interval from the median interval.
    columns : mapping, optional
        File column of ``"t"``, ``"x"``, ``"f"`` when the header does not name them so.
    units : mapping, optional
        Unit of ``"t"``, ``"x"``, ``"f"`` (``"ms"``, ``"mm"``, ``"mN"``, ...).
    resample : float or "auto", optional
        Put the samples on a uniform grid of this interval (s; "auto": the median interval).
    decimate : "auto" or int, optional
        Decimate a long record for the fit ("auto": see the module docstring) or by a factor.

    Raises
    ------
    InvalidDataError
        If the file is missing, malformed or fails validation; the message names the line.
    """
    source = str(path)
    resolved: dict[str, str] = {}

    def choose(header: CsvHeader) -> list[str]:
        chosen, found = _resolve_columns(header, source, columns, units)
        resolved.update(found)
        return chosen

    table = read_csv(path, choose)
    names = list(table.values)
    time, deformation, force = (
        table.values[name] * UNITS[quantity][resolved[quantity]]
        for name, quantity in zip(names, ("t", "x", "f"), strict=True)
    )
    notes = []
    converted = [f"{q} in {u}" for q, u in resolved.items() if UNITS[q][u] != 1.0]
    if converted:
        notes.append(f"read {', '.join(converted)} (converted to SI)")
    if resample is not None:
        check_increasing_time(source, time, table.lines)
        intervals = np.diff(time)
        median = float(np.median(intervals))
        if resample == "auto":
            interval = median
        else:
            interval = float(resample)
            if not (math.isfinite(interval) and 0.0 < interval < time[-1] - time[0]):
                raise InvalidParameterError(
                    "resample", resample, "> 0 s and shorter than the record, or 'auto'"
                )
        worst = int(np.argmax(np.abs(intervals - median)))
        time, deformation, force = resample_uniformly(time, deformation, force, interval=interval)
        notes.append(
            f"resampled onto a uniform {interval:g} s grid ({time.size} samples; the most "
            f"irregular interval was {intervals[worst]:.6g} s at line {table.lines[worst + 1]})"
        )
        lines = None
    else:
        lines = table.lines
    validate_samples(
        source, time, deformation, force, lines=lines, period_tolerance=period_tolerance
    )
    factor = 1
    if decimate == "auto":
        factor = decimation_factor(time, deformation, MAX_FIT_SAMPLES)
    elif decimate is not None:
        factor = int(decimate)
        if factor < 1:
            raise InvalidParameterError("decimate", decimate, "an integer >= 1, or 'auto'")
    if factor > 1:
        window = np.ones(factor) / factor
        smoothed = np.convolve(force, window, mode="same")
        kept = np.arange(0, time.size, factor)
        notes.append(
            f"decimated by {factor} for the fit ({time.size} -> {kept.size} samples; the "
            "deformation path is kept within 0.5 % of its range)"
        )
        time, deformation, force = time[kept], deformation[kept], smoothed[kept]
    return RelaxationTest(time, deformation, force, source=source, notes=tuple(notes))


def write_relaxation_csv(
    test: RelaxationTest, path: str | Path, *, overwrite: bool = False
) -> Path:
    """Write ``test`` in the CSV format; refuse to replace an existing file unless ``overwrite``."""
    target = Path(path)
    if target.exists() and not overwrite:
        raise InvalidDataError(str(target), "exists already; pass overwrite=True to replace it")
    target.parent.mkdir(parents=True, exist_ok=True)
    with open(target, "w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(REQUIRED_COLUMNS)
        for t, x, f in zip(test.time, test.deformation, test.force, strict=True):
            writer.writerow((f"{t:.6f}", f"{x:.9e}", f"{f:.9e}"))
    return target
