"""Shortest travel costs from one node of a sparse graph, settled only as far as asked:
the planners' wavefronts.

The planners ask for travel costs every supervisor tick, most often to a few nodes
near the source (the clusters around the flock, the flock's own cell on a wavefront
from its goal), and a full Dijkstra over a 3D voxel grid costs more than the physics
of the step. A Wavefront runs Dijkstra's search until the nodes asked for are
settled and keeps its heap, so a later query on the same wavefront resumes it.

Bit for bit the costs are scipy.sparse.csgraph.dijkstra's: with positive weights a
settled node's cost is the least of its neighbours' costs plus the edge, the same
float sums whatever order the nodes settle in. Nodes not yet settled hold an upper
bound (inf if not reached yet); the search settles nodes in order of cost, so every
node cheaper than a settled one is settled too, and a descent down the costs from a
settled node reads only exact values.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
from numba import njit

ARITY = 4  # children per node of the search's heap


class _Search(ABC):
    """A lazy Dijkstra search's state and queries; a subclass runs its steps on its
    graph."""

    def _begin(self, nodes: int, source) -> None:
        self.cost = np.full(nodes, np.inf)  # exact where settled, an upper bound elsewhere
        self._settled = np.zeros(nodes, dtype=np.bool_)
        self._heap = np.empty(nodes, dtype=np.int64)  # nodes reached, not settled
        self._keys = np.empty(nodes)  # their costs, in heap order: no lookup per comparison
        self._slot = np.full(nodes, -1, dtype=np.int64)  # each node's place in the heap
        self._size = _start(self.cost, self._heap, self._keys, self._slot, int(source))
        self.complete = False

    def at(self, nodes) -> np.ndarray:
        """Exact travel costs to `nodes` (flat indices; inf if cut off)."""
        nodes = np.asarray(nodes, dtype=np.int64).reshape(-1)
        if not self.complete and not self._settled[nodes].all():
            self._run(nodes)
        return self.cost[nodes]

    def full(self) -> np.ndarray:
        """Exact travel costs to every node."""
        if not self.complete:
            self._run(None)
        return self.cost

    def _run(self, nodes) -> None:
        wanted = np.zeros(len(self.cost), dtype=np.bool_)
        if nodes is not None:
            wanted[nodes] = True
        search = self.cost, self._settled, self._heap, self._keys, self._slot, self._size
        self._size = self._settle(*search, wanted, nodes is None)
        self.complete = self._size == 0

    @abstractmethod
    def _settle(self, *search) -> int:
        """Settle nodes as the search's kernel does (`_settle`'s arguments after the
        graph); returns the heap's new size."""


class Wavefront(_Search):
    """Dijkstra's search from `source` over a CSR graph (`indptr`, `indices`, edge
    `weights`; inf closes an edge), run lazily."""

    def __init__(self, indptr: np.ndarray, indices: np.ndarray, weights: np.ndarray, source):
        self._graph = (
            np.asarray(indptr, dtype=np.int64),
            np.asarray(indices, dtype=np.int64),
            np.asarray(weights, dtype=float),
        )
        self._begin(len(indptr) - 1, source)

    def settled_near(self, nodes) -> bool:
        """Whether any of `nodes` (flat indices) or their neighbours is settled. If none
        is, edges weighed again only there leave every settled cost and the heap as a
        search on the new weights would have them: no path into the settled nodes
        runs through them, since every such path leaves them first at a cost no
        settled node beats (see the module's note)."""
        return _settled_near(self._graph[0], self._graph[1], self._settled, nodes)

    def _settle(self, *search) -> int:
        return _settle(*self._graph, *search)


class LatticeWavefront(_Search):
    """A Wavefront on the planar 8-connected lattice of `blocked` cells
    (control.navigation.grid), each edge weighed only when the search reaches it:
    weighing all of them up front cost more than most searches, which settle a few
    dozen cells, and the map changes the weights on most supervisor ticks.

    An edge is open when its two cells are, and for a diagonal step the two cells it
    passes beside: a path cutting the corner between two blocked cells is one no
    straight line (the waypoint's line of sight) can follow, and a flock planned
    through it stands still. An open edge weighs its length (`lengths`: an axial
    step's and a diagonal one's) times the costlier end's `factor`. A cell's edges
    are relaxed in the order of their far cells' flat indices, a sorted CSR graph's,
    so the search is the Wavefront's on those weights step for step.
    """

    def __init__(self, blocked: np.ndarray, factor: np.ndarray, lengths: tuple, source):
        self._graph = (
            blocked.shape[1],
            *(float(length) for length in lengths),
            np.ascontiguousarray(blocked, dtype=np.bool_).ravel(),
            np.ascontiguousarray(factor, dtype=float).ravel(),
        )
        self._begin(blocked.size, source)

    def _settle(self, *search) -> int:
        return _settle_lattice(*self._graph, *search)


def csr_edges(graph) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A sorted CSR graph's `indptr` and `indices` as a Wavefront takes them, and each
    edge's tail node (the row it is stored in), for weighing the edges by their ends."""
    indptr, indices = (np.asarray(a, dtype=np.int64) for a in (graph.indptr, graph.indices))
    return indptr, indices, np.repeat(np.arange(len(indptr) - 1), np.diff(indptr))


def warm_up() -> None:
    """Compile the search, or load it from numba's cache, before an episode's first plan."""
    front = Wavefront(np.zeros(2, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros(0), 0)
    front.full()
    front.settled_near(np.zeros(1, dtype=np.int64))
    LatticeWavefront(np.zeros((1, 1), dtype=bool), np.ones((1, 1)), (1.0, 1.0), 0).full()


@njit(cache=True)
def _settled_near(indptr, indices, settled, nodes):
    for node in nodes:
        if settled[node]:
            return True
        for edge in range(indptr[node], indptr[node + 1]):
            if settled[indices[edge]]:
                return True
    return False


@njit(cache=True)
def _start(cost, heap, keys, slot, source):
    cost[source] = 0.0
    heap[0], keys[0], slot[source] = source, 0.0, 0
    return 1


@njit(cache=True)
def _settle(indptr, indices, weights, cost, settled, heap, keys, slot, size, wanted, everything):
    """Settle nodes until every `wanted` one is (or all, with `everything`); returns
    the heap's new size."""
    remaining = _unsettled(wanted, settled)
    while size and (everything or remaining):
        node = heap[0]
        size -= 1
        slot[node] = -1
        if size:
            _sift_down(heap, keys, slot, size, heap[size], keys[size])
        settled[node] = True
        if wanted[node]:
            remaining -= 1
        here = cost[node]
        for edge in range(indptr[node], indptr[node + 1]):
            other = indices[edge]
            there = here + weights[edge]
            if there < cost[other]:
                cost[other] = there
                place = slot[other]
                if place < 0:
                    place, size = size, size + 1
                _sift_up(heap, keys, slot, place, other, there)
    return size


@njit(cache=True)
def _settle_lattice(
    columns, axial, diagonal, blocked, factor, cost, settled, heap, keys, slot, size, wanted,
    everything,
):  # fmt: skip
    """_settle on the lattice's edges, weighed as they are reached (LatticeWavefront).
    The heap's steps are written out as in _settle: compiled helpers for them ran the
    search slower, ten times called once per edge, and a third slower even for the pop
    alone, inlined, once per node."""
    rows = len(cost) // columns
    remaining = _unsettled(wanted, settled)
    while size and (everything or remaining):
        node = heap[0]
        size -= 1
        slot[node] = -1
        if size:
            _sift_down(heap, keys, slot, size, heap[size], keys[size])
        settled[node] = True
        if wanted[node]:
            remaining -= 1
        if blocked[node]:
            continue  # a blocked source: all its edges are closed
        here, x, y = cost[node], node // columns, node % columns
        for i in range(max(x - 1, 0), min(x + 2, rows)):
            for j in range(max(y - 1, 0), min(y + 2, columns)):
                other = i * columns + j
                if other == node or blocked[other]:
                    continue
                length = axial
                if i != x and j != y:
                    if blocked[i * columns + y] or blocked[x * columns + j]:
                        continue
                    length = diagonal
                there = here + length * max(factor[node], factor[other])
                if there < cost[other]:
                    cost[other] = there
                    place = slot[other]
                    if place < 0:
                        place, size = size, size + 1
                    _sift_up(heap, keys, slot, place, other, there)
    return size


@njit(cache=True)
def _unsettled(wanted, settled):
    count = 0
    for node in range(len(wanted)):
        if wanted[node] and not settled[node]:
            count += 1
    return count


@njit(cache=True)
def _sift_up(heap, keys, slot, place, node, key):
    """Put `node` of cost `key` at `place` or above, where its parent costs no more.
    The heap is 4-ary: half the levels of a binary one to sift through, for a few
    more comparisons per level (the 3D voxels' searches ran ~15% faster)."""
    while place:
        parent = (place - 1) // ARITY
        if keys[parent] <= key:
            break
        heap[place], keys[place] = heap[parent], keys[parent]
        slot[heap[place]] = place
        place = parent
    heap[place], keys[place], slot[node] = node, key, place


@njit(cache=True)
def _sift_down(heap, keys, slot, size, node, key):
    """Put `node` of cost `key` at the root or below, where its children cost no less."""
    place = 0
    while True:
        first = ARITY * place + 1
        if first >= size:
            break
        child, least = first, keys[first]
        for other in range(first + 1, min(first + ARITY, size)):
            if keys[other] < least:
                child, least = other, keys[other]
        if least >= key:
            break
        heap[place], keys[place] = heap[child], least
        slot[heap[place]] = place
        place = child
    heap[place], keys[place], slot[node] = node, key, place
