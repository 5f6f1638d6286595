"""User input quoted in messages: printable, on one line, and short.

A message may echo a key, a value or a path that a user (or a broken file) gave; a
megabyte of it, or a terminal escape sequence, must never reach the terminal whole.
"""

from __future__ import annotations

import re
import reprlib

MAX_ECHO = 80
"""Characters of quoted input a message keeps (its head, then how long it was)."""

_CUT = re.compile(r"\.\.\. \(\d+ characters\)")
_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxlist, _REPR.maxtuple, _REPR.maxdict = 3, 6, 6, 6
_REPR.maxstring, _REPR.maxother, _REPR.maxlong = 60, 60, 40


def shown(text: str, limit: int = MAX_ECHO) -> str:
    """`text` with control characters escaped (\\n, \\x1b) and cut after `limit` characters."""
    safe = "".join(c if c.isprintable() else c.encode("unicode_escape").decode() for c in text)
    if len(safe) <= limit or _CUT.fullmatch(safe[limit:]):  # short, or cut already
        return safe
    return f"{safe[:limit]}... ({len(text)} characters)"


def shown_value(value: object, limit: int = MAX_ECHO) -> str:
    """A value's repr for a message, bounded in depth and length before it is even built."""
    return shown(_REPR.repr(value), limit)


def number(value: float) -> str:
    """The shortest text that reads back as `value`: 1.0000001 must not show as 1."""
    if isinstance(value, float):
        short = f"{value:g}"
        return short if float(short) == value else repr(value)
    return shown(str(value))


def error_line(error: BaseException) -> str:
    """An exception as one line, its type first: what a user's code raised, reported."""
    lines = str(error).splitlines()
    return f"{type(error).__name__}: {shown(lines[0])}" if lines else type(error).__name__
