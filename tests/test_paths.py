"""The planners' lazy wavefront (core.paths.Wavefront) returns scipy's dijkstra costs
bit for bit, however it is asked; on the planar lattice (LatticeWavefront) it weighs
the edges as it reaches them and runs as the search on all of them weighed would."""

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse import random as sparse_random
from scipy.sparse.csgraph import dijkstra

from socs_mj.control.navigation.lattice import step_lengths
from socs_mj.core.paths import LatticeWavefront, Wavefront, csr_edges


def _lattice_edges(shape, cell):
    """The 8-connected lattice's edges (both directions) with their lengths and the two
    cells each passes beside (an axial step's are its own ends)."""
    index = np.arange(shape[0] * shape[1]).reshape(shape)
    axial, diagonal = step_lengths(cell)
    rows, cols, lengths, side_a, side_b = [], [], [], [], []
    for dx, dy in ((1, 0), (0, 1), (1, 1), (1, -1)):
        a = index[max(0, -dx) : shape[0] - max(0, dx), max(0, -dy) : shape[1] - max(0, dy)]
        ax, ay = (axis.ravel() for axis in np.unravel_index(a.ravel(), shape))
        b = np.ravel_multi_index((ax + dx, ay + dy), shape)
        a = a.ravel()
        beside = (
            np.ravel_multi_index((ax + dx, ay), shape),
            np.ravel_multi_index((ax, ay + dy), shape),
        )
        rows += [a, b]
        cols += [b, a]
        lengths += [np.full(a.size, diagonal if dx and dy else axial)] * 2
        side_a += [beside[0]] * 2
        side_b += [beside[1]] * 2
    return tuple(np.concatenate(e) for e in (rows, cols, lengths, side_a, side_b))


def _csr(shape, rows, cols, weights):
    size = shape[0] * shape[1]
    graph = coo_matrix((weights, (rows, cols)), shape=(size, size)).tocsr()
    graph.sort_indices()
    return graph


def _grid_graph(shape, rng, closed_share):
    """An 8-connected grid with squeeze-like costs and some edges closed (inf)."""
    rows, cols, weights, _, _ = _lattice_edges(shape, 0.3)
    weights = weights * rng.uniform(1.0, 4.0, len(weights))
    weights[rng.random(len(weights)) < closed_share] = np.inf
    return _csr(shape, rows, cols, weights)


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


def _lattice(shape, rng, blocked_share):
    """Blocked cells, squeeze factors in [1, 4], and the CSR graph of the lattice's
    edges weighed all at once: closed beside or at a blocked cell, else their length
    times the costlier end's factor."""
    blocked = rng.random(shape) < blocked_share
    factor = np.where(rng.random(shape) < 0.3, rng.uniform(1.0, 4.0, shape), 1.0)
    rows, cols, lengths, side_a, side_b = _lattice_edges(shape, 0.3)
    flat, f = blocked.ravel(), factor.ravel()
    closed = flat[rows] | flat[cols] | flat[side_a] | flat[side_b]
    weights = np.where(closed, np.inf, lengths * np.maximum(f[rows], f[cols]))
    return blocked, factor, _csr(shape, rows, cols, weights)


@pytest.mark.parametrize("seed", range(6))
def test_a_lattice_search_is_the_search_on_its_edges_weighed_up_front(seed):
    """Step for step: the upper bounds of the cells not yet settled too, which the
    planner's descent reads, after every partial query; then scipy's costs."""
    rng = np.random.default_rng(20 + seed)
    shape = (17, 29)
    blocked, factor, graph = _lattice(shape, rng, blocked_share=0.1 * (seed % 3))
    source = int(rng.integers(graph.shape[0]))  # a blocked one reaches only itself
    lattice = LatticeWavefront(blocked, factor, step_lengths(0.3), source)
    weighed = _wavefront(graph, source)
    for query in [rng.choice(graph.shape[0], k, replace=False) for k in (1, 1, 3, 8, 20)]:
        assert np.array_equal(lattice.at(query), weighed.at(query))
        assert np.array_equal(lattice.cost, weighed.cost)
        assert np.array_equal(lattice._settled, weighed._settled)
    assert np.array_equal(lattice.full(), dijkstra(graph, indices=source))
