"""Loading a scenario from TOML text, a file path or a bundled name (tasks/*.toml)."""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from pathlib import Path

from socs_mj.config.overrides import KEY_RE, apply_overrides
from socs_mj.config.schema import Scenario, ScenarioError
from socs_mj.config.validate import build
from socs_mj.core.resources import tasks_dir


def parse_scenario(
    text: str, source: str = "<string>", overrides: Mapping[str, object] | None = None
) -> Scenario:
    """A scenario from TOML text, e.g. the copy a log carries; `source` names it in errors."""
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(source, "syntax", f"invalid TOML: {err}") from None
    raw = apply_overrides(raw, overrides, source)
    return build(raw, source, text, frozenset(overrides or ()))


def scenario_names() -> list[str]:
    """The bundled scenarios (stems of tasks/*.toml), sorted."""
    return sorted(p.stem for p in tasks_dir().glob("*.toml"))


def resolve_scenario(name_or_path: str | Path) -> Path:
    """An existing file path as given, else the bundled scenario of that name."""
    path = Path(name_or_path)
    if path.is_file():
        return path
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


def load_scenario(
    name_or_path: str | Path, overrides: Mapping[str, object] | None = None
) -> Scenario:
    """Read, override and validate a scenario file or bundled name."""
    path = resolve_scenario(name_or_path)
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ScenarioError(str(path), "file", "not UTF-8 text") from None
    except OSError as err:
        raise ScenarioError(str(path), "file", f"cannot read: {err.strerror or err}") from None
    return parse_scenario(text, str(path), overrides)
