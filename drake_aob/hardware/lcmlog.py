"""LCM log files (``.lcmlog``), the format of ``lcm-logger``, ``lcm-logplayer`` and
``lcm.EventLog``: one event per message, each a big-endian header (sync word ``0xEDA1DA01``,
event number, microseconds of the epoch, channel and data lengths), the channel and the data.

``drake-aob run --log`` also writes, into the log only, one ``lcmt_drake_signal`` a cycle on
:data:`CONTROLLER_CHANNEL`: the controller's own signals (:data:`TRACE_SIGNALS`, named in its
``coord``), which no driver message carries, for ``drake-aob plot-log``.
"""

from __future__ import annotations

import struct
import time
from collections.abc import Iterator
from pathlib import Path
from typing import BinaryIO

import numpy as np
from drake import lcmt_drake_signal

from drake_aob.errors import InvalidDataError

#: The log-only channel of the controller's signals.
CONTROLLER_CHANNEL = "DRAKE_AOB_CONTROLLER"
#: The controller's signals a cycle: the force reading (N), the desired force (N), the force
#: controller's command (m/s^2), the AOB's active state (m/s^2; NaN without an AOB), the tool
#: tip's height (m, from the joints) and the supervisor's mode (drake_aob.design.safety).
TRACE_SIGNALS = (
    "measured_force",
    "desired_force",
    "control",
    "active_state",
    "tool_tip_z",
    "supervisor_mode",
)

#: The sync word that opens every event.
SYNC = 0xEDA1DA01
_HEADER = struct.Struct(">IqqII")


class LcmLogWriter:
    """Appends events to a new log file (the caller has checked it may be written)."""

    def __init__(self, path: Path):
        self._file: BinaryIO = open(path, "wb")  # noqa: SIM115 (closed by close())
        self._events = 0

    def write(self, channel: str, data: bytes, utime: int | None = None) -> None:
        """One message, stamped now unless ``utime`` (us of the epoch) is given."""
        name = channel.encode()
        stamp = round(time.time() * 1e6) if utime is None else utime
        self._file.write(_HEADER.pack(SYNC, self._events, stamp, len(name), len(data)))
        self._file.write(name)
        self._file.write(data)
        self._events += 1

    def close(self) -> None:
        self._file.close()


def read_lcm_log(path: Path) -> Iterator[tuple[int, str, bytes]]:
    """``(utime, channel, data)`` of each event of a log file."""
    with open(path, "rb") as file:
        while header := file.read(_HEADER.size):
            if len(header) < _HEADER.size:
                raise InvalidDataError(str(path), "a truncated event header (not an LCM log?)")
            sync, _, utime, channel_length, data_length = _HEADER.unpack(header)
            if sync != SYNC:
                raise InvalidDataError(str(path), f"an event without the sync word {SYNC:#x}")
            channel = file.read(channel_length).decode()
            yield utime, channel, file.read(data_length)


def trace_message(values: list[float], utime: int) -> bytes:
    """The encoded :data:`CONTROLLER_CHANNEL` message of one cycle's :data:`TRACE_SIGNALS`."""
    message = lcmt_drake_signal()
    message.timestamp, message.dim = utime, len(TRACE_SIGNALS)
    message.val, message.coord = values, list(TRACE_SIGNALS)
    return message.encode()


def read_controller_trace(path: Path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """``(times, signals)`` of a ``run --log`` file: s from its first cycle, and each of
    :data:`TRACE_SIGNALS` by name."""
    stamps, rows = [], []
    for _, channel, data in read_lcm_log(path):
        if channel == CONTROLLER_CHANNEL:
            message = lcmt_drake_signal.decode(data)
            stamps.append(message.timestamp)
            rows.append(dict(zip(message.coord, message.val, strict=True)))
    if not rows:
        raise InvalidDataError(
            str(path), f"no {CONTROLLER_CHANNEL} messages (not written by drake-aob run --log?)"
        )
    times = (np.asarray(stamps, dtype=float) - stamps[0]) * 1e-6
    return times, {name: np.array([row[name] for row in rows]) for name in TRACE_SIGNALS}
