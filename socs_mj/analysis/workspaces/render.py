"""A scenario dict as commented TOML text: a header, a comment above each section and one
after each entry of an array of tables, in the dict's own key order (so the same dict
always gives the same bytes). Keys an override added are written like any other."""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence


def _is_tables(value: object) -> bool:
    """A non-empty list of tables: written as [[key]] entries."""
    return isinstance(value, list) and bool(value) and all(isinstance(v, dict) for v in value)


def _is_section(value: object) -> bool:
    return isinstance(value, dict) or _is_tables(value)


def toml_value(value: object) -> str:
    """One TOML value; tables inside arrays are inline."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {toml_value(v)}" for k, v in value.items()) + "}"
    return "[" + ", ".join(toml_value(v) for v in value) + "]"


def _scalars(table: Mapping) -> list[str]:
    return [
        f"{key} = {toml_value(value)}" for key, value in table.items() if not _is_section(value)
    ]


def _section(
    path: str, table: Mapping, notes: Mapping[str, str], labels: Mapping[str, Sequence[str]]
) -> list[str]:
    """`[path]`, its keys, then its sub-tables and arrays of tables."""
    lines = [""]
    if path in notes:
        lines.append(f"# {notes[path]}")
    lines += [f"[{path}]", *_scalars(table)]
    for key, value in table.items():
        if _is_section(value):
            lines += _nested(f"{path}.{key}", value, notes, labels)
    return lines


def _nested(path: str, value, notes, labels) -> list[str]:
    """A sub-table or an array of tables, each entry with its label when it has one."""
    if isinstance(value, dict):
        return _section(path, value, notes, labels)
    lines = [""] + ([f"# {notes[path]}"] if path in notes else [])
    entry_labels = labels.get(path, ())
    for k, entry in enumerate(value):
        label = f"  # {entry_labels[k]}" if k < len(entry_labels) else ""
        lines += [""] * (k > 0) + [f"[[{path}]]{label}", *_scalars(entry)]
        for key, sub in entry.items():
            if _is_section(sub):
                lines += _nested(f"{path}.{key}", sub, notes, labels)
    return lines


def to_toml(
    raw: Mapping,
    header: Sequence[str],
    notes: Mapping[str, str],
    labels: Mapping[str, Sequence[str]],
) -> str:
    """The text: `header` lines as comments, top-level keys, then every section.

    `notes` maps a section's dotted path to the comment above it; `labels` maps an
    array of tables' path to the comments after its entries, in order.
    """
    lines = [f"# {line}" if line else "#" for line in header]
    lines += ["", *_scalars(raw)]
    for key, value in raw.items():
        if _is_section(value):
            lines += _nested(key, value, notes, labels)
    return "\n".join(lines) + "\n"
