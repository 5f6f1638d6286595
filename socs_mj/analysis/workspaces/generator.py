"""generate(family, seed): one workspace as commented TOML text, the same text for the
same seed. A draw that the loader refuses, or that is not solvable (goal or a cluster out
of reach of the flock at its narrowest, control.planning.narrowest_way, or more particles
than all its robots can cage), is thrown away and the next draw from the same generator
is tried, at most MAX_ATTEMPTS times."""

from __future__ import annotations

import functools
import math
import zlib
from collections.abc import Mapping

import numpy as np

from socs_mj.analysis.workspaces.canvas import (
    SIDES,
    TRIES,
    Canvas,
    LayoutError,
    depot_on_side,
    depot_size,
    draw,
)
from socs_mj.analysis.workspaces.families import FAMILIES, Family
from socs_mj.analysis.workspaces.render import to_toml, toml_value
from socs_mj.config import (
    Depot,
    Flock,
    Scenario,
    ScenarioError,
    apply_overrides,
    parse_scenario,
    reach_map,
)
from socs_mj.control.geometry import geometry_for
from socs_mj.control.planning import narrowest_way

MAX_ATTEMPTS = 50
PASSED_SHARE = 0.75  # of its disc's diameter: the narrowest gap config.reach lets through
CROSSINGS = 4  # T_max: this many crossings of the arena's diagonal at the cruise speed
GOAL_DISTANCE = 0.55  # the goal's centre is at least this share of the diagonal away


def t_max_for(size, detour: float) -> float:
    """CROSSINGS crossings of the diagonal at the default cruise speed, rounded up to 10 s."""
    seconds = CROSSINGS * detour * math.hypot(*size) / Flock.cruise_speed
    return float(10 * math.ceil(seconds / 10))


def flock_width(scenario: Scenario) -> float:
    """The flock's narrowest deformable width: the narrowest gap it can pass at all."""
    return narrowest_way(scenario)


def holds_every_particle(scenario: Scenario) -> bool:
    """All the robots together cage every particle: C(N) >= the particles there are.

    The flock delivers once, so a workspace with more particles than C(N) caps the
    delivered share below one whatever the controller does (six robots cage 13).
    """
    return geometry_for(scenario).capacity(scenario.robots.count) >= scenario.particles_total


def solvable(scenario: Scenario, width: float | None = None) -> bool:
    """All the robots can cage every particle, every gap on some way from the depot to
    the goal is at least `width` wide (default: the flock at its narrowest), and the
    flock's centre gets within `width` of every cluster centre (its cage then reaches
    over it, or it is a cluster pressed into a corner the flock may give up).

    The reachability grid passes gaps down to PASSED_SHARE of its disc's diameter, so
    the disc is made that much wider: no gap narrower than `width` is counted open.
    """
    if not holds_every_particle(scenario):
        return False
    width = flock_width(scenario) if width is None else width
    rmap = reach_map(scenario, width / 2 / PASSED_SHARE)
    goal = scenario.goal
    if not rmap.touches(np.asarray(goal.center), goal.radius)[0]:
        return False
    centres = np.array([c.center for c in scenario.particles.clusters])
    return bool(rmap.touches(centres, width).all()) if len(centres) else True


def _goal(rng, family: Family, size, depot: Depot) -> tuple[tuple[float, ...], float]:
    """A goal far from the depot (the farthest of the draws if none is far enough)."""
    radius = draw(rng, *family.goal_radius)
    margin = radius + 0.4
    width, height = size[:2]
    best, best_distance = None, -1.0
    for _ in range(TRIES):
        x = (
            width - margin - rng.uniform(0, 1)
            if family.ends
            else rng.uniform(margin, width - margin)
        )
        centre = np.round([x, rng.uniform(margin, height - margin)], 2)
        distance = float(np.linalg.norm(centre - np.asarray(depot.center[:2])))
        if distance > best_distance:
            best, best_distance = centre, distance
        if distance >= GOAL_DISTANCE * math.hypot(width, height):
            break
    centre = tuple(float(v) for v in best)
    if family.dims == 3:
        centre += (round(size[2] - draw(rng, 0.5, 1.0) * radius, 2),)
    return centre, radius


def _canvas(rng, family: Family) -> Canvas:
    """Arena, robots, depot and goal: what every family draws the same way."""
    size = [draw(rng, *family.width, step=0.5), draw(rng, *family.height, step=0.5)]
    if family.depth is not None:
        size.append(draw(rng, *family.depth, step=0.5))
    robots = int(rng.integers(family.robots[0], family.robots[1] + 1))
    along, across = depot_size(rng, robots)
    side = "west" if family.ends else SIDES[int(rng.integers(0, 4))]
    t = rng.uniform(0.2, 0.8) if family.ends else rng.uniform(0, 1)
    centre, box = depot_on_side(size, side, along, across, t)
    if family.dims == 3:
        height = draw(rng, 0.5, 1.0)
        centre += (round(size[2] - height / 2 - draw(rng, 0.2, 1.0), 2),)
        box += (height,)
    depot = Depot(center=centre, size=box)
    goal_centre, goal_radius = _goal(rng, family, size, depot)
    return Canvas(rng, tuple(size), robots, depot, goal_centre, goal_radius)


def _raw(canvas: Canvas, family: Family, seed: int) -> dict:
    """The scenario dict: geometry, robots, particles, depot, goal and T_max only."""
    raw = {
        "name": f"{family.name}-{seed}",
        "description": f"Generated {family.name} workspace, seed {seed}: {family.summary}",
        "dims": family.dims,
        "seed": seed,
        "arena": {"size": list(canvas.size)},
        "robots": {"count": canvas.robots},
        "depot": {"center": list(canvas.depot.center), "size": list(canvas.depot.size)},
        "goal": {"center": list(canvas.goal_centre), "radius": canvas.goal_radius},
        "particles": {"motion": family.motion, "clusters": []},
        "obstacles": [],
        "supervisor": {"t_max": t_max_for(canvas.size, family.detour)},
    }
    for site in canvas.sites:
        cluster = {"center": list(site.centre), "count": site.count, "spread": site.spread}
        raw["particles"]["clusters"].append(cluster)
    for piece in canvas.pieces:
        obstacle = {"polygon": [[float(x), float(y)] for x, y in piece.polygon]}
        if piece.z is not None:
            obstacle["z"] = list(piece.z)
        raw["obstacles"].append(obstacle)
    if not raw["obstacles"]:
        del raw["obstacles"]
    return raw


def _nearest_wall(scenario: Scenario) -> str:
    """The arena wall nearest the depot's centre."""
    (x, y), (width, height) = scenario.depot.center[:2], scenario.arena.size[:2]
    gaps = {"south": y, "east": width - x, "north": height - y, "west": x}
    return min(gaps, key=gaps.get)


def _header(family: Family, seed: int, overrides, width: float) -> list[str]:
    """What the file is and how it was made."""
    header = [
        f"{family.name}-{seed}: a generated '{family.name}' workspace ({family.summary}).",
        "",
        f"Written by `socs generate {family.name} --seed {seed}` (socs_mj.analysis.workspaces)",
        "from a numpy Generator seeded with the family and the seed: the same command",
        "writes the same file. It holds only geometry, robots, particles, depot, goal and",
        "T_max: every controller key keeps its default. Solvable by construction: all the",
        f"robots can cage every particle, and a disc {width:.2f} m across (the flock at its",
        "narrowest: an empty deformed arc) can reach the goal and every cluster centre",
        "from the depot.",
    ]
    if overrides:
        settings = ", ".join(f"{k}={toml_value(v)}" for k, v in overrides.items())
        header.append(f"Then set by --set: {settings}")
    return header


def _notes(scenario: Scenario, canvas: Canvas, family: Family, raw: dict) -> dict[str, str]:
    """The comment above each section, from the scenario as finally loaded."""
    distance = np.linalg.norm(np.subtract(scenario.goal.center, scenario.depot.center))
    diagonal = math.hypot(*scenario.arena.size)
    detour = f", times {family.detour:g} for detours" if family.detour != 1 else ""
    notes = {
        "arena": " x ".join(f"{v:g}" for v in scenario.arena.size) + " m",
        "robots": f"{scenario.robots.count} robots wait in the depot",
        "depot": f"by the {_nearest_wall(scenario)} wall",
        "goal": f"{distance:.1f} m from the depot's centre",
        "particles": f"{scenario.particles_total} particles in "
        f"{len(scenario.particles.clusters)} clusters",
        "obstacles": f"{len(scenario.obstacles)} obstacles",
        "supervisor": f"T_max: {CROSSINGS} crossings of the {diagonal:.1f} m diagonal at "
        f"{Flock.cruise_speed:g} m/s{detour}",
    }
    extra = {key: "set by --set" for key, value in raw.items() if isinstance(value, dict)}
    return {**extra, **notes}


def _labels(canvas: Canvas, overrides: Mapping[str, object]) -> dict[str, list[str]]:
    """The comment after each cluster and obstacle, unless --set replaced that array."""
    labels = {
        "particles.clusters": [s.label for s in canvas.sites],
        "obstacles": [p.label for p in canvas.pieces],
    }
    replaced = [k for k in labels if any(o == k or k.startswith(o + ".") for o in overrides)]
    return {k: v for k, v in labels.items() if k not in replaced}


def _cluster_draws(rng, family: Family):
    """(count, spread) of each cluster the workspace asks for, drawn as they are placed."""
    for _ in range(int(rng.integers(family.clusters[0], family.clusters[1] + 1))):
        count = int(rng.integers(family.particles[0], family.particles[1] + 1))
        yield count, draw(rng, *family.spread, step=0.05)


def _attempt(rng, family: Family, seed: int) -> Canvas | None:
    """One draw, or None when it cannot be laid out."""
    canvas = _canvas(rng, family)
    try:
        family.obstacles(canvas)
    except LayoutError:
        return None
    family.sites(canvas, _cluster_draws(rng, family))
    return canvas if canvas.sites else None


def _solvable_draw(family: Family, seed: int, source: str) -> tuple[Canvas, dict, Scenario]:
    """The first draw the loader accepts and the flock at its narrowest can solve."""
    rng = np.random.default_rng([seed, zlib.crc32(family.name.encode())])
    for _ in range(MAX_ATTEMPTS):
        canvas = _attempt(rng, family, seed)
        if canvas is None:
            continue
        raw = _raw(canvas, family, seed)
        try:
            scenario = parse_scenario(to_toml(raw, (), {}, {}), source)
        except ScenarioError:
            continue
        if solvable(scenario):
            return canvas, raw, scenario
    raise RuntimeError(f"{source}: no solvable draw in {MAX_ATTEMPTS} attempts")


PLACEMENTS = ("open", "wall", "corner", "obstacle", "pocket")  # where a cluster can be put


@functools.lru_cache(maxsize=4)
def _workspace(family: str, seed: int) -> tuple[Canvas, dict, Scenario]:
    """Workspace `seed` of `family` as drawn, kept for the next few calls: a draw takes
    50-350 ms, and the generalization benchmark asks for a workspace's file and then
    for its placements. Callers copy before they change anything of it."""
    return _solvable_draw(FAMILIES[family], seed, _source(family, seed))


def _source(family: str, seed: int) -> str:
    """How errors name a generated workspace, which has no file."""
    return f"<generated {family} seed {seed}>"


def placements(family: str, seed: int) -> list[str]:
    """Where the generator put each cluster of workspace `seed` of `family`, in the
    order of its clusters, as one of PLACEMENTS (its comment in the file says more):
    what a run delivered of each tells which placements the flock fails at."""
    canvas, _, _ = _workspace(family, seed)
    return [placement_of(site.label) for site in canvas.sites]


def placement_of(label: str) -> str:
    """The PLACEMENTS entry of a site's label (`in the south-west corner`: corner)."""
    for kind in PLACEMENTS[1:]:
        if kind in label:
            return kind
    return "open"


def generate(family: str, seed: int, overrides: Mapping[str, object] | None = None) -> str:
    """The TOML text of workspace `seed` of `family`, with the overrides applied.

    Raises KeyError for an unknown family and ScenarioError for an override the
    loader refuses.
    """
    spec = FAMILIES[family]
    source = _source(family, seed)
    canvas, raw, scenario = _workspace(family, seed)
    overrides = dict(overrides or {})
    if overrides:
        scenario = parse_scenario(to_toml(raw, (), {}, {}), source, overrides)
        raw = apply_overrides(raw, overrides, source)
    header = _header(spec, seed, overrides, flock_width(scenario))
    comments = header, _notes(scenario, canvas, spec, raw)
    return to_toml(raw, *comments, _labels(canvas, overrides))
