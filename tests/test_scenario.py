"""Scenario loading: the bundled reference, every refusal, overrides and particle sampling."""

from __future__ import annotations

import copy
import json
import math
import pickle

import numpy as np
import pytest

from socs_mj.config import (
    ScenarioError,
    apply_overrides,
    load_scenario,
    parse_override,
    parse_scenario,
    resolve_scenario,
    scenario_names,
)
from socs_mj.core import geometry
from socs_mj.sim.layout import depot_slots, sample_particles

DELETE = object()

MINIMAL = {
    "name": "minimal",
    "arena": {"size": [10, 10]},
    "robots": {"count": 3},
    "depot": {"center": [8.0, 1.5], "size": [2.0, 2.0]},
    "goal": {"center": [5.0, 8.0], "radius": 1.0},
    "obstacles": [{"polygon": [[2, 4], [4, 4], [4, 6], [2, 6]]}],
    "particles": {"clusters": [{"center": [7.0, 5.0], "count": 5, "spread": 0.5}]},
}


def toml_value(value) -> str:
    """A Python value as a TOML value (inline tables for dicts inside arrays)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float) and not math.isfinite(value):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, int | float):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    return "{" + ", ".join(f"{k} = {toml_value(v)}" for k, v in value.items()) + "}"


def is_tables(value) -> bool:
    """A non-empty list of dicts, written as [[array of tables]]."""
    return isinstance(value, list) and bool(value) and all(isinstance(v, dict) for v in value)


def to_toml(data: dict, prefix: str = "") -> str:
    """A tiny TOML writer: scalars first, then [tables] and [[arrays of tables]]."""
    scalars = {k: v for k, v in data.items() if not isinstance(v, dict) and not is_tables(v)}
    lines = [f"{k} = {toml_value(v)}" for k, v in scalars.items()]
    for key, value in data.items():
        if isinstance(value, dict):
            lines += [f"\n[{prefix}{key}]", to_toml(value, f"{prefix}{key}.")]
        elif is_tables(value):
            for item in value:
                lines += [f"\n[[{prefix}{key}]]", to_toml(item, f"{prefix}{key}.")]
    return "\n".join(lines)


def mutated(changes: dict, base: dict = MINIMAL) -> dict:
    """A deep copy of base with dotted keys set (or removed with DELETE)."""
    data = copy.deepcopy(base)
    for dotted, value in changes.items():
        *parents, last = dotted.split(".")
        table = data
        for part in parents:
            table = table[int(part)] if isinstance(table, list) else table.setdefault(part, {})
        if value is DELETE:
            del table[last]
        else:
            table[last] = value
    return data


def write(tmp_path, data: dict):
    path = tmp_path / "bad.toml"
    path.write_text(to_toml(data))
    return path


MINIMAL_3D = mutated(
    {
        "dims": 3,
        "arena.size": [10, 10, 5],
        "depot.center": [8.0, 1.5, 0.5],
        "depot.size": [2.0, 2.0, 1.0],
        "goal.center": [5.0, 8.0, 2.5],
        "obstacles.0.z": [0.0, 5.0],
        "particles.clusters.0.center": [7.0, 5.0, 2.5],
    }
)


def test_paper_fig8_has_the_documented_values():
    s = load_scenario("paper_fig8")
    assert (s.name, s.dims, s.seed, s.arena.size) == ("paper_fig8", 2, 0, (20.0, 20.0))
    assert (s.depot.center, s.depot.size) == ((18.0, 1.5), (3.0, 2.0))
    assert (s.robots.count, s.robots.initial, s.robots.radius) == (11, None, 0.15)
    assert (s.robots.max_speed, s.robots.mass) == (0.5, 2.0)
    assert (s.robots.sensors.obstacle_range, s.robots.sensors.particle_range) == (3.0, 2.0)
    assert s.robots.sensors.rays == 16
    assert (s.goal.center, s.goal.radius) == ((10.0, 18.5), 1.5)
    assert [o.polygon for o in s.obstacles] == [
        ((4, 8), (7, 7), (8, 10), (5, 11)),
        ((12, 9), (15, 8), (13.5, 12)),
        ((6, 14), (9, 14), (9, 15), (7, 15), (7, 16.5), (6, 16.5)),
    ]
    assert [geometry.is_convex(o.polygon) for o in s.obstacles] == [True, True, False]
    assert all(o.z is None for o in s.obstacles)
    clusters = [(c.center, c.count, c.spread) for c in s.particles.clusters]
    assert clusters == [
        ((3, 3), 12, 0.8),
        ((10, 4), 10, 0.7),
        ((16, 6), 8, 0.6),
        ((3, 14), 12, 0.9),
        ((10, 12.5), 8, 0.6),
        ((17, 14), 14, 1.0),
    ]
    assert s.particles_total == 64
    p = s.particles
    assert (p.radius, p.safety_radius, p.gain, p.motion) == (0.06, 0.15, 3.0, "pso")
    # Controller values ([sim], [flock], alpha, t_min, q_min, ...) are tuned, not fixed.
    sup = s.supervisor
    assert (sup.kind, sup.t_max) == ("fuzzy", 400)
    assert s.scoring.penalty_per_s == 0.5
    assert s.text == resolve_scenario("paper_fig8").read_text()
    assert s.source == str(resolve_scenario("paper_fig8"))


def test_scenario_names_include_the_reference():
    assert "paper_fig8" in scenario_names()


@pytest.mark.parametrize("name", scenario_names())
def test_every_bundled_scenario_loads_and_samples(name):
    s = load_scenario(name)
    assert sample_particles(s, np.random.default_rng(s.seed)).shape == (s.particles_total, s.dims)


def test_minimal_scenario_gets_the_defaults(tmp_path):
    s = load_scenario(write(tmp_path, MINIMAL))
    assert (s.description, s.dims, s.seed, s.robots.initial) == ("", 2, 0, None)
    assert s.flock.split and s.supervisor.kind == "fuzzy" and s.particles.points == ()


def test_3d_scenario_loads(tmp_path):
    s = load_scenario(write(tmp_path, MINIMAL_3D))
    assert s.dims == 3 and s.obstacles[0].z == (0.0, 5.0)
    assert depot_slots(s).shape == (3, 3)


def test_obstacles_are_stored_counter_clockwise(tmp_path):
    cw = [[2, 4], [2, 6], [4, 6], [4, 4]]
    s = load_scenario(write(tmp_path, mutated({"obstacles.0.polygon": cw})))
    assert geometry.signed_area(s.obstacles[0].polygon) > 0


def test_depot_slots_fit_the_depot_and_keep_the_spacing():
    s = load_scenario("paper_fig8")
    slots = depot_slots(s)
    assert slots.shape == (11, 2)
    lo = np.subtract(s.depot.center, np.divide(s.depot.size, 2)) + s.robots.radius
    hi = np.add(s.depot.center, np.divide(s.depot.size, 2)) - s.robots.radius
    assert ((slots >= lo - 1e-9) & (slots <= hi + 1e-9)).all()
    gaps = np.linalg.norm(slots[:, None] - slots[None], axis=-1) + np.eye(len(slots)) * 1e9
    assert gaps.min() == pytest.approx(2.5 * s.robots.radius)


BAD_POINT = {"particles.points": [{"position": [3.0, 5.0]}]}

REFUSALS = {
    # top level
    "name missing": ({"name": DELETE}, "name"),
    "name not a string": ({"name": 123}, "name"),
    "name empty": ({"name": " "}, "name"),
    "description not a string": ({"description": 1}, "description"),
    "unknown top-level key": ({"colour": "red"}, "colour"),
    "unknown table": ({"flok": {"split": True}}, "flok"),
    "dims 4": ({"dims": 4}, "dims"),
    "seed negative": ({"seed": -1}, "seed"),
    "seed float": ({"seed": 1.5}, "seed"),
    # [arena]
    "arena missing": ({"arena": DELETE}, "[arena] size"),
    "arena size 3 components in 2D": ({"arena.size": [10, 10, 5]}, "[arena] size"),
    "arena size negative": ({"arena.size": [10, -10]}, "[arena] size"),
    "arena not a table": ({"arena": 5}, "arena"),
    # [sim]
    "timestep zero": ({"sim.timestep": 0}, "[sim] timestep"),
    "control period not whole steps": (
        {"sim.control_hz": 7, "sim.timestep": 0.01},
        "[sim] control_hz",
    ),
    "control period below a step": (
        {"sim.control_hz": 200, "sim.timestep": 0.01},
        "[sim] control_hz",
    ),
    "supervisor faster than control": ({"sim.supervisor_hz": 20}, "[sim] supervisor_hz"),
    "supervisor_hz zero": ({"sim.supervisor_hz": 0}, "[sim] supervisor_hz"),
    # [robots]
    "robots count missing": ({"robots.count": DELETE}, "[robots] count"),
    "robots count zero": ({"robots.count": 0}, "[robots] count"),
    "robots count bool": ({"robots.count": True}, "[robots] count"),
    "robots count float": ({"robots.count": 2.5}, "[robots] count"),
    "more initial robots than count": ({"robots.initial": 4}, "[robots] initial"),
    "initial zero": ({"robots.initial": 0}, "[robots] initial"),
    "initial bad string": ({"robots.initial": "many"}, "[robots] initial"),
    "robot radius negative": ({"robots.radius": -0.1}, "[robots] radius"),
    "max_speed a string": ({"robots.max_speed": "fast"}, "[robots] max_speed"),
    "robot mass zero": ({"robots.mass": 0}, "[robots] mass"),
    "particle_range >= obstacle_range": (
        {"robots.sensors": {"obstacle_range": 3.0, "particle_range": 3.0}},
        "[robots.sensors] particle_range",
    ),
    "too few rays": ({"robots.sensors": {"rays": 2}}, "[robots.sensors] rays"),
    "unknown sensor key": ({"robots.sensors": {"lidar": 1}}, "[robots.sensors] lidar"),
    # [depot]
    "depot centre missing": ({"depot.center": DELETE}, "[depot] center"),
    "depot size missing": ({"depot.size": DELETE}, "[depot] size"),
    "depot outside arena": ({"depot.center": [9.5, 1.5]}, "[depot] center"),
    "depot overlaps obstacle": ({"depot.center": [3.0, 3.5]}, "[depot] center"),
    "depot too small": ({"depot.size": [0.4, 0.4]}, "[depot] size"),
    # [goal]
    "goal radius missing": ({"goal.radius": DELETE}, "[goal] radius"),
    "goal radius zero": ({"goal.radius": 0}, "[goal] radius"),
    "goal radius too large": ({"goal.radius": 5.0}, "[goal] radius"),
    "goal outside arena": ({"goal.center": [11.0, 8.0]}, "[goal] center"),
    "goal inside obstacle": ({"goal.center": [3.0, 5.0]}, "[goal] center"),
    "goal disc overlaps obstacle": (
        {"goal.center": [5.0, 5.0], "goal.radius": 1.5},
        "[goal] center",
    ),
    # [flock]
    "d_rmin >= d_rmax": ({"flock": {"d_rmin": 1.5, "d_rmax": 1.2}}, "[flock] d_rmax"),
    "d_rmin lets robots collide": ({"flock": {"d_rmin": 0.25}}, "[flock] d_rmin"),
    "arc span too wide": ({"flock": {"arc_span_deg": 300}}, "[flock] arc_span_deg"),
    "arc span too narrow": ({"flock": {"arc_span_deg": 170}}, "[flock] arc_span_deg"),
    "cruise faster than robots": ({"flock": {"cruise_speed": 0.6}}, "[flock] cruise_speed"),
    "split not a bool": ({"flock": {"split": "no"}}, "[flock] split"),
    "d_rmin nan": ({"flock": {"d_rmin": float("nan")}}, "[flock] d_rmin"),
    "unknown flock key": ({"flock": {"d_rmn": 0.6}}, "[flock] d_rmn"),
    # [particles]
    "unknown motion": ({"particles.motion": "brownian"}, "[particles] motion"),
    "safety radius below radius": ({"particles.safety_radius": 0.01}, "[particles] safety_radius"),
    "flee radius zero": ({"particles.flee_radius": 0}, "[particles] flee_radius"),
    "particle mass zero": ({"particles.mass": 0}, "[particles] mass"),
    "particle speed negative": ({"particles.max_speed": -1}, "[particles] max_speed"),
    "cluster count zero": ({"particles.clusters.0.count": 0}, "[[particles.clusters]][1] count"),
    "cluster spread zero": ({"particles.clusters.0.spread": 0}, "[[particles.clusters]][1] spread"),
    "cluster centre outside arena": (
        {"particles.clusters.0.center": [7.0, 12.0]},
        "[[particles.clusters]][1] center",
    ),
    "cluster centre wrong dims": (
        {"particles.clusters.0.center": [7.0, 5.0, 1.0]},
        "[[particles.clusters]][1] center",
    ),
    "unknown cluster key": ({"particles.clusters.0.colour": 1}, "[[particles.clusters]][1] colour"),
    "point inside obstacle": (BAD_POINT, "[[particles.points]][1] position"),
    "point outside arena": (
        {"particles.points": [{"position": [5.0, 10.5]}]},
        "[[particles.points]][1] position",
    ),
    "clusters not an array of tables": ({"particles.clusters": 3}, "[particles] clusters"),
    # [[obstacles]]
    "obstacle with 2 vertices": (
        {"obstacles.0.polygon": [[2, 4], [4, 4]]},
        "[[obstacles]][1] polygon",
    ),
    "obstacle bow-tie": (
        {"obstacles.0.polygon": [[2, 4], [4, 6], [4, 4], [2, 6]]},
        "[[obstacles]][1] polygon",
    ),
    "obstacle zero area": (
        {"obstacles.0.polygon": [[2, 4], [3, 4], [4, 4]]},
        "[[obstacles]][1] polygon",
    ),
    "obstacle repeated vertex": (
        {"obstacles.0.polygon": [[2, 4], [4, 4], [4, 4], [2, 6]]},
        "[[obstacles]][1] polygon",
    ),
    "obstacle vertex outside arena": (
        {"obstacles.0.polygon": [[2, 4], [11, 4], [4, 6]]},
        "[[obstacles]][1] polygon",
    ),
    "obstacle vertices not pairs": ({"obstacles.0.polygon": [1, 2, 3]}, "[[obstacles]][1] polygon"),
    "obstacle polygon missing": ({"obstacles.0.polygon": DELETE}, "[[obstacles]][1] polygon"),
    "obstacle z in 2D": ({"obstacles.0.z": [0, 1]}, "[[obstacles]][1] z"),
    "unknown obstacle key": ({"obstacles.0.height": 1}, "[[obstacles]][1] height"),
    # [supervisor] and [scoring]
    "unknown supervisor kind": ({"supervisor": {"kind": "neural"}}, "[supervisor] kind"),
    "alpha above 1": ({"supervisor": {"alpha": 1.5}}, "[supervisor] alpha"),
    "t_min > t_max": ({"supervisor": {"t_min": 500, "t_max": 400}}, "[supervisor] t_min"),
    "t_max zero": ({"supervisor": {"t_min": 0, "t_max": 0}}, "[supervisor] t_max"),
    "t_min negative": ({"supervisor": {"t_min": -1}}, "[supervisor] t_min"),
    "q_min negative": ({"supervisor": {"q_min": -1}}, "[supervisor] q_min"),
    "q_min float": ({"supervisor": {"q_min": 2.5}}, "[supervisor] q_min"),
    "d_ratio reversed": ({"supervisor": {"d_ratio": [1.0, 0.5]}}, "[supervisor] d_ratio"),
    "q_ratio one value": ({"supervisor": {"q_ratio": [0.5]}}, "[supervisor] q_ratio"),
    "d_ratio negative": ({"supervisor": {"d_ratio": [-0.5, 1.0]}}, "[supervisor] d_ratio"),
    "penalty negative": ({"scoring": {"penalty_per_s": -1}}, "[scoring] penalty_per_s"),
    "unknown scoring key": ({"scoring": {"bonus": 1}}, "[scoring] bonus"),
}

REFUSALS_3D = {
    "3D obstacle without z": ({"obstacles.0.z": DELETE}, "[[obstacles]][1] z"),
    "3D obstacle z reversed": ({"obstacles.0.z": [3.0, 1.0]}, "[[obstacles]][1] z"),
    "3D obstacle above arena": ({"obstacles.0.z": [0.0, 6.0]}, "[[obstacles]][1] z"),
    "3D obstacle below floor": ({"obstacles.0.z": [-1.0, 2.0]}, "[[obstacles]][1] z"),
    "3D depot centre in 2D": ({"depot.center": [8.0, 1.5]}, "[depot] center"),
    "3D depot above arena": ({"depot.center": [8.0, 1.5, 4.8]}, "[depot] center"),
    "3D goal inside prism": ({"goal.center": [3.0, 5.0, 2.5]}, "[goal] center"),
    "3D cluster centre above arena": (
        {"particles.clusters.0.center": [7.0, 5.0, 6.0]},
        "[[particles.clusters]][1] center",
    ),
    "3D point inside prism": (
        {"particles.points": [{"position": [3.0, 5.0, 1.0]}]},
        "[[particles.points]][1] position",
    ),
}


def assert_refused(path, key, **kwargs):
    """One ScenarioError line that starts with the file and names the key."""
    with pytest.raises(ScenarioError) as info:
        load_scenario(path, **kwargs)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"{path}: {key}: "), message
    return message


@pytest.mark.parametrize(("changes", "key"), REFUSALS.values(), ids=REFUSALS.keys())
def test_refusals(tmp_path, changes, key):
    assert_refused(write(tmp_path, mutated(changes)), key)


@pytest.mark.parametrize(("changes", "key"), REFUSALS_3D.values(), ids=REFUSALS_3D.keys())
def test_refusals_3d(tmp_path, changes, key):
    assert_refused(write(tmp_path, mutated(changes, MINIMAL_3D)), key)


def test_3d_obstacles_let_things_pass_over_them(tmp_path):
    over = {
        "obstacles.0.z": [0.0, 1.0],
        "goal.center": [3.0, 5.0, 3.5],
        "particles.points": [{"position": [3.0, 5.0, 2.0]}],
    }
    s = load_scenario(write(tmp_path, mutated(over, MINIMAL_3D)))
    assert s.particles.points == ((3.0, 5.0, 2.0),)


def test_invalid_toml_is_one_line(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text('name = "x"\n[arena\nsize = [1, 2]\n')
    message = assert_refused(path, "syntax")
    assert "line 2" in message


def test_non_utf8_file_is_refused(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes('name = "caf\u00e9"\n'.encode("latin-1"))
    assert_refused(path, "file")


def test_missing_file_and_unknown_name():
    assert_refused("no/such/file.toml", "file")
    message = assert_refused("no_such_scenario", "scenario")
    assert "paper_fig8" in message


def test_errors_pickle_and_keep_their_parts():
    err = pickle.loads(pickle.dumps(ScenarioError("a.toml", "[flock] split", "bad\nvalue")))
    assert (err.source, err.key, err.reason) == ("a.toml", "[flock] split", "bad value")
    assert str(err) == "a.toml: [flock] split: bad value"
    assert isinstance(err, ValueError)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("flock.split=false", ("flock.split", False)),
        ("robots.count = 5", ("robots.count", 5)),
        ("sim.timestep=0.005", ("sim.timestep", 0.005)),
        ("supervisor.kind=rules", ("supervisor.kind", "rules")),
        ('name="two words"', ("name", "two words")),
        ("arena.size=[30, 30]", ("arena.size", [30, 30])),
        ("particles.clusters=[]", ("particles.clusters", [])),
        ("description=a=b", ("description", "a=b")),
    ],
)
def test_parse_override(text, expected):
    assert parse_override(text) == expected


@pytest.mark.parametrize("text", ["flock.split", "=3", "a..b=1", "flock.split=", " .x=1"])
def test_parse_override_refuses_malformed_text(text):
    with pytest.raises(ScenarioError) as info:
        parse_override(text)
    assert "\n" not in str(info.value)


def test_overrides_apply_before_validation():
    overrides = dict(map(parse_override, ["flock.split=false", "robots.count=5", "seed=7"]))
    s = load_scenario("paper_fig8", overrides)
    assert (s.flock.split, s.robots.count, s.seed) == (False, 5, 7)
    assert s.text == load_scenario("paper_fig8").text


def test_override_can_add_a_table_the_file_lacks(tmp_path):
    s = load_scenario(write(tmp_path, MINIMAL), {"supervisor.kind": "crisp"})
    assert s.supervisor.kind == "crisp"


@pytest.mark.parametrize(
    ("overrides", "key"),
    [
        ({"flock.splitt": False}, "[flock] splitt"),
        ({"flok.split": False}, "flok"),
        ({"flock.d_rmin": "wide"}, "[flock] d_rmin"),
        ({"robots.count": 0}, "[robots] count"),
        ({"supervisor.t_min": 500}, "[supervisor] t_min"),
        (
            {"particles.clusters": [{"center": [3, 3], "count": 0, "spread": 1}]},
            "[[particles.clusters]][1] count",
        ),
        ({"name.first": "x"}, "name.first"),
        ({"flock..split": True}, "flock..split"),
    ],
)
def test_bad_overrides_are_refused_like_file_keys(overrides, key):
    path = resolve_scenario("paper_fig8")
    message = assert_refused(path, key, overrides=overrides)
    assert "override" in message


def test_apply_overrides_leaves_the_input_alone():
    raw = copy.deepcopy(MINIMAL)
    out = apply_overrides(raw, {"flock.split": False, "arena.size": [5, 5]})
    assert raw == MINIMAL
    assert out["flock"] == {"split": False} and out["arena"]["size"] == [5, 5]


def test_parse_scenario_names_its_source():
    s = parse_scenario(to_toml(MINIMAL), source="log.mcap")
    assert s.source == "log.mcap"
    with pytest.raises(ScenarioError, match=r"^log\.mcap: dims: "):
        parse_scenario(to_toml(mutated({"dims": 5})), source="log.mcap")


def test_sample_particles_is_seeded_and_lands_in_free_space():
    s = load_scenario("paper_fig8")
    a = sample_particles(s, np.random.default_rng(1))
    b = sample_particles(s, np.random.default_rng(1))
    c = sample_particles(s, np.random.default_rng(2))
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)
    assert a.shape == (s.particles_total, 2) == (64, 2)
    r = s.particles.radius
    assert ((a >= r) & (a <= np.asarray(s.arena.size) - r)).all()
    for obstacle in s.obstacles:
        assert (geometry.signed_distance_to_polygon(a, obstacle.polygon) >= r).all()


def test_sample_particles_puts_explicit_points_last(tmp_path):
    points = [{"position": [9.0, 9.0]}, {"position": [1.0, 9.0]}]
    s = load_scenario(write(tmp_path, mutated({"particles.points": points})))
    sampled = sample_particles(s, np.random.default_rng(0))
    assert len(sampled) == s.particles_total == 7
    np.testing.assert_array_equal(sampled[-2:], [[9.0, 9.0], [1.0, 9.0]])


def test_sample_particles_3d_respects_the_prism_extent(tmp_path):
    changes = {"obstacles.0.z": [0.0, 1.0], "particles.clusters.0.center": [3.0, 5.0, 2.5]}
    s = load_scenario(write(tmp_path, mutated(changes, MINIMAL_3D)))
    sampled = sample_particles(s, np.random.default_rng(0))
    assert sampled.shape == (5, 3)
    above = geometry.point_in_polygon(sampled[:, :2], s.obstacles[0].polygon)
    assert (sampled[above, 2] >= 1.0 + s.particles.radius).all()


def test_unfillable_cluster_names_the_cluster(tmp_path):
    clusters = [
        {"center": [7.0, 5.0], "count": 3, "spread": 0.5},
        {"center": [3.0, 5.0], "count": 3, "spread": 0.1},  # deep inside the obstacle
    ]
    s = load_scenario(write(tmp_path, mutated({"particles.clusters": clusters})))
    with pytest.raises(ScenarioError) as info:
        sample_particles(s, np.random.default_rng(0))
    assert str(info.value).startswith(f"{s.source}: [[particles.clusters]][2]: ")
