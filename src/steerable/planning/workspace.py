"""One thread's search arrays, kept between queries: every search of `steerable.planning` takes its arrays
here (the A* kernels of `steerable.planning.astar_kernels`, Dijkstra's `steerable.planning.dijkstra`, the
weighted searches of `steerable.planning.weighted`).

A thread's workspace is sized for the largest map it has searched (a map with more cells replaces it), and
makes each per-cell array on a search's first need. A search tells its own cells from older ones by their
stamps, taking a base above every stamp so far, so a query neither allocates nor clears, and writes only what
it reaches: first touches of fresh pages cost a fault each, about half a query's time on a 1491 x 656 map.

Memory per cell of its capacity, once used: an int32 stamp (8-move and weighted A*), int64 packed move counts
(8-move A*, Dijkstra), a float64 g and an int32 parent (weighted A*), an int32 (stamp, g) and int32 stack tops
up to twice the cells (4-move A*); and the open lists' rows, from 65,536 and doubled whenever a search runs out
(24 bytes a row with 8 moves, 8 with 4, 12 on the heap: about one a cell reached, up to twice what a search
needs).
"""

from __future__ import annotations

import threading

import numpy as np

from steerable.planning.astar_kernels import NODE_STAMP, RING


class Workspace:
    """One thread's search arrays for maps of up to ``capacity`` cells, kept between queries. The per-cell ones
    are made on a search's first need; the open lists' rows start small and double when a search runs out."""

    def __init__(self, capacity: int) -> None:
        self.capacity = capacity
        self._stamps: np.ndarray | None = None
        self._counts: np.ndarray | None = None
        self._g: np.ndarray | None = None
        self._parents: np.ndarray | None = None
        self._nodes: np.ndarray | None = None
        self._heads: np.ndarray | None = None
        rows = min(capacity + 16, 1 << 16)
        self.entries4 = np.empty((rows, 2), dtype=np.int32)
        self.entries8 = np.empty((rows, 3), dtype=np.int64)
        self.ring = np.empty(RING, dtype=np.int32)
        self.band_f = np.empty(1024, dtype=np.float64)
        self.band_top = np.empty(1024, dtype=np.int64)
        self.heap_f = np.empty(rows, dtype=np.float64)
        """The heap's f (`steerable.planning.heap`): Dijkstra's and the weighted searches'."""
        self.heap_cell = np.empty(rows, dtype=np.int32)
        self.next_base = 1
        self.next_base4 = 1

    @property
    def stamps(self) -> np.ndarray:
        """int32 stamps a cell, two values a search: the 8-move A*'s (apart from its counts: the one array every
        neighbour reads) and the weighted A*'s."""
        if self._stamps is None:
            self._stamps = np.zeros(self.capacity, dtype=np.int32)  # below every base
        return self._stamps

    @property
    def counts(self) -> np.ndarray:
        """Packed move counts, int64 a cell: the 8-move A*'s and Dijkstra's."""
        if self._counts is None:
            self._counts = np.zeros(self.capacity, dtype=np.int64)
        return self._counts

    @property
    def g(self) -> np.ndarray:
        """The weighted A*'s float64 cost a cell."""
        if self._g is None:
            self._g = np.empty(self.capacity, dtype=np.float64)
        return self._g

    @property
    def parents(self) -> np.ndarray:
        """The weighted A*'s int32 parent a cell."""
        if self._parents is None:
            self._parents = np.empty(self.capacity, dtype=np.int32)
        return self._parents

    @property
    def nodes(self) -> np.ndarray:
        """(stamp, g) int32 a cell: the 4-move search's."""
        if self._nodes is None:
            self._nodes = np.zeros((self.capacity, 2), dtype=np.int32)
        return self._nodes

    @property
    def heads(self) -> np.ndarray:
        """The 4-move search's stack tops, one per value of f: at most twice the cells."""
        if self._heads is None:
            self._heads = np.empty(2 * self.capacity + 4, dtype=np.int32)
        return self._heads

    def grow(self, moves: int) -> None:
        """Double the open list's rows of the A* with ``moves`` (it ran out of them); the other's stay."""
        if moves == 4:
            self.entries4 = np.empty((2 * len(self.entries4), 2), dtype=np.int32)
            return
        self.entries8 = np.empty((2 * len(self.entries8), 3), dtype=np.int64)
        self.band_f = np.empty(2 * len(self.band_f), dtype=np.float64)
        self.band_top = np.empty(2 * len(self.band_top), dtype=np.int64)

    def take_base(self) -> int:
        """A base for `stamps` above every stamp so far (a search takes two values)."""
        base, self.next_base = _int32_base(self.stamps, self.next_base)
        return base

    def take_base4(self) -> int:
        """The same for the 4-move search's stamps (`nodes`)."""
        base, self.next_base4 = _int32_base(self.nodes[:, NODE_STAMP], self.next_base4)
        return base


def _int32_base(stamps: np.ndarray, next_base: int) -> tuple[int, int]:
    """A search's base for int32 ``stamps`` that take two values a search, and the next search's: ``next_base``,
    or 1 with the stamps cleared where int32 would run out."""
    if next_base > 2**31 - 4:
        stamps[:] = 0
        next_base = 1
    return next_base, next_base + 2


_local = threading.local()


def thread_workspace(num_cells: int) -> Workspace:
    """This thread's workspace, replaced by a larger one when a map has more cells."""
    workspace: Workspace | None = getattr(_local, "workspace", None)
    if workspace is None or workspace.capacity < num_cells:
        workspace = Workspace(num_cells)
        _local.workspace = workspace
    return workspace
