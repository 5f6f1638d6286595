"""The workspace generator: every family gives loadable, solvable workspaces within its
ranges, the same text for the same seed, and `socs generate` writes them or refuses bad
input in one line."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest
from scenarios import tiny
from test_cli import refused

from socs_mj.analysis.workspaces import FAMILIES, flock_width, generate, solvable, t_max_for
from socs_mj.analysis.workspaces.generator import (
    PASSED_SHARE,
    PLACEMENTS,
    placement_of,
    placements,
)
from socs_mj.cli import main
from socs_mj.config import (
    ScenarioError,
    goal_reachable,
    load_scenario,
    parse_scenario,
    reach_map,
)
from socs_mj.control.geometry import geometry_for
from socs_mj.core import geometry
from socs_mj.env.rollout import run_episode
from socs_mj.sim.layout import sample_particles

SEEDS = range(50)
WRITTEN = {"name", "description", "dims", "seed", "arena", "robots", "depot", "goal"}
WRITTEN |= {"particles", "obstacles", "supervisor"}


def within(value: float, bounds) -> bool:
    return bounds[0] - 1e-9 <= value <= bounds[1] + 1e-9


def check_written_keys(raw: dict) -> None:
    """Geometry, robots, particles, depot, goal and T_max only: no controller key."""
    assert set(raw) <= WRITTEN
    assert set(raw["robots"]) == {"count"}
    assert set(raw["supervisor"]) == {"t_max"}
    assert set(raw["particles"]) == {"motion", "clusters"}


def check_ranges(scenario, family) -> None:
    sides = [family.width, family.height] + ([family.depth] if family.depth else [])
    assert all(within(v, r) for v, r in zip(scenario.arena.size, sides, strict=True))
    assert within(scenario.robots.count, family.robots)
    clusters = scenario.particles.clusters
    assert 1 <= len(clusters) <= family.clusters[1]
    assert all(within(c.count, family.particles) for c in clusters)
    assert all(c.spread <= family.spread[1] for c in clusters)
    assert scenario.particles.motion == family.motion
    assert scenario.supervisor.t_max == t_max_for(scenario.arena.size, family.detour)


def check_clear_of_depot_and_goal(scenario) -> None:
    (cx, cy), (sx, sy) = scenario.depot.center[:2], scenario.depot.size[:2]
    box = [(cx - sx / 2, cy - sy / 2), (cx + sx / 2, cy - sy / 2)]
    box += [(cx + sx / 2, cy + sy / 2), (cx - sx / 2, cy + sy / 2)]
    for obstacle in scenario.obstacles:
        assert not geometry.polygons_overlap(box, obstacle.polygon)
        gap = geometry.signed_distance_to_polygon(scenario.goal.center[:2], obstacle.polygon)
        assert gap >= scenario.goal.radius + 0.5


@pytest.mark.parametrize("name", FAMILIES)
def test_every_workspace_loads_is_solvable_and_keeps_to_its_family(name):
    family = FAMILIES[name]
    for seed in SEEDS:
        text = generate(name, seed)
        scenario = parse_scenario(text, f"{name}-{seed}")
        assert scenario.dims == family.dims and scenario.seed == seed
        check_written_keys(tomllib.loads(text))
        check_ranges(scenario, family)
        check_clear_of_depot_and_goal(scenario)
        width = flock_width(scenario)
        flock = reach_map(scenario, width / 2 / PASSED_SHARE)  # gaps of `width` or more
        assert flock.touches(np.asarray(scenario.goal.center), scenario.goal.radius)[0]
        centres = np.array([c.center for c in scenario.particles.clusters])
        assert flock.touches(centres, width).all()
        particles = sample_particles(scenario, np.random.default_rng(seed))
        assert len(particles) == scenario.particles_total
        assert geometry_for(scenario).capacity(scenario.robots.count) >= len(particles)


@pytest.mark.parametrize("name", FAMILIES)
def test_the_same_seed_gives_the_same_text_and_another_seed_another(name):
    text = generate(name, 7)
    assert generate(name, 7) == text
    assert generate(name, 8) != text
    assert text.startswith(f"# {name}-7: a generated '{name}' workspace")


def test_the_families_are_what_they_say():
    static = parse_scenario(generate("static", 0))
    assert static.particles.motion == "static"
    reef = parse_scenario(generate("reef_3d", 0))
    assert reef.obstacles and all(o.z[0] == 0.0 for o in reef.obstacles)
    assert not parse_scenario(generate("open_3d", 0)).obstacles
    corridor = parse_scenario(generate("corridor", 0))
    assert corridor.depot.center[0] < corridor.arena.size[0] / 4 < corridor.goal.center[0]
    pockets = sum(generate("concave", seed).count("inside a U pocket") for seed in range(10))
    assert pockets >= 20
    doors = [generate("rooms", seed) for seed in range(10)]
    assert all("door" in text for text in doors)


def test_overrides_are_applied_to_the_written_file():
    text = generate("open", 1, {"flock.split": False, "robots.count": 5})
    scenario = parse_scenario(text)
    assert scenario.flock.split is False and scenario.robots.count == 5
    assert "# Then set by --set: flock.split=false, robots.count=5" in text
    assert "[flock]\nsplit = false" in text


@pytest.mark.parametrize(
    ("overrides", "key"),
    [({"robots.count": "many"}, "[robots] count"), ({"flock.d_rmin": 0.1}, "[flock] d_rmin")],
)
def test_a_bad_override_is_refused_in_one_line(overrides, key):
    with pytest.raises(ScenarioError) as info:
        generate("clutter", 2, overrides)
    assert str(info.value).startswith(f"<generated clutter seed 2>: {key}: ")
    assert "(set by an override)" in str(info.value)


def test_solvable_needs_room_for_the_flock_not_just_a_robot():
    # a wall across the arena with a 0.45 m gap: a robot (0.3 m) passes, the flock at
    # its narrowest (0.6 m) does not
    wall = [[(0, 4), (3.5, 4), (3.5, 4.3), (0, 4.3)], [(3.95, 4), (8, 4), (8, 4.3), (3.95, 4.3)]]
    scenario = parse_scenario(tiny("gap", 0, [], 5.0, 10.0, 1, goal=(2.0, 6.5), obstacles=wall))
    assert goal_reachable(scenario, scenario.robots.radius)
    assert not solvable(scenario)


def test_solvable_needs_robots_enough_to_cage_every_particle():
    scenario = parse_scenario(generate("open", 0))
    assert solvable(scenario)
    capacity = geometry_for(scenario).capacity(scenario.robots.count)
    clusters = [
        {"center": list(c.center), "count": c.count, "spread": c.spread}
        for c in scenario.particles.clusters
    ]
    clusters[0]["count"] += capacity - scenario.particles_total + 1
    crowded = parse_scenario(generate("open", 0, {"particles.clusters": clusters}))
    assert not solvable(crowded)


def test_an_unknown_family_is_a_key_error():
    with pytest.raises(KeyError):
        generate("swamp", 0)


@pytest.mark.parametrize("name", ["rooms", "reef_3d"])
def test_a_workspace_runs_with_every_controller_key_at_its_default(name):
    text = generate(name, 0, {"supervisor.t_max": 6.0, "supervisor.t_min": 3.0})
    result = run_episode(parse_scenario(text), seed=0)
    assert result.summary["finish_time_s"] <= 12.0 + 1e-6
    assert result.summary["nonfinite"] is False


def test_the_cli_writes_a_loadable_file(capsys, tmp_path):
    out = tmp_path / "sub" / "clutter4.toml"
    argv = ["generate", "clutter", "--seed", "4", "--set", "robots.count=9", "--out", str(out)]
    assert main(argv) == 0
    assert capsys.readouterr().out == f"written  {out}\n"
    assert out.read_text() == generate("clutter", 4, {"robots.count": 9})
    assert load_scenario(out).robots.count == 9


def test_the_cli_lists_and_prints(capsys):
    assert main(["generate", "--list"]) == 0
    listed = [line.split()[0] for line in capsys.readouterr().out.splitlines()]
    assert listed == list(FAMILIES)
    assert main(["generate", "walls", "--seed", "3"]) == 0
    assert capsys.readouterr().out == generate("walls", 3)


@pytest.mark.parametrize(
    ("argv", "start"),
    [
        (["generate", "swamp"], "socs generate: FAMILY: unknown family 'swamp'"),
        (["generate"], "socs generate: FAMILY: missing"),
        (["generate", "open", "--seed", "-1"], "socs generate: --seed: must be >= 0"),
        (["generate", "open", "--seed", "x"], "socs generate: argument --seed"),
        (["generate", "open", "--set", "nonsense"], "override: nonsense: expected key=value"),
        (["generate", "open", "--set", "robots.count=0"], "<generated open seed 0>: [robots]"),
    ],
)
def test_the_cli_refuses_bad_input_in_one_line(capsys, tmp_path, argv, start):
    out = tmp_path / "w.toml"
    assert refused(capsys, [*argv, "--out", str(out)]).startswith(start)
    assert not out.exists()


def test_the_cli_help_lists_the_families(capsys):
    with pytest.raises(SystemExit):
        main(["generate", "--help"])
    help_text = capsys.readouterr().out
    assert all(name in help_text for name in FAMILIES)


@pytest.mark.parametrize("name", ["concave", "walls", "open"])
def test_placements_name_where_each_written_cluster_was_put(name):
    """One placement per cluster, in the file's order, as its comment says."""
    for seed in range(4):
        text = generate(name, seed)
        comments = [
            line.split("#", 1)[1] for line in text.splitlines() if "[[particles.clusters]]" in line
        ]
        kinds = placements(name, seed)
        assert kinds == [placement_of(comment) for comment in comments]
        assert len(kinds) == len(tomllib.loads(text)["particles"]["clusters"])
        assert set(kinds) <= set(PLACEMENTS)
    seen = {kind for seed in range(8) for kind in placements(name, seed)}
    assert seen == {"concave": {"pocket", "open"}, "walls": {"wall", "corner", "obstacle"}}.get(
        name, {"open"}
    )


def test_placement_of_reads_each_label_the_layouts_write():
    labels = {
        "in the open": "open",
        "inside a U pocket": "pocket",
        "in the north-east corner": "corner",
        "against the south wall": "wall",
        "against obstacle 3": "obstacle",
    }
    assert {label: placement_of(label) for label in labels} == labels
