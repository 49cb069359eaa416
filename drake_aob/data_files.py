"""Reading numeric CSV files (relaxation tests, recorded motion) with line-exact errors.

A file has one header row naming its columns, optionally followed by a units row (``(s),(mm),(N)``
or ``s;mm;N``: cells that are all units, in brackets or not), as materials-testing machines
write them; extra columns are ignored and blank lines skipped. The separator is a comma, or a
semicolon or tab when the header has one; with those a decimal comma (``1,25``) is read as a
decimal point. Every problem is an :class:`~drake_aob.errors.InvalidDataError` naming the file,
the line and the column.
"""

from __future__ import annotations

import csv
import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from drake_aob.errors import InvalidDataError

#: Units a units row may hold (lower case), beyond which a row is data, not units.
KNOWN_UNITS = frozenset(
    {"s", "ms", "min", "m", "cm", "mm", "um", "µm", "n", "mn", "kn", "hz", "1", "-", "%"}
)
_BRACKETS = re.compile(r"^[\(\[\{]\s*(.*?)\s*[\)\]\}]$")


@dataclass(frozen=True)
class CsvHeader:
    """What a file's first rows say: column names and, from a units row, their units."""

    names: list[str]
    units: dict[str, str]
    delimiter: str
    decimal_comma: bool
    line: int = 1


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
    units : dict
        Column name -> unit of the file's units row (empty without one).
    """

    values: dict[str, NDArray[np.float64]]
    lines: list[int]
    source: str
    units: dict[str, str] = field(default_factory=dict)


def unit_of(cell: str) -> str | None:
    """The unit a units-row cell names (``"(mm)" -> "mm"``), or None if it is no unit."""
    text = cell.strip()
    match = _BRACKETS.match(text)
    if match:
        text = match.group(1)
    return text if text.lower() in KNOWN_UNITS else None


def _is_number(text: str, decimal_comma: bool) -> bool:
    try:
        float(text.replace(",", ".") if decimal_comma else text)
    except ValueError:
        return False
    return True


def read_csv(
    path: str | Path,
    choose: Callable[[CsvHeader], list[str]],
    *,
    optional: Sequence[str] = (),
) -> CsvColumns:
    """Read the columns ``choose(header)`` names (and ``optional`` ones present) as floats.

    ``choose`` raises :class:`InvalidDataError` when the header lacks what it needs.
    """
    source = str(path)
    try:
        handle = open(path, newline="", encoding="utf-8-sig")  # noqa: SIM115 (closed below)
    except OSError as error:
        raise InvalidDataError(source, f"cannot be read ({error.strerror})") from None
    with handle:
        try:
            text = handle.read()
        except UnicodeDecodeError:
            raise InvalidDataError(source, "is not UTF-8 text (a CSV file was expected)") from None
    first = next((line for line in text.splitlines() if line.strip()), "")
    delimiter = ";" if ";" in first else "\t" if "\t" in first else ","
    decimal_comma = delimiter != ","
    reader = csv.reader(text.splitlines(), delimiter=delimiter)
    header = next(reader, None)
    while header is not None and not any(cell.strip() for cell in header):
        header = next(reader, None)
    if header is None:
        raise InvalidDataError(source, "is empty (expected a header row naming its columns)")
    header_line = reader.line_num
    names = [cell.strip() for cell in header]
    rows = [(reader.line_num, row) for row in reader if any(cell.strip() for cell in row)]
    units: dict[str, str] = {}
    if rows:
        cells = rows[0][1]
        found = [unit_of(cell) for cell in cells]
        if (
            cells
            and all(
                unit is not None or not cell.strip()
                for unit, cell in zip(found, cells, strict=False)
            )
            and not any(_is_number(cell, decimal_comma) for cell in cells if cell.strip() != "1")
        ):
            units = {name: unit for name, unit in zip(names, found, strict=False) if unit}
            rows = rows[1:]
    chosen = choose(CsvHeader(names, units, delimiter, decimal_comma, header_line))
    chosen += [name for name in optional if name in names and name not in chosen]
    indices = [names.index(name) for name in chosen]
    values_by_row: list[list[float]] = []
    lines: list[int] = []
    for line, row in rows:
        if len(row) < len(names):
            raise InvalidDataError(
                source, f"line {line}: has {len(row)} fields, the header has {len(names)}"
            )
        values = []
        for name, index in zip(chosen, indices, strict=True):
            cell = row[index].strip()
            try:
                value = float(cell.replace(",", ".") if decimal_comma else cell)
            except ValueError:
                raise InvalidDataError(
                    source, f"line {line}: column '{name}' value {cell!r} is not a number"
                ) from None
            if not math.isfinite(value):
                raise InvalidDataError(
                    source, f"line {line}: column '{name}' value {cell!r} is not finite"
                )
            values.append(value)
        values_by_row.append(values)
        lines.append(line)
    data = np.array(values_by_row, dtype=float).reshape(-1, len(chosen))
    return CsvColumns(
        {name: data[:, i] for i, name in enumerate(chosen)},
        lines,
        source,
        {name: units[name] for name in chosen if name in units},
    )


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

    def choose(header: CsvHeader) -> list[str]:
        chosen, missing = [], []
        for wanted in columns:
            options = (wanted,) if isinstance(wanted, str) else wanted
            present = [name for name in options if name in header.names]
            if present:
                chosen.append(present[0])
            else:
                missing.append(" or ".join(options))
        if missing:
            raise InvalidDataError(
                str(path),
                f"line {header.line}: header lacks column(s) {', '.join(missing)} "
                f"(found {', '.join(repr(n) for n in header.names)}; need {description})",
            )
        return chosen

    return read_csv(path, choose, optional=optional)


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
