"""Loading a scenario from TOML text, a file path or a bundled name (tasks/*.toml)."""

from __future__ import annotations

import stat
import sys
import tomllib
from collections.abc import Mapping
from pathlib import Path

from socs_mj.config.overrides import KEY_RE, apply_overrides
from socs_mj.config.reader import MAX_DEPTH, nesting_depth
from socs_mj.config.schema import Scenario, ScenarioError
from socs_mj.config.validate import build
from socs_mj.core.resources import tasks_dir

MAX_FILE_BYTES = 16 * 2**20
"""A scenario file larger than this is not one (the bundled ones are a few kB)."""


def parse_scenario(
    text: str, source: str = "<string>", overrides: Mapping[str, object] | None = None
) -> Scenario:
    """A scenario from TOML text, e.g. the copy a log carries; `source` names it in errors."""
    raw = read_toml(text, source)
    raw = apply_overrides(raw, overrides, source)
    return build(raw, source, text, frozenset(overrides or ()))


def read_toml(text: str, source: str) -> dict:
    """The TOML document as a dict; refused in one line if it is no scenario-sized TOML."""
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(source, "syntax", f"invalid TOML: {err}") from None
    except RecursionError:
        raise ScenarioError(source, "syntax", f"nested deeper than {MAX_DEPTH} levels") from None
    except ValueError:  # an integer of more digits than Python converts
        digits = sys.get_int_max_str_digits()
        raise ScenarioError(source, "syntax", f"an integer longer than {digits} digits") from None
    if nesting_depth(raw) > MAX_DEPTH:
        raise ScenarioError(source, "syntax", f"nested deeper than {MAX_DEPTH} levels")
    return raw


def scenario_names() -> list[str]:
    """The bundled scenarios (stems of tasks/*.toml), sorted."""
    return sorted(p.stem for p in tasks_dir().glob("*.toml"))


def resolve_scenario(name_or_path: str | Path) -> Path:
    """An existing file path as given, else the bundled scenario of that name."""
    path = Path(name_or_path)
    kind = _file_kind(path)
    if kind == "file":
        return path
    if kind:
        raise ScenarioError(str(path), "file", f"is {kind}, not a scenario file")
    bundled = tasks_dir() / f"{name_or_path}.toml"
    if isinstance(name_or_path, str) and KEY_RE.fullmatch(name_or_path) and bundled.is_file():
        return bundled
    if isinstance(name_or_path, Path) or path.suffix or len(path.parts) > 1:
        raise ScenarioError(str(path), "file", "no such file")
    names = ", ".join(scenario_names()) or "none"
    raise ScenarioError(
        str(name_or_path),
        "scenario",
        f"unknown scenario (bundled: {names}); or give a path to a .toml file",
    )


def _file_kind(path: Path) -> str:
    """'file', what else stands at `path` ('a directory', 'a FIFO', ...), or '' for nothing."""
    try:
        mode = path.stat().st_mode
    except (OSError, ValueError):  # absent, unreadable folder, or a name no file can have
        return ""
    kinds = (
        (stat.S_ISREG, "file"),
        (stat.S_ISDIR, "a directory"),
        (stat.S_ISFIFO, "a FIFO (named pipe)"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    )
    return next((name for test, name in kinds if test(mode)), "not a regular file")


def load_scenario(
    name_or_path: str | Path, overrides: Mapping[str, object] | None = None
) -> Scenario:
    """Read, override and validate a scenario file or bundled name."""
    path = resolve_scenario(name_or_path)
    try:
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            limit = MAX_FILE_BYTES // 2**20
            raise ScenarioError(str(path), "file", f"is {size} bytes; at most {limit} MiB")
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ScenarioError(str(path), "file", "not UTF-8 text") from None
    except OSError as err:
        raise ScenarioError(str(path), "file", f"cannot read: {err.strerror or err}") from None
    return parse_scenario(text, str(path), overrides)
