"""Property-based fuzzing of the loader and of `--set` (issue 12), with hypothesis.

The property: whatever a file or an override says, loading ends in a Scenario or in
one ScenarioError, never another exception; and a scenario that loads also builds,
resets and steps. The default run is bounded (~20 s, derandomized so CI sees the same
cases every time); `pytest -m slow tests/test_fuzz.py` runs many more, at random.
"""

from __future__ import annotations

import dataclasses
import math

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from test_mcaplog import SMALL

from socs_mj.config import ScenarioError, load_scenario, parse_override, parse_scenario
from socs_mj.core.resources import tasks_dir
from socs_mj.env.task import environment

KEYS = [
    "name",
    "description",
    "dims",
    "seed",
    "arena.size",
    "sim.timestep",
    "sim.control_hz",
    "sim.supervisor_hz",
    "robots.count",
    "robots.initial",
    "robots.radius",
    "robots.max_speed",
    "robots.mass",
    "robots.sensors.obstacle_range",
    "robots.sensors.particle_range",
    "robots.sensors.rays",
    "depot.center",
    "depot.size",
    "goal.center",
    "goal.radius",
    "flock.d_rmin",
    "flock.d_rmax",
    "flock.arc_span_deg",
    "flock.cruise_speed",
    "flock.expansion",
    "flock.deformation",
    "flock.split",
    "particles.radius",
    "particles.safety_radius",
    "particles.gain",
    "particles.mass",
    "particles.motion",
    "particles.flee_radius",
    "particles.max_speed",
    "particles.clusters",
    "particles.points",
    "obstacles",
    "supervisor.kind",
    "supervisor.alpha",
    "supervisor.t_min",
    "supervisor.t_max",
    "supervisor.q_min",
    "supervisor.d_ratio",
    "supervisor.q_ratio",
    "scoring.penalty_per_s",
    "robots.no_such",
    "arena",
]
FILES = {name: (tasks_dir() / f"{name}.toml").read_text() for name in ("paper_fig8", "fishnet_3d")}
LOADED = {name: load_scenario(name) for name in FILES}
SMALL_LOADED = parse_scenario(SMALL, "small.toml")
FAST = settings(
    max_examples=400, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck)
)
RUNS = settings(
    max_examples=60, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck)
)
LONG = settings(max_examples=3000, deadline=None, suppress_health_check=list(HealthCheck))

NUMBERS = st.one_of(
    st.integers(-5, 40),
    st.integers(),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, 1, 2, -1, 0.0, 1e-300, 1e-9, 0.5, 1e6, 1e12, 1e308, 2**32, 2**70]),
)
SCALARS = st.one_of(NUMBERS, st.booleans(), st.text(max_size=12))
VALUES = st.recursive(
    SCALARS,
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=3)
    ),
    max_leaves=10,
)
FACTORS = st.sampled_from([0.0, -1.0, 0.01, 0.3, 0.9, 1.1, 2.0, 5.0, 100.0, 1e6])
NEAR = st.sampled_from([0.5, 0.8, 0.95, 1.05, 1.25, 1.5, 2.0, 3.0])


def _current(scenario, key: str):
    """The value a loaded scenario has at a dotted key, as TOML would write it, or None."""
    value = scenario
    for part in key.split("."):
        value = getattr(value, part, None)
    return _plain(value)


def _plain(value):
    """Dataclasses as tables, tuples as arrays, absent (None) entries dropped."""
    if dataclasses.is_dataclass(value):
        value = {k: v for k, v in dataclasses.asdict(value).items() if v is not None}
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items() if v is not None}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


def _scaled(value, factor: float):
    """A near-valid variant of a value: numbers scaled, arrays element by element."""
    if isinstance(value, bool) or value is None:
        return not value
    if isinstance(value, int):
        return int(value * factor) if math.isfinite(value * factor) else value
    if isinstance(value, float):
        return value * factor
    if isinstance(value, list):
        return [_scaled(v, factor) for v in value]
    return value


@st.composite
def overrides(draw, scenario, wild: bool = True) -> dict:
    """One to three overrides: wild values, or the file's own value scaled (near it
    when not `wild`, so that most such scenarios load and reach the simulation)."""
    chosen = {}
    for key in draw(st.lists(st.sampled_from(KEYS), min_size=1, max_size=3, unique=True)):
        if wild and draw(st.booleans()):
            chosen[key] = draw(VALUES)
        else:
            chosen[key] = _scaled(_current(scenario, key), draw(FACTORS if wild else NEAR))
    return chosen


def _loads_or_refuses(load) -> object:
    """The loaded scenario, or None when it was refused as bad input should be."""
    try:
        loaded = load()
    except ScenarioError:
        event("refused")
        return None
    event("accepted")
    return loaded


@FAST
@given(st.sampled_from(sorted(FILES)), st.data())
def test_any_override_of_a_bundled_task_loads_or_is_refused(name, data):
    chosen = data.draw(overrides(LOADED[name]))
    _loads_or_refuses(lambda: load_scenario(name, chosen))


SET_TEXTS = st.one_of(
    st.text(max_size=60),
    st.builds("{}={}".format, st.sampled_from(KEYS), st.text(max_size=40)),
    st.builds("{}={}".format, st.sampled_from(KEYS), NUMBERS.map(str)),
)


@FAST
@given(SET_TEXTS)
def test_any_set_text_parses_or_is_refused(text):
    parsed = _loads_or_refuses(lambda: parse_override(text))
    if parsed is not None:
        _loads_or_refuses(lambda: load_scenario("paper_fig8", dict([parsed])))


@FAST
@given(st.sampled_from(sorted(FILES)), st.data())
def test_any_edit_of_a_file_loads_or_is_refused(name, data):
    text = FILES[name]
    start = data.draw(st.integers(0, len(text)))
    end = data.draw(st.integers(start, min(len(text), start + 40)))
    insert = data.draw(st.text(max_size=20))
    _loads_or_refuses(lambda: parse_scenario(text[:start] + insert + text[end:], "edited.toml"))


def _steps(chosen: dict) -> None:
    """A scenario that loads must also build, reset and take a few steps."""
    scenario = _loads_or_refuses(lambda: parse_scenario(SMALL, "small.toml", chosen))
    if scenario is None:
        return
    try:
        env = environment(scenario, 0)
        env.reset()
    except ScenarioError:  # a cluster that cannot be laid out is refused at reset
        return
    for _ in range(3):
        if env.step().last():
            break


@RUNS
@given(st.data())
def test_a_scenario_that_loads_also_runs(data):
    _steps(data.draw(overrides(SMALL_LOADED, wild=data.draw(st.booleans()))))


@pytest.mark.slow
@LONG
@given(st.sampled_from(sorted(FILES)), st.data())
def test_long_fuzz_of_overrides(name, data):
    _loads_or_refuses(lambda: load_scenario(name, data.draw(overrides(LOADED[name]))))


@pytest.mark.slow
@settings(max_examples=1500, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.data())
def test_long_fuzz_of_runs(data):
    _steps(data.draw(overrides(SMALL_LOADED, wild=data.draw(st.booleans()))))
