"""Fishing-net geometry for dims = 3: the 2D arc (control.geometry.arc) lifted onto a sphere.

The net is a spherical cap of radius R_F around the flock's centre, its pole at
the back and its open side (the mouth) facing the heading. ``span`` keeps its 2D
meaning: the arc's span, so the cap reaches the polar angle ``theta = span / 2``
from the back pole (a 240-degree arc gives a cap whose rim is 120 degrees from the
pole).

Slots. One robot sits on the back pole and the rest on rings of equal polar steps
out to the rim, each ring getting robots in proportion to its circumference, so the
mesh is about as fine along the rings as across them. The rim ring closes the
mouth's edge, as the arc's two tips do in 2D. The neighbour spacing at unit radius is
the largest distance from a slot to its nearest neighbour; R(n, d) scales the unit
layout so that it equals d.

Capacity. The caged region is the convex hull of the net's robots (the cage test),
not the ball-minus-cap their cap lies on: few robots enclose far less than that. A
fish needs a ball of its safety radius S_p, and loose fish fill the hull with the
packing density base.PACKING; as in 2D the usable radius is R_F minus a robot radius
and S_p, so with H(n) the hull volume of the unit layout::

    C(n) = floor(PACKING * H(n) (R(n, D_Rmax) - r_robot - S_p)^3 / (4/3 pi S_p^3))

A net of n robots moving at cruise speed through open water was measured to hold
about that many fish (within a factor of two; scripts in the issue-11 note).
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numba import njit
from scipy.spatial import ConvexHull, QhullError

from socs_mj.control.geometry.base import (
    MIN_FLOCK,
    PACKING,
    FormationGeometry,
    Sizing,
    cage_count,
    within_spacing,
)
from socs_mj.control.state import Formation
from socs_mj.core.vec import clamp, float_rows, squared_distance


def rim_angle(span: float) -> float:
    """Polar angle of the cap's rim from its back pole."""
    return span / 2.0


def ring_counts(n: int, span: float) -> tuple[int, ...]:
    """Robots per ring, from the pole's single robot out to the rim ring."""
    theta = rim_angle(span)
    rings = max(1, round(math.sqrt((n - 1) * theta**2 / (2 * math.pi * (1 - math.cos(theta))))))
    weights = np.sin(theta * np.arange(1, rings + 1) / rings)
    share = (n - 1) * weights / weights.sum()
    counts = np.floor(share).astype(int)
    counts[np.argsort(counts - share, kind="stable")[: n - 1 - counts.sum()]] += 1
    return (1, *(int(c) for c in counts if c > 0))


@functools.lru_cache(maxsize=64)
def unit_slots(n: int, span: float) -> np.ndarray:
    """(n, 3) slots of a unit cap whose back pole is -z (mouth toward +z); cached."""
    theta = rim_angle(span)
    counts = ring_counts(n, span)
    rings = len(counts) - 1
    points = []
    for ring, count in enumerate(counts):
        polar = theta * ring / max(rings, 1)
        azimuth = 2 * math.pi * (np.arange(count) + 0.5 * (ring % 2)) / count
        points.append(
            np.stack(
                [
                    math.sin(polar) * np.cos(azimuth),
                    math.sin(polar) * np.sin(azimuth),
                    np.full(count, -math.cos(polar)),
                ],
                axis=1,
            )
        )
    slots = np.concatenate(points)
    slots.flags.writeable = False
    return slots


@functools.lru_cache(maxsize=64)
def unit_spacing(n: int, span: float) -> float:
    """Largest nearest-neighbour distance of the unit layout: the mesh's widest gap."""
    slots = unit_slots(n, span)
    gaps = np.linalg.norm(slots[:, None] - slots[None], axis=2)
    np.fill_diagonal(gaps, np.inf)
    return float(gaps.min(axis=1).max())


def net_radius(n: int, spacing: float, span: float) -> float:
    """R(n, d): the cap radius at which neighbouring robots are `spacing` apart."""
    return spacing / unit_spacing(n, span)


def region_volume(radius: float, span: float) -> float:
    """Volume of the ball minus the cap beyond the mouth's plane."""
    if radius <= 0.0:
        return 0.0
    cut = radius * (1.0 + math.cos(rim_angle(span)))
    return 4.0 / 3.0 * math.pi * radius**3 - math.pi * cut**2 * (3 * radius - cut) / 3.0


def fish_volume(safety_radius: float) -> float:
    """Room one fish needs: a ball of its safety radius."""
    return 4.0 / 3.0 * math.pi * safety_radius**3


@functools.lru_cache(maxsize=64)
def unit_hull_volume(n: int, span: float) -> float:
    """Volume of the convex hull of a unit cap's n slots: what the net really encloses.

    Few robots span a hull far smaller than the ball-minus-cap region their cap lies
    on (6 robots enclose a quarter of it); the cage test is this hull, and a moving
    net of n robots was measured to hold about as many fish as the hull's room.
    """
    if n < MIN_FLOCK + 1:
        return 0.0
    try:
        return float(ConvexHull(unit_slots(n, span)).volume)
    except QhullError:
        return 0.0


def capacity(n: int, d_rmax: float, safety_radius: float, robot_radius: float, span: float) -> int:
    """C(n): fish a net of n robots can hold at its widest (module docstring)."""
    if n < MIN_FLOCK:
        return 0
    inner = max(net_radius(n, d_rmax, span) - robot_radius - safety_radius, 0.0)
    return cage_count(unit_hull_volume(n, span) * inner**3, fish_volume(safety_radius))


def radius_for_load(load: int, n: int, sizing: Sizing) -> float:
    """Smallest cap radius whose hull holds `load` fish, within the spacing limits."""
    needed = load * fish_volume(sizing.safety_radius) / PACKING
    unit = max(unit_hull_volume(n, sizing.span), 1e-9)
    radius = (needed / unit) ** (1.0 / 3.0) + sizing.robot_radius + sizing.safety_radius
    return within_spacing(radius, n, sizing, net_radius)


def frame(forward: np.ndarray) -> np.ndarray:
    """(3, 3) rows: two axes across the heading, then the heading itself.

    The first axis is kept horizontal (up x heading) so the net does not roll as it
    turns; a vertical heading falls back to the y axis. Written out in plain floats,
    not np.cross: the net is laid every control tick.
    """
    fx, fy, fz = _unit(forward)
    across = math.hypot(fx, fy)
    if across < 1e-6:
        return np.array([[0.0, 1.0, 0.0], [-fz, 0.0, 0.0], [fx, fy, fz]])
    sx, sy = -fy / across, fx / across
    return np.array([[sx, sy, 0.0], [-fz * sy, fz * sx, fx * sy - fy * sx], [fx, fy, fz]])


def _unit(vector) -> tuple[float, float, float]:
    """`vector` / max(length(vector), 1e-12) in plain floats, bit for bit: numpy's dot
    of three floats adds their squares left to right, as here."""
    x, y, z = np.asarray(vector, dtype=float).tolist()
    scale = max(math.sqrt(x * x + y * y + z * z), 1e-12)
    return x / scale, y / scale, z / scale


def cap_slots(
    centre: np.ndarray, forward: np.ndarray, radius: float, n: int, span: float
) -> np.ndarray:
    """(n, 3) slot positions of a cap around `centre` whose mouth faces `forward`."""
    return np.asarray(centre)[None, :3] + radius * (unit_slots(n, span) @ frame(forward))


def inside_net(points: np.ndarray, robots: np.ndarray) -> np.ndarray:
    """Which points lie inside the convex hull of the net's robots (its caged region).

    The hull of robots on a cap is the ball's part behind the mouth's plane, which
    is what the capacity counts. Fewer than four robots, or robots all in a plane,
    enclose nothing.
    """
    if len(robots) < 4 or len(points) == 0:
        return np.zeros(len(points), dtype=bool)
    robots = np.ascontiguousarray(robots, dtype=float)
    faces = _hull_faces(robots.tobytes(), robots.shape)
    if faces is None:
        return np.zeros(len(points), dtype=bool)
    return (points @ faces[:, :3].T + faces[:, 3] <= 0.0).all(axis=1)


@functools.lru_cache(maxsize=2)
def _hull_faces(robots: bytes, shape: tuple[int, int]) -> np.ndarray | None:
    """The hull's face equations (None: flat), cached: the controller and the metrics
    ask for the same robots' hull on the same tick."""
    try:
        faces = ConvexHull(np.frombuffer(robots).reshape(shape)).equations
    except QhullError:
        return None
    faces.flags.writeable = False
    return faces


@njit(cache=True)
def _nearest_gaps(xy, gaps):
    """Into `gaps`: each row's distance to its nearest other row (as core.vec.norms
    measures it), without the (n, n) array numpy would build for it every tick."""
    for i in range(len(xy)):
        gaps[i] = np.inf
        for j in range(len(xy)):
            if i != j:
                gaps[i] = min(gaps[i], np.sqrt(squared_distance(xy[i], xy[j])))


def turn_toward(current: np.ndarray, wanted: np.ndarray, max_angle: float) -> np.ndarray:
    """Unit vector `current` rotated toward `wanted` by at most `max_angle` rad (in plain
    floats: numpy's dot of three floats sums left to right, as here)."""
    wx, wy, wz = _unit(wanted)
    cx, cy, cz = current.tolist()
    cos = clamp(cx * wx + cy * wy + cz * wz, -1.0, 1.0)
    if math.acos(cos) <= max_angle:
        return np.array([wx, wy, wz])
    ax, ay, az = wx - cos * cx, wy - cos * cy, wz - cos * cz
    norm = math.sqrt(ax * ax + ay * ay + az * az)
    if norm < 1e-9:  # straight behind: turn about the horizontal side axis
        (ax, ay, az), norm = frame(current)[0].tolist(), 1.0
    ax, ay, az = ax / norm, ay / norm, az / norm
    c, s = math.cos(max_angle), math.sin(max_angle)
    return np.array([c * cx + s * ax, c * cy + s * ay, c * cz + s * az])


class NetGeometry(FormationGeometry):
    """The 3D fishing net: slots on a spherical cap, mouth forward, caging the convex hull
    of its robots.

    It neither deforms, splits nor pushes (fish have no contacts with robots).
    Deformation narrows an arc across a planar passage; a net passes between rocks by
    shrinking its cap to D_Rmin spacing, and a gap in a 3D wall has two widths, not
    one. Split and Merge weigh detours and meet on the planar map; in open water the
    voxel planner sends the whole net round a rock at little cost.
    """

    dims = 3
    supports_deformation = False
    supports_split = False
    supports_pushing = False  # fish have no contacts with the robots
    spacing_slack = 0.0  # the cap's spacing is read nearest-neighbour (neighbour_gaps)
    capacity_rule = staticmethod(capacity)
    radius_rule = staticmethod(net_radius)
    load_rule = staticmethod(radius_for_load)

    def new_formation(self, centre, facing: np.ndarray, radius: float, members) -> Formation:
        forward = facing / np.linalg.norm(facing)
        heading = math.atan2(forward[1], forward[0])
        return Formation(centre, heading, radius, radius, self.span, members, forward=forward)

    def layout(self, flock: Formation, size: int) -> np.ndarray:
        return cap_slots(flock.centre, flock.forward, flock.radius, size, flock.span)

    def cages(self, points: np.ndarray, robots: np.ndarray) -> np.ndarray:
        return inside_net(points, robots)

    def turn(self, flock: Formation, velocity: np.ndarray, max_angle: float) -> float:
        """Turn the 3D heading; `heading` keeps its yaw (for logs and cameras)."""
        bx, by, bz = flock.forward.tolist()
        flock.forward = turn_toward(flock.forward, velocity, max_angle)
        fx, fy, fz = flock.forward.tolist()
        flock.heading = math.atan2(fy, fx)
        return math.acos(clamp(bx * fx + by * fy + bz * fz, -1.0, 1.0))

    def neighbour_gaps(self, xy: np.ndarray) -> np.ndarray:
        """A cap has no single neighbour order: each robot to its nearest fellow."""
        if len(xy) < 2:
            return np.zeros(0)
        gaps = np.empty(len(xy))
        _nearest_gaps(float_rows(xy), gaps)
        return gaps
