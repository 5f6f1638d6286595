"""2D polygon utilities for obstacles, the depot and the goal.

Polygons are sequences of (x, y) vertices, without a repeated closing vertex.
Functions that take points accept an array of shape (..., 2) and return one value
per point with shape (...): an (M, 2) array gives shape (M,), and a single point
(x, y) gives a 0-d array, which behaves like a scalar (``bool()``, ``float()``).
Orientation tests use a relative tolerance, so coordinates read from TOML files
that are collinear on paper are treated as collinear.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numba import njit

_EPS = 1e-12

Polygon = Sequence[Sequence[float]] | np.ndarray


def _vertices(poly: Polygon) -> np.ndarray:
    """(N, 2) float copy of a polygon, so callers may pass lists or tuples."""
    p = np.array(poly, dtype=float)
    if p.size == 0:
        p = p.reshape(0, 2)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"a polygon is an (N, 2) array of vertices, got shape {p.shape}")
    return p


def _points(points: Sequence[float] | np.ndarray) -> tuple[np.ndarray, tuple[int, ...]]:
    """Points flattened to (K, 2) plus the leading shape the results are reshaped to."""
    p = np.asarray(points, dtype=float)
    if p.shape[-1:] != (2,):
        raise ValueError(f"points must have shape (..., 2), got {p.shape}")
    return p.reshape(-1, 2), p.shape[:-1]


def _orient(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Sign (-1, 0, 1) of the turn o -> a -> b; near-collinear (relative to lengths) is 0."""
    u, v = a - o, b - o
    cross = u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]
    scale = np.linalg.norm(u, axis=-1) * np.linalg.norm(v, axis=-1)
    return np.where(np.abs(cross) <= _EPS * scale, 0, np.sign(cross)).astype(int)


def _within_box(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Whether p lies in the bounding box of segment a-b (used once p is known collinear)."""
    tol = _EPS * (1.0 + np.abs(a).max(axis=-1) + np.abs(b).max(axis=-1))
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    return np.all((p >= lo - tol[..., None]) & (p <= hi + tol[..., None]), axis=-1)


def _segment_hits(a0: np.ndarray, a1: np.ndarray, b0: np.ndarray, b1: np.ndarray) -> np.ndarray:
    """(n, m) matrix: closed segment a0[i]-a1[i] meets b0[j]-b1[j] (touching counts)."""
    a0, a1 = a0[:, None, :], a1[:, None, :]
    b0, b1 = b0[None, :, :], b1[None, :, :]
    o1, o2 = _orient(a0, a1, b0), _orient(a0, a1, b1)
    o3, o4 = _orient(b0, b1, a0), _orient(b0, b1, a1)
    hits = (o1 != o2) & (o3 != o4)
    hits |= (o1 == 0) & _within_box(b0, a0, a1)
    hits |= (o2 == 0) & _within_box(b1, a0, a1)
    hits |= (o3 == 0) & _within_box(a0, b0, b1)
    hits |= (o4 == 0) & _within_box(a1, b0, b1)
    return hits


def segments_intersect(p1: Sequence[float], p2: Sequence[float], q1, q2) -> bool:
    """Whether closed segments p1-p2 and q1-q2 share a point (touching and overlap count)."""
    a0, a1, b0, b1 = (np.asarray(x, dtype=float)[None] for x in (p1, p2, q1, q2))
    return bool(_segment_hits(a0, a1, b0, b1)[0, 0])


def signed_area(poly: Polygon) -> float:
    """Shoelace area: positive when the vertices run counter-clockwise."""
    p = _vertices(poly)
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def ensure_ccw(poly: Polygon) -> np.ndarray:
    """(N, 2) float array of the polygon, reversed if it runs clockwise."""
    p = _vertices(poly)
    return p[::-1].copy() if signed_area(p) < 0 else p


def polygon_bounds(poly: Polygon) -> tuple[float, float, float, float]:
    """Axis-aligned bounding box (xmin, ymin, xmax, ymax)."""
    p = _vertices(poly)
    (xmin, ymin), (xmax, ymax) = p.min(axis=0), p.max(axis=0)
    return float(xmin), float(ymin), float(xmax), float(ymax)


def _zero_area(p: np.ndarray) -> bool:
    """Area negligible against the square of the polygon's extent."""
    extent = float(np.ptp(p, axis=0).max())
    return abs(signed_area(p)) <= _EPS * max(extent, 1.0) ** 2


def is_simple(poly: Polygon) -> bool:
    """At least 3 distinct vertices, nonzero area, and edges meet only at shared corners."""
    p = _vertices(poly)
    n = len(p)
    if n < 3 or _zero_area(p) or len(np.unique(p, axis=0)) < n:
        return False
    prev, nxt = np.roll(p, 1, axis=0), np.roll(p, -1, axis=0)
    folds = (_orient(prev, p, nxt) == 0) & (np.einsum("ij,ij->i", prev - p, nxt - p) > 0)
    if folds.any():
        return False
    hits = _segment_hits(p, nxt, p, nxt)
    i, j = np.indices((n, n))
    adjacent = (i == j) | ((i - j) % n == 1) | ((j - i) % n == 1)
    return not hits[~adjacent].any()


def is_convex(poly: Polygon) -> bool:
    """Simple, and every corner turns the same way (straight corners allowed)."""
    p = _vertices(poly)
    if not is_simple(p):
        return False
    turns = _orient(np.roll(p, 1, axis=0), p, np.roll(p, -1, axis=0))
    return bool((turns >= 0).all() or (turns <= 0).all())


def point_in_polygon(points, poly: Polygon) -> np.ndarray:
    """Even-odd ray casting over points and edges; shape points.shape[:-1].

    Points exactly on the boundary may land on either side; use the distance
    functions when the boundary matters.
    """
    pts, shape = _points(points)
    inside = np.zeros(len(pts), dtype=bool)
    _even_odd(np.ascontiguousarray(pts), _vertices(poly), inside)
    return inside.reshape(shape)


@njit(cache=True)
def _even_odd(points, vertices, inside):
    """Flip `inside` (cleared) per edge each point's ray crosses. Compiled: the flock's
    cage and the particles' walls ask every control tick; it fills the caller's array,
    as returning one costs numba more than the test."""
    n = len(vertices)
    for p in range(len(points)):
        px, py = points[p, 0], points[p, 1]
        for i in range(n):
            ax, ay = vertices[i, 0], vertices[i, 1]
            bx, by = vertices[(i + 1) % n, 0], vertices[(i + 1) % n, 1]
            if (ay > py) != (by > py) and px < ax + (py - ay) * (bx - ax) / (by - ay):
                inside[p] = not inside[p]


def distance_to_polygon(points, poly: Polygon) -> np.ndarray:
    """Unsigned distance from each point to the polygon's boundary; shape points.shape[:-1]."""
    pts, shape = _points(points)
    a = _vertices(poly)
    edge = np.roll(a, -1, axis=0) - a
    rel = pts[:, None, :] - a[None, :, :]
    length2 = np.einsum("ij,ij->i", edge, edge)
    t = np.einsum("mij,ij->mi", rel, edge) / np.where(length2 > 0, length2, 1.0)
    closest = rel - np.clip(t, 0.0, 1.0)[..., None] * edge
    return np.linalg.norm(closest, axis=-1).min(axis=1).reshape(shape)


def signed_distance_to_polygon(points, poly: Polygon) -> np.ndarray:
    """Distance to the boundary, negative inside the polygon; shape points.shape[:-1]."""
    dist = distance_to_polygon(points, poly)
    return np.where(point_in_polygon(points, poly), -dist, dist)


def polygons_overlap(a: Polygon, b: Polygon) -> bool:
    """Whether two simple polygons share any point (touching counts)."""
    pa, pb = _vertices(a), _vertices(b)
    if _segment_hits(pa, np.roll(pa, -1, axis=0), pb, np.roll(pb, -1, axis=0)).any():
        return True
    return bool(point_in_polygon(pa[0], pb) or point_in_polygon(pb[0], pa))


def _drop_straight(p: np.ndarray) -> np.ndarray:
    """Remove 180-degree corners, which would give ear clipping zero-area triangles."""
    turns = _orient(np.roll(p, 1, axis=0), p, np.roll(p, -1, axis=0))
    return p[turns != 0]


def _in_triangle(q: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Points q (K, 2) in the closed CCW triangle abc."""
    return (_orient(a, b, q) >= 0) & (_orient(b, c, q) >= 0) & (_orient(c, a, q) >= 0)


def _ear_clip(p: np.ndarray) -> list[list[int]]:
    """Triangulate a simple CCW polygon without straight corners; triangles as index lists."""
    left = list(range(len(p)))
    triangles = []
    while len(left) > 3:
        for k, cur in enumerate(left):
            prev, nxt = left[k - 1], left[(k + 1) % len(left)]
            if _orient(p[prev], p[cur], p[nxt]) <= 0:
                continue
            others = [v for v in left if v not in (prev, cur, nxt)]
            if not _in_triangle(p[others], p[prev], p[cur], p[nxt]).any():
                triangles.append([prev, cur, nxt])
                left.pop(k)
                break
        else:
            raise ValueError("ear clipping found no ear; is the polygon simple?")
    triangles.append(left)
    return triangles


def _convex_cycle(p: np.ndarray, cycle: list[int]) -> bool:
    """Whether the CCW index cycle only turns left or goes straight."""
    q = p[cycle]
    return bool((_orient(np.roll(q, 1, axis=0), q, np.roll(q, -1, axis=0)) >= 0).all())


def _merge(a: list[int], b: list[int], i: int, j: int) -> list[int]:
    """Join CCW cycles a (holding edge i->j) and b (holding j->i) across that diagonal."""
    ka, kb = a.index(j), b.index(i)
    a_from_j = a[ka:] + a[:ka]
    b_from_i = b[kb:] + b[:kb]
    return a_from_j + b_from_i[1:-1]


def _merge_once(p: np.ndarray, pieces: list[list[int]]) -> bool:
    """Remove one diagonal whose two pieces stay convex when merged; False if none can go."""
    owner = {(c[k], c[(k + 1) % len(c)]): n for n, c in enumerate(pieces) for k in range(len(c))}
    for (i, j), a in owner.items():
        b = owner.get((j, i))
        if b is None or b == a:
            continue
        merged = _merge(pieces[a], pieces[b], i, j)
        if _convex_cycle(p, merged):
            pieces[a] = merged
            del pieces[b]
            return True
    return False


def convex_decomposition(poly: Polygon) -> list[np.ndarray]:
    """Split a simple polygon into convex CCW pieces (ear clipping, then Hertel-Mehlhorn).

    MuJoCo collides only convex geoms, so a non-convex obstacle becomes several
    prisms. Hertel-Mehlhorn gives at most 2r + 1 pieces for r reflex corners; a
    convex polygon comes back whole. Straight (180-degree) corners are dropped.
    """
    p = _vertices(poly)
    if not is_simple(p):
        raise ValueError("convex decomposition needs a simple polygon")
    p = _drop_straight(ensure_ccw(p))
    if is_convex(p):
        return [p]
    pieces = _ear_clip(p)
    while _merge_once(p, pieces):
        pass
    return [p[c] for c in pieces]


def distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(A, B) distances between the rows of a and b, through one matrix product.

    Broadcasting (A, B, 2) offsets is several times slower at a flock's sizes; the
    (A, B) steps run in place, and np.dot makes the same BLAS call as `@` with less
    overhead.
    """
    cross = np.dot(a, b.T)
    cross *= 2.0
    squared = np.add.outer(np.add.reduce(a * a, axis=1), np.add.reduce(b * b, axis=1))
    squared -= cross
    np.maximum(squared, 0.0, out=squared)
    return np.sqrt(squared, out=squared)
