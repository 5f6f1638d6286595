"""Cell lists (socs_mj.core.cells): they find every point within reach, and no other."""

from __future__ import annotations

import numpy as np
import pytest

from socs_mj.core.cells import nearest_distances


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
