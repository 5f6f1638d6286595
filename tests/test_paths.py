"""The planners' lazy wavefront (core.paths.Wavefront) returns scipy's dijkstra costs
bit for bit, however it is asked."""

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse import random as sparse_random
from scipy.sparse.csgraph import dijkstra

from socs_mj.control.navigation.lattice import grid_edges
from socs_mj.core.paths import Wavefront, csr_edges


def _grid_graph(shape, rng, closed_share):
    """An 8-connected grid with squeeze-like costs and some edges closed (inf)."""
    rows, cols, weights, _ = grid_edges(shape, 0.3)
    weights = weights * rng.uniform(1.0, 4.0, len(weights))
    weights[rng.random(len(weights)) < closed_share] = np.inf
    size = shape[0] * shape[1]
    graph = coo_matrix((weights, (rows, cols)), shape=(size, size)).tocsr()
    graph.sort_indices()
    return graph


def _wavefront(graph, source):
    return Wavefront(graph.indptr, graph.indices, graph.data, source)


@pytest.mark.parametrize("seed", range(6))
def test_grid_wavefront_is_scipys_bit_for_bit(seed):
    rng = np.random.default_rng(seed)
    graph = _grid_graph((23, 31), rng, closed_share=0.25 * (seed % 3))
    for source in rng.choice(graph.shape[0], 4, replace=False):
        expected = dijkstra(graph, indices=int(source))
        assert np.array_equal(_wavefront(graph, source).full(), expected)


@pytest.mark.parametrize("seed", range(4))
def test_queries_settle_only_as_far_as_needed_and_resume(seed):
    """Partial queries answer exactly, leave far nodes unsettled, and resume to the
    same full field; a descent from a settled node reads only exact costs."""
    rng = np.random.default_rng(10 + seed)
    graph = _grid_graph((40, 40), rng, closed_share=0.1)
    source = 820
    expected = dijkstra(graph, indices=source)
    front = _wavefront(graph, source)
    near = [source + 1, source + 40, source - 41]
    assert np.array_equal(front.at(near), expected[near])
    assert not front.complete
    assert np.count_nonzero(np.isfinite(front.cost) & (front.cost == expected)) < len(expected)
    exact = front.cost <= front.cost[near].max()
    assert np.array_equal(front.cost[exact], expected[exact])  # every cheaper node is settled
    assert np.all(front.cost >= expected)  # elsewhere an upper bound
    picks = rng.choice(len(expected), 30, replace=False)
    assert np.array_equal(front.at(picks), expected[picks])
    assert np.array_equal(front.full(), expected)
    assert front.complete


def test_random_sparse_graph_matches_scipy():
    graph = sparse_random(300, 300, density=0.006, format="csr", random_state=5)
    graph.data = graph.data + 0.01
    expected = dijkstra(graph, indices=7)
    assert np.isinf(expected).any() and np.isfinite(expected).sum() > 10
    cut_off = np.flatnonzero(np.isinf(expected))[:3]
    front = _wavefront(graph, 7)
    assert np.isinf(front.at(cut_off)).all()
    assert np.array_equal(front.full(), expected)


def test_a_lone_node_reaches_only_itself():
    graph = coo_matrix((np.array([1.0]), (np.array([1]), np.array([2]))), shape=(3, 3)).tocsr()
    assert np.array_equal(_wavefront(graph, 0).full(), [0.0, np.inf, np.inf])
    assert np.array_equal(_wavefront(graph, 1).at([2, 1]), [1.0, 0.0])


def test_csr_edges_name_each_stored_edge_by_its_ends():
    graph = _grid_graph((5, 7), np.random.default_rng(0), closed_share=0.0)
    indptr, indices, tails = csr_edges(graph)
    coo = graph.tocoo()
    assert indptr.dtype == indices.dtype == np.int64
    np.testing.assert_array_equal(tails, coo.row)
    np.testing.assert_array_equal(indices, coo.col)


@pytest.mark.parametrize("seed", range(4))
def test_a_search_kept_across_a_reweigh_clear_of_what_it_settled_gives_the_new_costs(seed):
    """The voxel planner raises, in place, the weights of the edges at voxels whose cost
    grew, and keeps a search that settled none of them or their neighbours
    (Wavefront.settled_near): resumed, it must give scipy's costs on the new weights."""
    rng = np.random.default_rng(seed)
    graph = _grid_graph((23, 31), rng, closed_share=0.1)
    source = int(rng.integers(graph.shape[0]))
    before = dijkstra(graph, indices=source)
    front = _wavefront(graph, source)
    front.at(np.argsort(before)[:60])  # a patch around the source settled
    clear = [n for n in rng.permutation(graph.shape[0]) if not front.settled_near(np.array([n]))]
    changed = np.array(clear[:8])
    assert len(changed) == 8 and front.settled_near(np.array([source]))
    _, heads, tails = csr_edges(graph)
    touching = np.isin(tails, changed) | np.isin(heads, changed)
    graph.data[touching] *= rng.uniform(1.5, 3.0, touching.sum())  # the array the search holds
    after = dijkstra(graph, indices=source)
    assert not np.array_equal(after, before)
    assert np.array_equal(front.full(), after)
