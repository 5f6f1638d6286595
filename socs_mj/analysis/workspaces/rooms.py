"""The families built of walls: rooms joined by doors, and a corridor of baffles.

Walls run from arena wall to arena wall (or to a crossing wall), so they skip the
free-standing obstacles' margin and spacing; they only keep clear of the depot and goal.
"""

from __future__ import annotations

import numpy as np

from socs_mj.analysis.workspaces.canvas import (
    DEPOT_CLEARANCE,
    GOAL_CLEARANCE,
    TRIES,
    Canvas,
    LayoutError,
    Piece,
    draw,
)

DOOR = (2.2, 3.2)  # door widths, m: the flock passes 2.1 m deformed (planning.narrowest_way)
NARROW_DOOR = (2.2, 2.6)  # at least one door per workspace: narrower than the flock's circle
DOOR_MARGIN = 0.5  # a door keeps this far from the ends of its stretch


def _box(x0: float, y0: float, x1: float, y1: float, vertical: bool) -> np.ndarray:
    """An axis-aligned wall piece; (x, y) swapped for a wall along y."""
    corners = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
    return np.round(corners[:, ::-1] if vertical else corners, 2)


def _stretches(cuts: list[float], length: float, thickness: float) -> list[tuple[float, float]]:
    """The stretches of a wall between the crossing walls at `cuts`."""
    ends = [0.0] + [c for cut in cuts for c in (cut - thickness / 2, cut + thickness / 2)]
    ends.append(length)
    return list(zip(ends[::2], ends[1::2], strict=True))


def _wall(rng, at: float, stretches, doors, thickness: float, vertical: bool) -> list:
    """The pieces of one wall at `at`, with a door of the given width in every stretch."""
    pieces = []
    for (a, b), width in zip(stretches, doors, strict=True):
        width = min(width, b - a - 2 * DOOR_MARGIN)
        lo = round(float(rng.uniform(a + DOOR_MARGIN, b - DOOR_MARGIN - width)), 2)
        hi = round(lo + width, 2)
        for start, stop in ((a, lo), (hi, b)):
            piece = _box(start, at - thickness / 2, stop, at + thickness / 2, vertical)
            axis = "x" if vertical else "y"
            pieces.append(Piece(piece, f"wall at {axis} = {at:g}, by a {width:.2f} m door"))
    return pieces


def _positions(rng, count: int, length: float) -> list[float]:
    """Wall positions spread across `length`, none near another or the arena's walls."""
    share = (np.arange(count) + rng.uniform(0.3, 0.7, count)) / count
    return [round(float(0.15 * length + 0.7 * length * s), 1) for s in share]


def _room_walls(canvas: Canvas, thickness: float) -> list[Piece]:
    """One draw of walls across (1-2) and along (0-1) the arena, each stretch with a door."""
    rng, (width, height) = canvas.rng, canvas.size[:2]
    xs = _positions(rng, int(rng.integers(1, 3)), width)
    ys = _positions(rng, int(rng.integers(0, 2)), height)
    stretches = [(x, _stretches(ys, height, thickness), True) for x in xs]
    stretches += [(y, _stretches(xs, width, thickness), False) for y in ys]
    doors = [[draw(rng, *DOOR) for _ in s] for _, s, _ in stretches]
    wall = int(rng.integers(0, len(doors)))
    stretch = int(rng.integers(0, len(doors[wall])))
    doors[wall][stretch] = draw(rng, *NARROW_DOOR, step=0.05)
    pieces = []
    for (at, spans, vertical), widths in zip(stretches, doors, strict=True):
        pieces += _wall(rng, at, spans, widths, thickness, vertical)
    return pieces


def rooms(canvas: Canvas) -> None:
    """Rooms: walls with doors, redrawn until they keep clear of the depot and the goal."""
    thickness = draw(canvas.rng, 0.2, 0.3, step=0.05)
    for _ in range(TRIES):
        pieces = _room_walls(canvas, thickness)
        if all(canvas.clear_of_ends(p.polygon) for p in pieces):
            canvas.pieces.extend(pieces)
            return
    raise LayoutError("no walls clear of the depot and the goal")


def baffles(canvas: Canvas) -> None:
    """Baffles from alternate long walls between the depot (west) and the goal (east)."""
    rng, height = canvas.rng, canvas.size[1]
    lo = float(canvas.depot_box.polygon[:, 0].max()) + DEPOT_CLEARANCE + 0.5
    hi = canvas.goal_centre[0] - canvas.goal_radius - GOAL_CLEARANCE - 0.5
    count = min(int(rng.integers(2, 6)), int((hi - lo) / 1.5))
    thickness = draw(rng, 0.25, 0.4, step=0.05)
    from_south = bool(rng.integers(0, 2))
    for k in range(count):
        x = round(lo + (k + 0.5 + float(rng.uniform(-0.2, 0.2))) * (hi - lo) / count, 2)
        opening = draw(rng, 1.5, 3.5)
        y0, y1 = (0.0, height - opening) if from_south else (opening, height)
        piece = _box(y0, x - thickness / 2, y1, x + thickness / 2, True)
        if canvas.clear_of_ends(piece):
            side = "south" if from_south else "north"
            canvas.pieces.append(Piece(piece, f"baffle from the {side} wall, {opening:g} m open"))
        from_south = not from_south
