"""How the families lay out their obstacles and clusters, on a Canvas; the walls of the
rooms and the corridor are in rooms."""

from __future__ import annotations

from collections.abc import Callable, Iterable

import numpy as np

from socs_mj.analysis.workspaces import shapes
from socs_mj.analysis.workspaces.canvas import SIDES, TRIES, Canvas, Piece, draw

Range = tuple[float, float]


def no_obstacles(canvas: Canvas) -> None:
    """The open families: nothing but the walls."""


def _convex(rng: np.random.Generator, size: float) -> tuple[np.ndarray, str]:
    outline = shapes.convex(rng, size)
    return outline, f"convex, {len(outline)} corners"


def _l_shape(arms: tuple[float, float], thickness: float) -> tuple[np.ndarray, str]:
    """An L centred on its bounding box's middle."""
    outline = shapes.l_shape(*arms, thickness) - np.array(arms) / 2
    return outline, f"L shape, arms {arms[0]:g} and {arms[1]:g} m"


def convex_scatter(count: Range, size: Range, gap: Range) -> Callable[[Canvas], None]:
    """Scattered convex obstacles, a count, a size range and one gap drawn per workspace."""

    def build(canvas: Canvas) -> None:
        rng = canvas.rng
        wanted = int(rng.integers(count[0], count[1] + 1))
        apart = draw(rng, *gap)

        canvas.scatter(lambda: _convex(rng, draw(rng, *size, step=0.05)), wanted, apart)

    return build


def pockets(canvas: Canvas, count: int) -> None:
    """U pockets, each remembered with its inside so a cluster can be put in it."""
    rng = canvas.rng

    def make():
        width, depth = draw(rng, 2.6, 4.0), draw(rng, 1.5, 3.0)  # the flock passes 2.1 m
        thickness = draw(rng, 0.3, 0.5, step=0.05)
        return shapes.u_pocket(width, depth, thickness), f"U pocket {width:g} m wide"

    for outline, centre, angle in canvas.scatter(make, count, 2.2):
        inside, room = shapes.pocket_inside(outline)
        canvas.pockets.append((shapes.placed(inside[None], centre, angle)[0], room))


def concave(canvas: Canvas) -> None:
    """U pockets that trap a potential field, and L shapes with a corner to get stuck in."""
    rng = canvas.rng
    pockets(canvas, int(rng.integers(2, 5)))

    def make():
        arms = draw(rng, 2.0, 4.0), draw(rng, 1.5, 3.0)
        return _l_shape(arms, draw(rng, 0.3, 0.5, step=0.05))

    canvas.scatter(make, int(rng.integers(1, 4)), 1.0)


def large(canvas: Canvas) -> None:
    """A big arena: a few U pockets among many convex obstacles."""
    pockets(canvas, int(canvas.rng.integers(0, 4)))
    convex_scatter((10, 30), (0.4, 1.5), (0.6, 1.5))(canvas)


def mixed_few(canvas: Canvas) -> None:
    """A few convex or L-shaped obstacles for clusters to lean against."""
    rng = canvas.rng

    def make():
        if rng.uniform() < 0.5:
            return _convex(rng, draw(rng, 0.6, 1.5, step=0.05))
        return _l_shape((draw(rng, 2.0, 3.5), draw(rng, 1.5, 3.0)), 0.4)

    canvas.scatter(make, int(rng.integers(0, 5)), 1.2)


def reef(canvas: Canvas) -> None:
    """Rocks rising from the seabed: convex prisms 30-80 % of the depth tall."""
    rng, depth = canvas.rng, canvas.size[2]
    convex_scatter((3, 8), (0.8, 2.0), (1.0, 2.0))(canvas)
    for k, piece in enumerate(canvas.pieces):
        height = draw(rng, 0.3 * depth, 0.8 * depth)
        canvas.pieces[k] = Piece(
            piece.polygon, f"rock, {len(piece.polygon)} corners", (0.0, height)
        )


# ------------------------------------------------------------------- clusters
Draws = Iterable[tuple[int, float]]  # (count, spread) of each cluster, drawn as placed


def free_sites(canvas: Canvas, draws: Draws) -> None:
    """Clusters anywhere in the open; pockets get one each first, when there are any."""
    for k, (count, spread) in enumerate(draws):
        if k < len(canvas.pockets):
            inside, room = canvas.pockets[k]
            spread = min(spread, round(room / 4, 2))
            if canvas.clear_point(inside, spread / 2, spread):
                canvas.add_site(inside, count, spread, "inside a U pocket")
                continue
        canvas.free_site(count, spread)


def wall_sites(canvas: Canvas, draws: Draws) -> None:
    """Clusters pressed against the walls, in the corners and against obstacles."""
    for count, spread in draws:
        for _ in range(TRIES):
            point, clearance, label = _against(canvas, draw(canvas.rng, 0.1, 0.4, step=0.05))
            if canvas.clear_point(point, clearance, spread):
                canvas.add_site(point, count, spread, label)
                break


def _against(canvas: Canvas, offset: float) -> tuple[np.ndarray, float, str]:
    """A point `offset` from a corner, a wall or an obstacle's face, and its clearance."""
    rng, (width, height) = canvas.rng, canvas.size[:2]
    kind = rng.uniform()
    if kind < 0.4:
        sx, sy = rng.integers(0, 2, 2)
        point = np.array(
            [offset if sx == 0 else width - offset, offset if sy == 0 else height - offset]
        )
        corner = ("south" if sy == 0 else "north") + ("-west" if sx == 0 else "-east")
        return point, 0.5, f"in the {corner} corner"
    if kind < 0.8 or not canvas.pieces:
        side = SIDES[int(rng.integers(0, 4))]
        t = rng.uniform(0.1, 0.9)
        point = {
            "south": (t * width, offset),
            "north": (t * width, height - offset),
            "west": (offset, t * height),
            "east": (width - offset, t * height),
        }[side]
        return np.array(point), 0.5, f"against the {side} wall"
    which = int(rng.integers(0, len(canvas.pieces)))
    piece = canvas.pieces[which]
    k = int(rng.integers(0, len(piece.polygon)))
    a, b = piece.polygon[k], piece.polygon[(k + 1) % len(piece.polygon)]
    edge = b - a
    outward = np.array([edge[1], -edge[0]]) / np.linalg.norm(edge)
    point = a + rng.uniform(0.3, 0.7) * edge + offset * outward
    return point, 0.9 * offset, f"against obstacle {which + 1}"
