"""The sections placed in the arena (obstacles, depot, goal, particles): each is checked
against the arena and the obstacles read before it, with the free-space tests of space."""

from __future__ import annotations

import numpy as np

from socs_mj.config.reader import Table, fmt, is_vertex
from socs_mj.config.schema import (
    DEPOT_SPACING,
    Arena,
    Cluster,
    Depot,
    Goal,
    Obstacle,
    Particles,
    Robots,
)
from socs_mj.config.space import depot_capacity, hits_obstacle, inside_arena, z_overlaps
from socs_mj.core import geometry
from socs_mj.core.text import shown_value

MAX_VERTICES = 1000  # the simplicity test compares every edge with every other
MIN_OBSTACLE_AREA = 1e-4  # m^2: a sliver below this is a typo, not an obstacle


def _polygon(t: Table, arena: Arena) -> tuple[tuple[float, float], ...]:
    """[[obstacles]] polygon: a simple polygon with every vertex inside the arena."""
    raw = t.value("polygon")
    if not isinstance(raw, list | tuple) or not all(map(is_vertex, raw)):
        t.fail("polygon", f"must be an array of [x, y] vertices, got {shown_value(raw)}")
    if not 3 <= len(raw) <= MAX_VERTICES:
        t.fail("polygon", f"needs 3 to {MAX_VERTICES} vertices, got {len(raw)}")
    poly = np.array(raw, dtype=float)
    if not np.isfinite(poly).all():
        t.fail("polygon", "vertices must be finite")
    width, height = arena.size[:2]
    for k, (x, y) in enumerate(poly, 1):
        if not (0 <= x <= width and 0 <= y <= height):
            t.fail(
                "polygon",
                f"vertex {k} {fmt((x, y))} lies outside the arena [0, {width:g}] x [0, {height:g}]",
            )
    if len(np.unique(poly, axis=0)) < len(poly):
        t.fail("polygon", "has a repeated vertex")
    if np.linalg.matrix_rank(poly - poly.mean(axis=0)) < 2:
        t.fail("polygon", "has zero area (all vertices on one line)")
    area = _fan_area(poly)
    if area < MIN_OBSTACLE_AREA:
        t.fail(
            "polygon",
            f"encloses almost no area ({area:.3g} m^2, at least {MIN_OBSTACLE_AREA:g}): "
            "its vertices lie nearly on one line",
        )
    if not geometry.is_simple(poly):
        t.fail("polygon", "is self-intersecting")
    return tuple((float(x), float(y)) for x, y in geometry.ensure_ccw(poly))


def _fan_area(poly: np.ndarray) -> float:
    """Area of the triangles fanned from the first vertex, unsigned, so a polygon that
    folds over itself is not mistaken for a flat one."""
    a, b = poly[1:-1] - poly[0], poly[2:] - poly[0]
    return 0.5 * float(np.abs(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]).sum())


def read_obstacle(t: Table, dims: int, arena: Arena) -> Obstacle:
    """[[obstacles]]: a polygon, plus the prism's z = [z0, z1] in 3D (and only in 3D)."""
    polygon = _polygon(t, arena)
    z = None
    if dims == 2 and "z" in t.data:
        t.fail("z", "only for dims = 3")
    if dims == 3:
        z = t.vector("z", 2, ge=0, le=arena.size[2])
        if z[0] >= z[1]:
            t.fail("z", f"must be [z0, z1] with z0 < z1, got [{z[0]:g}, {z[1]:g}]")
    t.finish()
    return Obstacle(polygon=polygon, z=z)


def read_depot(t: Table, dims: int, arena: Arena, robots: Robots, obstacles) -> Depot:
    """[depot]: inside the arena, clear of obstacles, with a grid slot for every robot."""
    depot = Depot(center=t.vector("center", dims), size=t.vector("size", dims, gt=0))
    lo = np.subtract(depot.center, np.divide(depot.size, 2))
    hi = np.add(depot.center, np.divide(depot.size, 2))
    if (lo < 0).any() or (hi > np.asarray(arena.size)).any():
        t.fail(
            "center", f"depot {fmt(lo)} to {fmt(hi)} extends outside the arena {fmt(arena.size)}"
        )
    if np.allclose(depot.center[:2], np.divide(arena.size[:2], 2), rtol=0, atol=1e-9):
        t.fail(
            "center",
            f"{fmt(depot.center[:2])} is the arena's centre; the flock leaves the depot "
            "toward the centre, so the depot must lie off it",
        )
    rect = [(lo[0], lo[1]), (hi[0], lo[1]), (hi[0], hi[1]), (lo[0], hi[1])]
    for k, obstacle in enumerate(obstacles, 1):
        z_lo, z_hi = (lo[2], hi[2]) if dims == 3 else (0.0, 0.0)
        if geometry.polygons_overlap(rect, obstacle.polygon) and z_overlaps(obstacle, z_lo, z_hi):
            t.fail("center", f"depot overlaps [[obstacles]][{k}]")
    capacity = depot_capacity(depot, robots.radius)
    if capacity < robots.count:
        t.fail(
            "size",
            f"holds only {capacity} robots in a grid with spacing "
            f"{DEPOT_SPACING:g} * radius = {DEPOT_SPACING * robots.radius:g} m, "
            f"but [robots] count is {robots.count}",
        )
    t.finish()
    return depot


def read_goal(t: Table, dims: int, arena: Arena, obstacles) -> Goal:
    """[goal]: a disc (ball in 3D) inside the arena that no obstacle touches."""
    goal = Goal(center=t.vector("center", dims), radius=t.number("radius", gt=0))
    half_side = min(arena.size[:2]) / 2
    if goal.radius >= half_side:
        t.fail(
            "radius", f"must be < half the smaller arena side ({half_side:g}), got {goal.radius:g}"
        )
    center = np.asarray(goal.center)
    if not inside_arena(center[None], arena)[0]:
        t.fail("center", f"{fmt(center)} lies outside the arena {fmt(arena.size)}")
    z = center[2] if dims == 3 else 0.0
    for k, obstacle in enumerate(obstacles, 1):
        if not z_overlaps(obstacle, z - goal.radius, z + goal.radius):
            continue
        if geometry.point_in_polygon(center[:2], obstacle.polygon):
            t.fail("center", f"{fmt(center)} lies inside [[obstacles]][{k}]")
        dist = float(geometry.distance_to_polygon(center[:2], obstacle.polygon))
        if dist < goal.radius:
            t.fail(
                "center",
                f"goal (radius {goal.radius:g}) overlaps [[obstacles]][{k}], "
                f"which is {dist:.3g} m from its centre",
            )
    t.finish()
    return goal


def _cluster(t: Table, dims: int, arena: Arena) -> Cluster:
    """[[particles.clusters]]: a Gaussian cluster centred inside the arena."""
    cluster = Cluster(
        center=t.vector("center", dims),
        count=t.integer("count", ge=1),
        spread=t.number("spread", gt=0),
    )
    if not inside_arena(np.asarray(cluster.center)[None], arena)[0]:
        t.fail("center", f"{fmt(cluster.center)} lies outside the arena {fmt(arena.size)}")
    t.finish()
    return cluster


def _point(t: Table, dims: int, arena: Arena, obstacles, radius: float) -> tuple[float, ...]:
    """[[particles.points]] position: free space, by the same test samples must pass."""
    position = t.vector("position", dims)
    p = np.asarray(position)[None]
    if not inside_arena(p, arena, radius)[0]:
        t.fail(
            "position",
            f"{fmt(position)} lies outside the arena {fmt(arena.size)} "
            f"(or within the particle radius {radius:g} of a wall)",
        )
    for k, obstacle in enumerate(obstacles, 1):
        if hits_obstacle(p, obstacle, radius)[0]:
            t.fail(
                "position",
                f"{fmt(position)} lies inside [[obstacles]][{k}] "
                f"or within the particle radius {radius:g} of it",
            )
    t.finish()
    return position


def read_particles(t: Table, dims: int, arena: Arena, obstacles) -> Particles:
    """[particles]: the safety radius S_p cannot be smaller than the particle itself."""
    radius = t.number("radius", Particles.radius, gt=0)
    safety_radius = t.number("safety_radius", Particles.safety_radius, gt=0)
    if safety_radius < radius:
        t.fail(
            "safety_radius", f"must be >= [particles] radius ({radius:g}), got {safety_radius:g}"
        )
    particles = Particles(
        radius=radius,
        safety_radius=safety_radius,
        gain=t.number("gain", Particles.gain, ge=0),
        mass=t.number("mass", Particles.mass, gt=0),
        motion=t.string("motion", Particles.motion, choices=("static", "pso")),
        flee_radius=t.number("flee_radius", Particles.flee_radius, gt=0),
        max_speed=t.number("max_speed", Particles.max_speed, gt=0),
        clusters=tuple(_cluster(c, dims, arena) for c in t.tables("clusters")),
        points=tuple(_point(p, dims, arena, obstacles, radius) for p in t.tables("points")),
    )
    t.finish()
    return particles
