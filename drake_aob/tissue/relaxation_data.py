"""Relaxation tests: the data set of Section 3 and its CSV format.

CSV format
----------
A header row naming at least the columns ``t`` (time, s), ``x`` (deformation, m) and ``f``
(force, N), in any order; extra columns are ignored. One sample per row, uniformly sampled,
time strictly increasing. Example::

    t,x,f
    0.000,0.0,0.0
    0.001,0.0,0.0012
    ...

:func:`read_relaxation_csv` rejects a file that is missing a column, has a field that is not a
finite number, non-increasing or non-uniform time, too few samples or no excitation, with an
:class:`~drake_aob.errors.InvalidDataError` that names the file, the line and the problem.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from drake_aob.data_files import check_increasing_time, read_csv_columns
from drake_aob.errors import InvalidDataError

REQUIRED_COLUMNS = ("t", "x", "f")
#: Fewest samples a relaxation test may have (the KB regression has three unknowns).
MIN_SAMPLES = 20
#: Smallest deformation range (m) that counts as an excitation.
MIN_DEFORMATION_RANGE = 1e-6
#: Default allowed deviation of a sample interval from the median one (fraction).
PERIOD_TOLERANCE = 0.01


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
            f"{period:.6g} s by more than {100 * period_tolerance:g} % (time must be uniform)",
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


def read_relaxation_csv(
    path: str | Path, *, period_tolerance: float = PERIOD_TOLERANCE
) -> RelaxationTest:
    """Read and validate a relaxation-test CSV (see the module docstring for the format).

    Parameters
    ----------
    path : str or Path
        The CSV file.
    period_tolerance : float
        Allowed relative deviation of each sample interval from the median interval.

    Raises
    ------
    InvalidDataError
        If the file is missing, malformed or fails validation; the message names the line.
    """
    table = read_csv_columns(path, REQUIRED_COLUMNS, "t [s], x [m], f [N]")
    time, deformation, force = (table.values[name] for name in REQUIRED_COLUMNS)
    validate_samples(
        table.source,
        time,
        deformation,
        force,
        lines=table.lines,
        period_tolerance=period_tolerance,
    )
    return RelaxationTest(time, deformation, force, source=table.source)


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
