"""Is a log whole, cut short, or corrupt? Reading with chunk CRCs checked, and checking
that each tick read back is a state a run can have.

A killed run leaves a file that stops in the middle of a record: reading it ends in
an end-of-file error, and everything before is good. Flipped bits show as a chunk
whose CRC (or zstd frame) does not match, or as any other broken record, and
everything from that chunk on is unusable. A file that ends in MCAP's closing magic
was written to its end, so even an end-of-file error inside it is corruption (a
damaged length field). Logs written without CRCs (CRC 0) are read as before.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from mcap.exceptions import EndOfFile, InvalidMagic
from mcap.records import Footer, Header
from mcap.stream_reader import StreamReader

from socs_mj.io.log.schema import LogError

MAGIC = b"\x89MCAP0\r\n"
_CUT = (EndOfFile, struct.error)  # what reading past the end of a cut file raises


@dataclass
class Records:
    """Every record read, in order, and how the reading ended."""

    records: list
    complete: bool  # the footer was read
    error: str = ""  # why reading stopped early
    corrupt: bool = False  # it stopped on damage, not at the end of a cut file


def read_checked(path: str | Path) -> Records:
    """The records of an MCAP file, chunk CRCs checked; LogError if it is not MCAP."""
    try:
        with open(path, "rb") as stream:
            size = stream.seek(0, 2)
            stream.seek(max(size - len(MAGIC), 0))
            closed = stream.read() == MAGIC
            stream.seek(0)
            found = _read_all(stream, size, path)
    except OSError as err:
        raise LogError(f"{path}: cannot read: {err.strerror or err}") from None
    if not found.records or not isinstance(found.records[0], Header):
        raise LogError(f"{path}: not an MCAP file")
    if found.error and closed:
        found.corrupt = True
    return found


def _read_all(stream, size: int, path) -> Records:
    """Read records until the footer or the first failure, which it classifies."""
    reader = StreamReader(stream, validate_crcs=True, record_size_limit=size)
    found = Records(records=[], complete=False)
    try:
        for record in reader.records:
            found.records.append(record)
            found.complete |= isinstance(record, Footer)
    except Exception as err:  # a damaged or cut file ends in any kind of broken record
        if not found.records:
            detail = "" if isinstance(err, InvalidMagic) else f" ({_why(err)})"
            raise LogError(f"{path}: not an MCAP file{detail}") from None
        found.error = _why(err)
        found.corrupt = not isinstance(err, _CUT)
    return found


def _why(err: Exception) -> str:
    text = str(err).splitlines()[0] if str(err) else ""
    return f"{type(err).__name__}: {text}" if text else type(err).__name__


def first_invalid_tick(
    times: np.ndarray, robots: np.ndarray, velocities: np.ndarray, particles: np.ndarray
) -> int | None:
    """The first tick whose state no run can have (non-finite, or time not advancing)."""
    bad = ~np.isfinite(times)
    for state in (robots, velocities, particles):
        bad |= ~np.isfinite(state).all(axis=tuple(range(1, state.ndim)))
    bad[1:] |= ~(np.diff(times) > 0)
    first = np.flatnonzero(bad)
    return int(first[0]) if len(first) else None
