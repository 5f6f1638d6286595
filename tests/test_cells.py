"""Cell lists (socs_mj.core.cells): they find every point within reach, and no other,
and link the chains of points within reach into clusters."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from socs_mj.core.cells import linked_labels, nearest_distances, square_bound


def _brute_nearest(points, others, reach):
    if not len(others):
        return np.full(len(points), np.inf)
    dist = np.linalg.norm(points[:, None] - others[None], axis=2).min(axis=1)
    return np.where(dist < reach, dist, np.inf)


@pytest.mark.parametrize("dims", [2, 3])
def test_the_nearest_within_reach_is_the_nearest_of_all(dims):
    rng = np.random.default_rng(dims)
    points, others = rng.uniform(-3.0, 9.0, (400, dims)), rng.uniform(0.0, 6.0, (15, dims))
    got = nearest_distances(points, others, 2.0)
    want = _brute_nearest(points, others, 2.0)
    assert np.isfinite(want).any() and np.isinf(want).any()  # both kinds occur
    np.testing.assert_array_equal(np.isinf(got), np.isinf(want))
    np.testing.assert_allclose(got[np.isfinite(got)], want[np.isfinite(want)], rtol=1e-14)


def test_no_others_and_others_strewn_far_apart():
    points = np.array([[0.0, 0.0], [5.0, 5.0]])
    assert np.isinf(nearest_distances(points, np.zeros((0, 2)), 1.0)).all()
    far = np.array([[0.5, 0.0], [1e7, 1e7]])  # a grid of reach-wide cells would not fit
    np.testing.assert_array_equal(nearest_distances(points, far, 1.0), [0.5, np.inf])


@pytest.mark.parametrize("dims", [2, 3])
def test_linked_labels_are_the_connected_components_of_the_pairs_in_reach(dims):
    """The labels scipy's components of a k-d tree's pairs give, in the same order
    (by each group's lowest index), on clustered and scattered points."""
    rng = np.random.default_rng(dims)
    for _ in range(40):
        points = rng.random((int(rng.integers(1, 150)), dims)) * rng.uniform(1.0, 15.0)
        reach = rng.uniform(0.2, 2.0)
        pairs = cKDTree(points).query_pairs(reach, output_type="ndarray")
        n = len(points)
        graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
        expected = connected_components(graph, directed=False)[1]
        np.testing.assert_array_equal(linked_labels(points, reach), expected)


def test_chains_link_points_farther_apart_than_the_reach():
    points = np.array([[0.0, 0.0], [5.0, 5.0], [0.9, 0.0], [1.8, 0.0], [5.5, 5.0]])
    np.testing.assert_array_equal(linked_labels(points, 1.0), [0, 1, 0, 0, 1])


def test_a_square_is_below_the_bound_exactly_when_its_root_is_below_the_reach():
    rng = np.random.default_rng(3)
    for reach in [1.0, 0.1, 0.3, 2.0 / 3.0, 1e-7, 123.456, *rng.uniform(0.01, 5.0, 200)]:
        bound = square_bound(reach)
        below = np.nextafter(bound, 0.0)
        assert np.sqrt(bound) >= reach > np.sqrt(below)
        squares = reach * reach * rng.uniform(0.99, 1.01, 200)
        assert np.array_equal(squares < bound, np.sqrt(squares) < reach)
    assert square_bound(0.0) == 0.0 and square_bound(-1.0) == 0.0
