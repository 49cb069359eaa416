"""Reading numeric CSV files (relaxation tests, recorded motion) with line-exact errors.

A file has one header row naming its columns; extra columns are ignored and blank lines skipped.
Every problem is an :class:`~drake_aob.errors.InvalidDataError` naming the file and the line.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from drake_aob.errors import InvalidDataError


@dataclass(frozen=True)
class CsvColumns:
    """Columns read from a CSV file.

    Attributes
    ----------
    values : dict
        Column name (as found in the header) -> float samples.
    lines : list of int
        File line of each sample, for messages.
    source : str
        The file name.
    """

    values: dict[str, NDArray[np.float64]]
    lines: list[int]
    source: str


def read_csv_columns(
    path: str | Path,
    columns: Sequence[str | tuple[str, ...]],
    description: str,
    *,
    optional: Sequence[str] = (),
) -> CsvColumns:
    """Read the named columns of a CSV file as floats.

    Parameters
    ----------
    path : str or Path
        The file.
    columns : sequence
        Each entry a column name, or a tuple of alternative names of which the first present is
        read (e.g. ``("z", "z_mm")``).
    description : str
        What the columns mean, for the missing-column message (``"t [s], x [m], f [N]"``).
    optional : sequence of str
        Columns read when the header has them (and checked as strictly as the others).
    """
    source = str(path)
    try:
        handle = open(path, newline="", encoding="utf-8-sig")  # noqa: SIM115 (closed below)
    except OSError as error:
        raise InvalidDataError(source, f"cannot be read ({error.strerror})") from None
    with handle:
        reader = csv.reader(handle)
        header = next(reader, None)
        while header is not None and not any(cell.strip() for cell in header):
            header = next(reader, None)
        if header is None:
            raise InvalidDataError(source, f"is empty (expected a header row with {description})")
        names = [cell.strip() for cell in header]
        chosen, missing = [], []
        for wanted in columns:
            options = (wanted,) if isinstance(wanted, str) else wanted
            present = [name for name in options if name in names]
            if present:
                chosen.append(present[0])
            else:
                missing.append(" or ".join(options))
        if missing:
            raise InvalidDataError(
                source,
                f"line {reader.line_num}: header lacks column(s) {', '.join(missing)} "
                f"(found {', '.join(repr(n) for n in names)}; need {description})",
            )
        chosen += [name for name in optional if name in names and name not in chosen]
        indices = [names.index(name) for name in chosen]
        rows: list[list[float]] = []
        lines: list[int] = []
        for row in reader:
            if not any(cell.strip() for cell in row):
                continue
            line = reader.line_num
            if len(row) < len(names):
                raise InvalidDataError(
                    source, f"line {line}: has {len(row)} fields, the header has {len(names)}"
                )
            values = []
            for name, index in zip(chosen, indices, strict=True):
                text = row[index].strip()
                try:
                    value = float(text)
                except ValueError:
                    raise InvalidDataError(
                        source, f"line {line}: column '{name}' value {text!r} is not a number"
                    ) from None
                if not math.isfinite(value):
                    raise InvalidDataError(
                        source, f"line {line}: column '{name}' value {text!r} is not finite"
                    )
                values.append(value)
            rows.append(values)
            lines.append(line)
    data = np.array(rows, dtype=float).reshape(-1, len(chosen))
    return CsvColumns({name: data[:, i] for i, name in enumerate(chosen)}, lines, source)


def check_increasing_time(source: str, time: NDArray[np.float64], lines: list[int] | None) -> None:
    """Raise unless ``time`` strictly increases (naming the first offending line or sample)."""
    bad = np.flatnonzero(np.diff(time) <= 0.0)
    if bad.size:
        index = int(bad[0]) + 1
        where = f"line {lines[index]}" if lines is not None else f"sample {index}"
        raise InvalidDataError(
            source,
            f"{where}: time {time[index]:g} s does not increase (previous sample "
            f"{time[index - 1]:g} s)",
        )
