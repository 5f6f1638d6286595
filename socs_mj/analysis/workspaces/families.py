"""The workspace families and the ranges each draws from (all 2D unless named).

Arena sides (m), robots, clusters x particles per cluster, spread (m), obstacles:

- open: 12-24 x 12-24; 6-14 robots; 2-7 x 6-16, 0.4-1.0; no obstacles.
- clutter: 14-24 x 14-24; 8-14 robots; 3-7 x 6-14, 0.4-0.8; 12-30 convex obstacles
  (3-7 corners, circumradius 0.3-0.9 m), 0.4-1.2 m apart (one gap per workspace).
- concave: 16-24 x 16-24; 8-14 robots; 3-6 x 6-14, 0.4-0.7; 2-4 U pockets (2.6-4 m wide,
  1.5-3 m deep, walls 0.3-0.5 m) with a cluster inside each, 1-3 L shapes (arms 1.5-4 m).
- rooms: 16-24 x 14-22; 8-14 robots; 3-7 x 6-14, 0.4-0.8; 1-2 walls across and 0-1
  along, 0.2-0.3 m thick, a door 2.2-3.2 m wide in every stretch between crossings, one of
  them 2.2-2.6 m (narrower than the flock's circle; it passes 2.1 m deformed).
- corridor: 24-36 x 6-10; 8-14 robots; 3-6 x 6-14, 0.4-0.7; 2-5 baffles from alternate
  long walls leaving 1.5-3.5 m; depot at the west end, goal (radius 1-1.8 m) at the east.
- walls: 14-24 x 14-24; 8-14 robots; 3-7 x 6-14, 0.4-0.9; 0-4 convex (0.6-1.5 m) or L
  obstacles; cluster centres 0.1-0.4 m off a wall, in a corner or against an obstacle.
- static: 12-24 x 12-24; 6-14 robots; 2-7 x 6-16, 0.3-1.0; 0-8 convex (0.4-1.2 m);
  particles do not move (`motion = "static"`).
- large: 30-40 x 30-40; 16-30 robots; 6-12 x 8-16, 0.5-1.2; 10-30 convex (0.4-1.5 m)
  and 0-3 U pockets.
- reef_3d: 16-28 x 12-20 x 6-10; 10-20 robots; 3-6 x 10-25, 0.5-0.9; 3-8 rocks, convex
  prisms (0.8-2 m) rising from the seabed through 30-80 % of the depth.
- open_3d: 14-24 x 10-18 x 5-10; 10-20 robots; 2-5 x 10-25, 0.5-0.9; no rocks.

Every family: a depot of 2-3 x 1.5-2 m (longer if the robots need it) against a random
wall (or at the west end), the goal a disc of radius 1.2-2 m (a ball of 1.5-2.5 m at the
surface in 3D) at least 55 % of the arena's diagonal from the depot; obstacles keep 1 m
from the depot and 0.8 m from the goal; the depot sits 0.2-1.2 m below the surface in 3D.
T_max = 4 crossings of the arena's diagonal at the default cruise speed (0.25 m/s), times
the family's detour (rooms 1.3, corridor 1.5, concave 1.2, otherwise 1), rounded up to 10 s.
A draw whose robots cannot cage all its particles together (C(N) below the particle
count) is drawn again, so the ranges above are those of the draws, not of every file.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from socs_mj.analysis.workspaces import layouts
from socs_mj.analysis.workspaces.canvas import Canvas
from socs_mj.analysis.workspaces.layouts import Draws, Range, convex_scatter
from socs_mj.analysis.workspaces.rooms import baffles, rooms


def _span(values) -> str:
    return "-".join(f"{v:g}" for v in values)


@dataclass(frozen=True)
class Family:
    """One family: the ranges it draws from and how it lays out obstacles and clusters."""

    name: str
    summary: str
    width: Range
    height: Range
    robots: tuple[int, int]
    clusters: tuple[int, int]
    particles: tuple[int, int]  # per cluster
    spread: Range
    obstacles: Callable[[Canvas], None] = layouts.no_obstacles
    sites: Callable[[Canvas, Draws], None] = layouts.free_sites
    depth: Range | None = None
    goal_radius: Range = (1.2, 2.0)
    detour: float = 1.0  # T_max allows for the way round walls
    motion: str = "pso"
    ends: bool = False  # depot at the west end, goal at the east end

    @property
    def dims(self) -> int:
        return 2 if self.depth is None else 3

    def ranges(self) -> str:
        """The ranges in one line, for `socs generate --list`."""
        sides = [self.width, self.height] + ([self.depth] if self.depth else [])
        return (
            f"arena {' x '.join(map(_span, sides))} m, {_span(self.robots)} robots, "
            f"{_span(self.clusters)} clusters of {_span(self.particles)} "
            f"(spread {_span(self.spread)} m)"
        )


_SUMMARIES = {
    "open": "an empty arena",
    "clutter": "many small convex obstacles",
    "concave": "U and L pockets that trap a potential field",
    "rooms": "rooms joined by doors, some narrower than the flock",
    "corridor": "a long corridor of baffles, depot and goal at its ends",
    "walls": "clusters pressed against walls, in corners and against obstacles",
    "static": "particles that do not move, among a few obstacles",
    "large": "arenas up to 40 m with up to 30 robots",
    "reef_3d": "3D: rocks rising from the seabed",
    "open_3d": "3D: open water",
}
# width, height, robots, clusters, particles per cluster, spread
_RANGES = {
    "open": ((12, 24), (12, 24), (6, 14), (2, 7), (6, 16), (0.4, 1.0)),
    "clutter": ((14, 24), (14, 24), (8, 14), (3, 7), (6, 14), (0.4, 0.8)),
    "concave": ((16, 24), (16, 24), (8, 14), (3, 6), (6, 14), (0.4, 0.7)),
    "rooms": ((16, 24), (14, 22), (8, 14), (3, 7), (6, 14), (0.4, 0.8)),
    "corridor": ((24, 36), (6, 10), (8, 14), (3, 6), (6, 14), (0.4, 0.7)),
    "walls": ((14, 24), (14, 24), (8, 14), (3, 7), (6, 14), (0.4, 0.9)),
    "static": ((12, 24), (12, 24), (6, 14), (2, 7), (6, 16), (0.3, 1.0)),
    "large": ((30, 40), (30, 40), (16, 30), (6, 12), (8, 16), (0.5, 1.2)),
    "reef_3d": ((16, 28), (12, 20), (10, 20), (3, 6), (10, 25), (0.5, 0.9)),
    "open_3d": ((14, 24), (10, 18), (10, 20), (2, 5), (10, 25), (0.5, 0.9)),
}
_LAYOUTS = {
    "clutter": {"obstacles": convex_scatter((12, 30), (0.3, 0.9), (0.4, 1.2))},
    "concave": {"obstacles": layouts.concave, "detour": 1.2},
    "rooms": {"obstacles": rooms, "detour": 1.3},
    "corridor": {"obstacles": baffles, "goal_radius": (1.0, 1.8), "detour": 1.5, "ends": True},
    "walls": {"obstacles": layouts.mixed_few, "sites": layouts.wall_sites},
    "static": {"obstacles": convex_scatter((0, 8), (0.4, 1.2), (1.0, 2.0)), "motion": "static"},
    "large": {"obstacles": layouts.large},
    "reef_3d": {"obstacles": layouts.reef, "depth": (6, 10), "goal_radius": (1.5, 2.5)},
    "open_3d": {"depth": (5, 10), "goal_radius": (1.5, 2.5)},
}
FAMILIES: dict[str, Family] = {
    name: Family(name, _SUMMARIES[name], *ranges, **_LAYOUTS.get(name, {}))
    for name, ranges in _RANGES.items()
}
