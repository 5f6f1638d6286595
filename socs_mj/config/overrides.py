"""--set overrides: parsing 'key=value' and setting dotted keys in the raw TOML dict,
before validation sees it."""

from __future__ import annotations

import copy
import re
import sys
import tomllib
from collections.abc import Mapping

from socs_mj.config.reader import MAX_DEPTH, nesting_depth
from socs_mj.config.schema import ScenarioError

KEY_RE = re.compile(r"[A-Za-z0-9_-]+(\.[A-Za-z0-9_-]+)*")
"""Dotted bare TOML keys: what an override key, and a bundled scenario name, may be."""


def _split_key(key: object, source: str) -> list[str]:
    """A dotted override key ('flock.split') as its parts; anything else is refused."""
    if not isinstance(key, str) or not KEY_RE.fullmatch(key):
        raise ScenarioError(
            source, str(key), "override key must be dotted bare keys, e.g. flock.split"
        )
    parts = key.split(".")
    if len(parts) > MAX_DEPTH:
        raise ScenarioError(source, key, f"override key has more than {MAX_DEPTH} dotted parts")
    return parts


def parse_override(text: str) -> tuple[str, object]:
    """'flock.split=false' -> ('flock.split', False).

    The value is read as a TOML value (numbers, booleans, arrays, quoted and
    inline tables); anything that is not valid TOML is taken as a bare string, so
    'supervisor.kind=rules' works unquoted.
    """
    key, sep, value = (part.strip() for part in text.partition("="))
    if not sep or not KEY_RE.fullmatch(key):
        raise ScenarioError("override", text, "expected key=value, e.g. flock.split=false")
    if not value or "\n" in value:
        raise ScenarioError("override", key, "expected one-line value after '='")
    try:
        parsed = tomllib.loads(f"v = {value}")["v"]
    except tomllib.TOMLDecodeError:
        return key, value
    except RecursionError:
        parsed = None
    except ValueError:  # more digits than Python converts to an integer
        digits = sys.get_int_max_str_digits()
        raise ScenarioError("override", key, f"integer longer than {digits} digits") from None
    if parsed is None or nesting_depth(parsed) > MAX_DEPTH:
        raise ScenarioError("override", key, f"value nested deeper than {MAX_DEPTH} levels")
    return key, parsed


def apply_overrides(
    raw: dict, overrides: Mapping[str, object] | None, source: str = "override"
) -> dict:
    """A copy of raw with each dotted key set, creating tables on the way.

    Applied before validation, so an override is checked exactly like the same
    key in the file, unknown keys included. Arrays of tables are replaced whole
    (e.g. ``particles.clusters=[]``), never indexed into.
    """
    out = copy.deepcopy(raw)
    for key, value in (overrides or {}).items():
        parts = _split_key(key, source)
        table = out
        for depth, part in enumerate(parts[:-1], 1):
            table = table.setdefault(part, {})
            if not isinstance(table, dict):
                where = ".".join(parts[:depth])
                raise ScenarioError(source, key, f"cannot override inside {where}: not a table")
        table[parts[-1]] = value
    return out
