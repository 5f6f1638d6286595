"""The typed TOML table reader: getters refuse a bad value with a ScenarioError naming the
key as the file writes it (``name``, ``[flock] arc_span_deg``, ``[[obstacles]][2] z``;
the entries of an array of tables are numbered from 1 in file order)."""

from __future__ import annotations

import difflib
import math
import operator
from collections.abc import Mapping, Sequence
from typing import NoReturn

from socs_mj.config.schema import ScenarioError
from socs_mj.core.text import MAX_ECHO, number, shown_value

_REQUIRED = object()
MAX_MAGNITUDE = 1e6
"""No scenario number is larger than this: it keeps sums and products of a few of them
far from float overflow (the specific limits in socs_mj.config.limits are tighter)."""
MAX_DEPTH = 16
"""Tables and arrays nest at most this deep in a scenario (a polygon is 3 levels)."""
MAX_ENTRIES = 10_000
"""Entries an array of tables ([[obstacles]], [[particles.points]]) may have."""
_LIMITS = {
    "gt": (operator.gt, ">"),
    "ge": (operator.ge, ">="),
    "lt": (operator.lt, "<"),
    "le": (operator.le, "<="),
}


def nesting_depth(value: object) -> int:
    """How deeply tables and arrays nest in `value`, counted without recursion."""
    deepest, stack = 0, [(value, 0)]
    while stack:
        item, depth = stack.pop()
        deepest = max(deepest, depth)
        if depth > MAX_DEPTH:
            break
        children = item.values() if isinstance(item, dict) else item
        if isinstance(item, dict | list | tuple):
            stack.extend((child, depth + 1) for child in children)
    return deepest


def type_name(value: object) -> str:
    """TOML's name for a value's type, for 'must be X, not Y' messages."""
    names = {bool: "boolean", int: "integer", float: "float", str: "string", dict: "table"}
    if isinstance(value, list | tuple):
        return "array"
    return names.get(type(value), type(value).__name__)


def _is_number(value: object) -> bool:
    """Int or float, but not bool (TOML's true is no number)."""
    return isinstance(value, int | float) and not isinstance(value, bool)


def is_vertex(value: object) -> bool:
    """An [x, y] pair of numbers."""
    return isinstance(value, list | tuple) and len(value) == 2 and all(map(_is_number, value))


def fmt(values: Sequence[float]) -> str:
    """Coordinates for messages: (18, 1.5)."""
    return "(" + ", ".join(number(v) for v in values) + ")"


class Table:
    """One TOML table being read: typed getters that name the key when they refuse."""

    def __init__(
        self, data: dict, source: str, header: str, prefix: str, overridden: frozenset[str]
    ) -> None:
        self.data, self.source, self.header, self.prefix = data, source, header, prefix
        self.overridden = overridden
        self.seen: set[str] = set()

    def label(self, key: str) -> str:
        """The key as the user sees it: 'name', '[flock] d_rmin' or '[flock]'."""
        return " ".join(part for part in (self.header, key) if part)

    def fail(self, key: str, reason: str) -> NoReturn:
        """Refuse, noting when the value came from an override rather than the file."""
        dotted = self.prefix + key
        if any(
            o == dotted or o.startswith(dotted + ".") or dotted.startswith(o + ".")
            for o in self.overridden
        ):
            reason += " (set by an override)"
        raise ScenarioError(self.source, self.label(key), reason)

    def _given(self, key: str, default: object) -> bool:
        """Mark the key as known; refuse it if required and absent; say whether it is set."""
        self.seen.add(key)
        if key in self.data:
            return True
        if default is _REQUIRED:
            self.fail(key, "missing required key")
        return False

    def value(self, key: str, default: object = _REQUIRED) -> object:
        """The raw value, or the default when absent."""
        return self.data[key] if self._given(key, default) else default

    def number(self, key: str, default: object = _REQUIRED, **limits: float) -> float:
        """A finite float (ints accepted) within the limits gt/ge/lt/le."""
        if not self._given(key, default):
            return default
        value = self.data[key]
        if not _is_number(value):
            self.fail(key, f"must be a number, not {type_name(value)}")
        if not math.isfinite(value):
            self.fail(key, f"must be finite, got {value}")
        self._check_magnitude(key, value)
        self._check_limits(key, value, limits)
        return float(value)

    def integer(self, key: str, default: object = _REQUIRED, **limits: float) -> int:
        """An integer (not bool, not float) within the limits gt/ge/lt/le."""
        if not self._given(key, default):
            return default
        value = self.data[key]
        if not isinstance(value, int) or isinstance(value, bool):
            self.fail(key, f"must be an integer, not {type_name(value)}")
        self._check_limits(key, value, limits)
        return value

    def boolean(self, key: str, default: bool) -> bool:
        """true or false."""
        value = self.value(key, default)
        if not isinstance(value, bool):
            self.fail(key, f"must be true or false, not {type_name(value)}")
        return value

    def string(self, key: str, default: object = _REQUIRED, choices: Sequence[str] = ()) -> str:
        """A string, one of the choices when they are given."""
        value = self.value(key, default)
        if not isinstance(value, str):
            self.fail(key, f"must be a string, not {type_name(value)}")
        if choices and value not in choices:
            options = ", ".join(map(repr, choices))
            self.fail(key, f"must be one of {options}, got {shown_value(value)}")
        return value

    def vector(self, key: str, n: int, default: object = _REQUIRED, **limits: float):
        """An array of n finite numbers, each within the limits, as a tuple of floats."""
        if not self._given(key, default):
            return default
        value = self.data[key]
        if not isinstance(value, list | tuple) or len(value) != n:
            self.fail(key, f"must be an array of {n} numbers, got {shown_value(value)}")
        if not all(_is_number(v) and math.isfinite(v) for v in value):
            self.fail(key, f"must be an array of {n} finite numbers, got {shown_value(value)}")
        for v in value:
            self._check_magnitude(key, v)
            self._check_limits(key, v, limits)
        return tuple(float(v) for v in value)

    def table(self, key: str) -> Table:
        """A sub-table ([robots.sensors]); absent means every default."""
        value = self.value(key, {})
        if not isinstance(value, dict):
            self.fail(key, f"must be a table, not {type_name(value)}")
        header = f"[{self.prefix}{key}]"
        return Table(value, self.source, header, f"{self.prefix}{key}.", self.overridden)

    def tables(self, key: str) -> list[Table]:
        """An array of tables ([[obstacles]]), entries labelled from 1."""
        value = self.value(key, [])
        if not isinstance(value, list | tuple) or not all(isinstance(v, dict) for v in value):
            expected = f"must be an array of tables ([[{self.prefix}{key}]])"
            self.fail(key, f"{expected}, got {shown_value(value)}")
        if len(value) > MAX_ENTRIES:
            self.fail(key, f"has {len(value)} entries; at most {MAX_ENTRIES}")
        return [
            Table(
                v,
                self.source,
                f"[[{self.prefix}{key}]][{k}]",
                f"{self.prefix}{key}.{k}.",
                self.overridden,
            )
            for k, v in enumerate(value, 1)
        ]

    def finish(self) -> None:
        """Refuse the first key no getter asked for, suggesting the nearest known one."""
        for key in self.data:
            if key not in self.seen:
                near = difflib.get_close_matches(key[:MAX_ECHO], sorted(self.seen), n=1)
                hint = f"; did you mean {near[0]!r}?" if near else ""
                self.fail(key, f"unknown key{hint}")

    def _check_limits(self, key: str, value: float, limits: Mapping[str, float]) -> None:
        """Refuse on the first limit broken, in the order the caller gave them."""
        for name, bound in limits.items():
            test, symbol = _LIMITS[name]
            if not test(value, bound):
                self.fail(key, f"must be {symbol} {number(bound)}, got {number(value)}")

    def _check_magnitude(self, key: str, value: float) -> None:
        """Refuse a number too large for the arithmetic it will enter."""
        if abs(value) > MAX_MAGNITUDE:
            self.fail(key, f"must lie within +-{MAX_MAGNITUDE:g}, got {number(value)}")
