"""Polygon utilities against hand-computed values and randomized star-shaped polygons."""

from __future__ import annotations

import math

import numpy as np
import pytest

from socs_mj.core import geometry as g

SQUARE = [(0, 0), (1, 0), (1, 1), (0, 1)]
L_SHAPE = [(6, 14), (9, 14), (9, 15), (7, 15), (7, 16.5), (6, 16.5)]
BOW_TIE = [(0, 0), (1, 1), (1, 0), (0, 1)]
COMB = [
    (0, 0),
    (5, 0),
    (5, 3),
    (4, 3),
    (4, 1),
    (3, 1),
    (3, 3),
    (2, 3),
    (2, 1),
    (1, 1),
    (1, 3),
    (0, 3),
]


def star(points: int = 5, outer: float = 2.0, inner: float = 0.8) -> np.ndarray:
    """A regular star: concave, with `points` reflex corners."""
    angles = np.arange(2 * points) * math.pi / points
    radii = np.where(np.arange(2 * points) % 2 == 0, outer, inner)
    return np.column_stack([radii * np.cos(angles), radii * np.sin(angles)])


def test_signed_area_sign_follows_orientation():
    assert g.signed_area(SQUARE) == pytest.approx(1.0)
    assert g.signed_area(SQUARE[::-1]) == pytest.approx(-1.0)
    assert g.signed_area(L_SHAPE) == pytest.approx(4.5)


def test_ensure_ccw_reverses_only_clockwise():
    ccw = g.ensure_ccw(SQUARE[::-1])
    assert ccw.shape == (4, 2) and ccw.dtype == float
    assert g.signed_area(ccw) > 0
    np.testing.assert_array_equal(g.ensure_ccw(L_SHAPE), np.array(L_SHAPE, dtype=float))


def test_polygon_bounds():
    assert g.polygon_bounds(L_SHAPE) == (6.0, 14.0, 9.0, 16.5)


@pytest.mark.parametrize(
    ("poly", "simple"),
    [
        (SQUARE, True),
        (L_SHAPE, True),
        (COMB, True),
        (star(), True),
        (BOW_TIE, False),
        ([(0, 0), (1, 0)], False),
        ([(0, 0), (1, 0), (2, 0)], False),  # zero area
        ([(0, 0), (1, 0), (1, 1), (1, 1), (0, 1)], False),  # repeated vertex
        ([(0, 0), (2, 0), (2, 1), (2, 3), (2, 2), (0, 2)], False),  # spike folds back on itself
        ([(0, 0), (2, 0), (2, 2), (1, 0), (0, 2)], False),  # vertex touching an edge
        ([], False),
    ],
)
def test_is_simple(poly, simple):
    assert g.is_simple(poly) is simple


@pytest.mark.parametrize(
    ("poly", "convex"),
    [
        (SQUARE, True),
        (SQUARE[::-1], True),
        ([(0, 0), (1, 0), (2, 0), (2, 1)], True),  # straight corner
        ([(12, 9), (15, 8), (13.5, 12)], True),
        (L_SHAPE, False),
        (star(), False),
        (BOW_TIE, False),
    ],
)
def test_is_convex(poly, convex):
    assert g.is_convex(poly) is convex


def test_segments_intersect():
    assert g.segments_intersect((0, 0), (2, 2), (0, 2), (2, 0))  # crossing
    assert g.segments_intersect((0, 0), (1, 0), (1, 0), (1, 1))  # shared endpoint
    assert g.segments_intersect((0, 0), (2, 0), (1, 0), (3, 0))  # collinear overlap
    assert g.segments_intersect((0, 0), (2, 0), (1, 0), (1, 1))  # T junction
    assert not g.segments_intersect((0, 0), (1, 0), (2, 0), (3, 0))  # collinear apart
    assert not g.segments_intersect((0, 0), (1, 0), (0, 1), (1, 1))  # parallel


def test_point_in_polygon_l_shape_and_its_notch():
    points = np.array(
        [(6.5, 14.5), (8.5, 14.5), (6.5, 16.0), (8.0, 16.0), (5.0, 15.0), (10.0, 14.5), (8.0, 15.5)]
    )
    expected = [True, True, True, False, False, False, False]
    np.testing.assert_array_equal(g.point_in_polygon(points, L_SHAPE), expected)


def test_point_in_polygon_shapes():
    single = g.point_in_polygon((0.5, 0.5), SQUARE)
    assert single.shape == () and bool(single)
    grid = np.zeros((3, 4, 2)) + 0.5
    assert g.point_in_polygon(grid, SQUARE).shape == (3, 4)


def test_distances_against_hand_values():
    points = np.array([(2.0, 0.5), (0.5, 0.5), (2.0, 2.0), (0.5, -3.0), (0.25, 0.5)])
    expected = [1.0, 0.5, math.sqrt(2), 3.0, 0.25]
    np.testing.assert_allclose(g.distance_to_polygon(points, SQUARE), expected)
    signed = g.signed_distance_to_polygon(points, SQUARE)
    np.testing.assert_allclose(signed, [1.0, -0.5, math.sqrt(2), 3.0, -0.25])
    # In the notch, the nearest boundary is 1 m away; beyond it, the corner (9, 15) is nearest.
    assert float(g.distance_to_polygon((8.0, 16.0), L_SHAPE)) == pytest.approx(1.0)
    assert float(g.distance_to_polygon((9.5, 16.0), L_SHAPE)) == pytest.approx(math.sqrt(1.25))
    assert float(g.signed_distance_to_polygon((6.5, 16.0), L_SHAPE)) == pytest.approx(-0.5)


def test_polygons_overlap():
    assert g.polygons_overlap(SQUARE, [(0.5, 0.5), (2, 0.5), (2, 2)])  # edges cross
    assert g.polygons_overlap(SQUARE, [(-1, -1), (3, -1), (3, 3), (-1, 3)])  # contains
    assert g.polygons_overlap(SQUARE, [(1, 0), (2, 0), (2, 1)])  # touching edge
    assert not g.polygons_overlap(SQUARE, [(2, 0), (3, 0), (3, 1)])
    assert not g.polygons_overlap(L_SHAPE, [(7.5, 15.5), (8.5, 15.5), (8.5, 16), (7.5, 16)])


def assert_valid_decomposition(poly, pieces):
    """Pieces are convex, CCW, inside the polygon, and their areas add up to its area."""
    area = abs(g.signed_area(poly))
    assert sum(g.signed_area(p) for p in pieces) == pytest.approx(area, rel=1e-9)
    for piece in pieces:
        assert g.is_convex(piece) and g.signed_area(piece) > 0
        assert (g.signed_distance_to_polygon(piece, poly) <= 1e-9).all()
        assert g.point_in_polygon(piece.mean(axis=0), poly)


def test_convex_polygon_is_its_own_decomposition():
    pieces = g.convex_decomposition(SQUARE[::-1])
    assert len(pieces) == 1
    np.testing.assert_array_equal(pieces[0], g.ensure_ccw(SQUARE[::-1]))


def test_l_shape_splits_into_two_pieces():
    pieces = g.convex_decomposition(L_SHAPE)
    assert len(pieces) == 2
    assert_valid_decomposition(L_SHAPE, pieces)


@pytest.mark.parametrize(("poly", "reflex"), [(COMB, 4), (star(), 5), (star(7, 3, 2), 7)])
def test_concave_decompositions(poly, reflex):
    pieces = g.convex_decomposition(poly)
    assert 2 <= len(pieces) <= 2 * reflex + 1
    assert_valid_decomposition(poly, pieces)


def test_decomposition_refuses_non_simple_polygons():
    with pytest.raises(ValueError, match="simple"):
        g.convex_decomposition(BOW_TIE)


def random_star_polygon(rng: np.random.Generator) -> np.ndarray:
    """A random polygon that is star-shaped around a random centre, so it is simple."""
    n = int(rng.integers(4, 30))
    angles = np.sort(rng.uniform(0, 2 * math.pi, n))
    radii = rng.uniform(0.3, 2.0, n)
    center = rng.uniform(-5, 5, 2)
    return center + np.column_stack([radii * np.cos(angles), radii * np.sin(angles)])


def test_random_star_shaped_polygons():
    rng = np.random.default_rng(0)
    for _ in range(60):
        poly = random_star_polygon(rng)
        if rng.random() < 0.5:
            poly = poly[::-1]
        assert g.is_simple(poly)
        pieces = g.convex_decomposition(poly)
        into, out = poly - np.roll(poly, 1, axis=0), np.roll(poly, -1, axis=0) - poly
        turns = into[:, 0] * out[:, 1] - into[:, 1] * out[:, 0]
        reflex = int(np.count_nonzero(turns * np.sign(g.signed_area(poly)) < 0))
        assert len(pieces) <= 2 * reflex + 1
        assert_valid_decomposition(poly, pieces)
        # Two independent answers to "is this point inside?" must agree.
        points = rng.uniform(poly.min(axis=0) - 0.5, poly.max(axis=0) + 0.5, (300, 2))
        inside = g.point_in_polygon(points, poly)
        in_pieces = np.zeros(len(points), dtype=bool)
        for piece in pieces:
            in_pieces |= g.point_in_polygon(points, piece)
        np.testing.assert_array_equal(inside, in_pieces)
        signed = g.signed_distance_to_polygon(points, poly)
        np.testing.assert_array_equal(signed < 0, inside)
        np.testing.assert_allclose(np.abs(signed), g.distance_to_polygon(points, poly))
