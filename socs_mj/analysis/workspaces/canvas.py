"""The workspace being drawn: arena, depot, goal, obstacles and cluster sites, with the
placement tests every family shares (inside the arena, clear of the depot and the goal,
apart from each other). All randomness comes from the one generator it holds."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from socs_mj.analysis.workspaces.shapes import DECIMALS, placed, rectangle
from socs_mj.config import Depot, depot_grid
from socs_mj.core import geometry

ROBOT_RADIUS = 0.15  # the default; the generator writes no robot sizes
WALL_GAP = 0.2  # between the depot and the arena wall behind it
DEPOT_CLEARANCE = 1.0  # obstacles keep this far from the depot's box
GOAL_CLEARANCE = 0.8  # and this far from the goal's disc
CLUSTER_CLEARANCE = 1.5  # cluster centres keep this far from the depot and the goal
EDGE_MARGIN = 0.4  # free-standing obstacles keep this far from the walls
TRIES = 60  # placement tries per obstacle or site
SIDES = ("south", "east", "north", "west")


class LayoutError(Exception):
    """This draw cannot be laid out; the generator draws again."""


def bounding_circle(polygon: np.ndarray) -> tuple[tuple[float, float], float]:
    """A circle round the polygon (centred on its vertices' mean): the quick distance test."""
    centre = polygon.mean(axis=0)
    return (float(centre[0]), float(centre[1])), float(
        np.sqrt(((polygon - centre) ** 2).sum(1)).max()
    )


def _apart(a: tuple, b: tuple, margin: float) -> bool:
    """Whether two bounding circles ((x, y), r) are at least `margin` apart."""
    (ax, ay), ra = a
    (bx, by), rb = b
    return math.hypot(ax - bx, ay - by) - ra - rb >= margin


@dataclass(frozen=True)
class Piece:
    """One obstacle, with the comment its [[obstacles]] entry gets."""

    polygon: np.ndarray
    label: str
    z: tuple[float, float] | None = None
    circle: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "circle", bounding_circle(self.polygon))

    def beyond(self, point, margin: float) -> bool:
        """Whether the point is at least `margin` from the polygon (in the plane)."""
        if _apart(self.circle, ((point[0], point[1]), 0.0), margin):
            return True
        return bool(geometry.signed_distance_to_polygon(point[:2], self.polygon) >= margin)

    def apart(self, polygon: np.ndarray, circle: tuple, margin: float) -> bool:
        """Whether another polygon (with its bounding circle) is at least `margin` away."""
        if _apart(self.circle, circle, margin):
            return True
        if geometry.polygons_overlap(self.polygon, polygon):
            return False
        gap = min(
            geometry.distance_to_polygon(self.polygon, polygon).min(),
            geometry.distance_to_polygon(polygon, self.polygon).min(),
        )
        return bool(gap >= margin)


@dataclass(frozen=True)
class Site:
    """One particle cluster, with the comment its entry gets."""

    centre: tuple[float, ...]
    count: int
    spread: float
    label: str


def draw(rng: np.random.Generator, low: float, high: float, step: float = 0.1) -> float:
    """A uniform draw in [low, high], rounded to `step` so the file reads cleanly."""
    return round(round(float(rng.uniform(low, high)) / step) * step, 6)


@dataclass
class Canvas:
    """One draw in progress: the families add pieces, pockets and cluster sites to it."""

    rng: np.random.Generator
    size: tuple[float, ...]
    robots: int
    depot: Depot
    goal_centre: tuple[float, ...]
    goal_radius: float
    pieces: list[Piece] = field(default_factory=list)
    sites: list[Site] = field(default_factory=list)
    pockets: list[tuple[np.ndarray, float]] = field(default_factory=list)  # inside, width

    @property
    def dims(self) -> int:
        return len(self.size)

    @cached_property
    def depot_box(self) -> Piece:
        c, s = self.depot.center, self.depot.size
        return Piece(placed(rectangle(s[0], s[1]), c[:2], 0.0), "depot")

    def clear_of_ends(self, polygon: np.ndarray, circle: tuple | None = None) -> bool:
        """Clear of the depot's box by DEPOT_CLEARANCE and the goal by GOAL_CLEARANCE."""
        circle = circle or bounding_circle(polygon)
        if not self.depot_box.apart(polygon, circle, DEPOT_CLEARANCE):
            return False
        margin = self.goal_radius + GOAL_CLEARANCE
        if _apart(circle, (self.goal_centre[:2], 0.0), margin):
            return True
        return bool(geometry.signed_distance_to_polygon(self.goal_centre[:2], polygon) >= margin)

    def fits(self, polygon: np.ndarray, gap: float) -> bool:
        """Inside the arena by EDGE_MARGIN, clear of the ends, `gap` from every piece."""
        width, height = self.size[:2]
        inside = (polygon >= EDGE_MARGIN).all() and (polygon[:, 0] <= width - EDGE_MARGIN).all()
        if not inside or (polygon[:, 1] > height - EDGE_MARGIN).any():
            return False
        circle = bounding_circle(polygon)
        if not self.clear_of_ends(polygon, circle):
            return False
        return all(p.apart(polygon, circle, gap) for p in self.pieces)

    def scatter(self, make: Callable[[], tuple[np.ndarray, str]], count: int, gap: float):
        """Up to `count` pieces from `make()` (outline, label) at random spots and angles.

        Returns each placed piece's outline, centre and angle, for shapes with an inside.
        """
        done: list[tuple[np.ndarray, np.ndarray, float]] = []
        for _ in range(count * TRIES):
            if len(done) == count:
                break
            outline, label = make()
            centre = self.rng.uniform(0, 1, 2) * np.asarray(self.size[:2])
            angle = float(self.rng.uniform(0, 2 * np.pi))
            polygon = placed(outline, centre, angle)
            if self.fits(polygon, gap):
                self.pieces.append(Piece(polygon, label))
                done.append((outline, centre, angle))
        return done

    def clear_point(self, point: np.ndarray, clearance: float, spread: float) -> bool:
        """A cluster centre `clearance` from obstacles (meeting its z), away from the rest."""
        if np.linalg.norm(point[:2] - np.asarray(self.goal_centre[:2])) < (
            self.goal_radius + CLUSTER_CLEARANCE + 2 * spread
        ):
            return False
        depot_gap = geometry.signed_distance_to_polygon(point[:2], self.depot_box.polygon)
        if depot_gap < CLUSTER_CLEARANCE + spread:
            return False
        for piece in self.pieces:
            below = piece.z is not None and piece.z[1] + clearance < point[2]
            if not below and not piece.beyond(point, clearance):
                return False
        return all(
            np.linalg.norm(point - np.asarray(s.centre)) >= spread + s.spread + 0.5
            for s in self.sites
        )

    def add_site(self, point: np.ndarray, count: int, spread: float, label: str) -> None:
        """A cluster at the point, written to the centimetre."""
        self.sites.append(
            Site(tuple(float(v) for v in np.round(point, DECIMALS)), count, spread, label)
        )

    def free_site(self, count: int, spread: float, label: str = "in the open") -> None:
        """A cluster in open water or floor, `spread` + 0.3 m from walls and obstacles, if
        one of TRIES draws finds room for it."""
        clearance = spread + 0.3
        lo = np.full(self.dims, clearance)
        hi = np.asarray(self.size) - clearance
        if self.dims == 3:
            lo[2], hi[2] = 1.0, self.size[2] - 1.0
        for _ in range(TRIES):
            point = np.round(self.rng.uniform(lo, hi), DECIMALS)
            if self.clear_point(point, clearance, spread):
                self.add_site(point, count, spread, label)
                return


def depot_size(rng: np.random.Generator, robots: int) -> tuple[float, float]:
    """A box (along the wall, across it) of 2-3 x 1.5-2 m, longer if the robots need it."""
    along, across = draw(rng, 2.0, 3.0), draw(rng, 1.5, 2.0)
    while len(depot_grid(Depot((0.0, 0.0), (along, across)), ROBOT_RADIUS)) < robots:
        along = round(along + 0.5, 6)
    return along, across


def depot_on_side(size, side: str, along: float, across: float, t: float) -> tuple:
    """Centre and xy size of a depot against `side`, a share `t` of the way along it."""
    width, height = size[:2]
    if side in ("south", "north"):
        x = along / 2 + WALL_GAP + t * (width - along - 2 * WALL_GAP)
        y = across / 2 + WALL_GAP if side == "south" else height - across / 2 - WALL_GAP
        return (round(x, DECIMALS), round(y, DECIMALS)), (along, across)
    y = along / 2 + WALL_GAP + t * (height - along - 2 * WALL_GAP)
    x = across / 2 + WALL_GAP if side == "west" else width - across / 2 - WALL_GAP
    return (round(x, DECIMALS), round(y, DECIMALS)), (across, along)
