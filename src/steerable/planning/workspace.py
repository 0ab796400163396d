"""One thread's search arrays, kept between queries: the A* kernels' (`steerable.planning.astar_kernels`) and
Dijkstra's (`steerable.planning.dijkstra`).

A thread's workspace is sized for the largest map it has searched (a map with more cells replaces it), and
makes each per-cell array on a search's first need. A search tells its own cells from older ones by their
stamps, taking a base above every stamp so far, so a query neither allocates nor clears, and writes only what
it reaches: first touches of fresh pages cost a fault each, about half a query's time on a 1491 x 656 map.

Memory per cell of its capacity, once used: 12 bytes for 8-move A* (int32 stamp, int64 counts), 16 for 4-move
A* (int32 stamp and g, int32 stack tops up to twice the cells), 40 for Dijkstra (int64 stamp and counts, a
float64 heap of three columns); and the open lists' rows, from 65,536 and doubled whenever a search runs out
(24 bytes a row with 8 moves, 8 with 4: about one a cell reached, up to twice what a search needs).
"""

from __future__ import annotations

import threading

import numpy as np

from steerable.planning.astar_kernels import NODE_STAMP, RING
from steerable.planning.dijkstra import TABLE_STAMP


class Workspace:
    """One thread's search arrays for maps of up to ``capacity`` cells, kept between queries. The per-cell ones
    are made on a search's first need; the open lists' rows start small and double when a search runs out."""

    def __init__(self, capacity: int) -> None:
        self.capacity = capacity
        self._table: np.ndarray | None = None
        self._heap: np.ndarray | None = None
        self._nodes: np.ndarray | None = None
        self._stamps8: np.ndarray | None = None
        self._counts8: np.ndarray | None = None
        self._heads: np.ndarray | None = None
        rows = min(capacity + 16, 1 << 16)
        self.entries4 = np.empty((rows, 2), dtype=np.int32)
        self.entries8 = np.empty((rows, 3), dtype=np.int64)
        self.ring = np.empty(RING, dtype=np.int32)
        self.band_f = np.empty(1024, dtype=np.float64)
        self.band_top = np.empty(1024, dtype=np.int64)
        self.next_base = 1
        self.next_base4 = 1
        self.next_base8 = 1

    @property
    def table(self) -> np.ndarray:
        """(stamp, packed move counts) int64 a cell: Dijkstra's (a stamp also places its cell on the heap)."""
        if self._table is None:
            self._table = np.zeros((self.capacity, 2), dtype=np.int64)  # stamps start below every base
        return self._table

    @property
    def heap(self) -> np.ndarray:
        """Dijkstra's heap: (f, g, cell) float64, at most one entry a cell."""
        if self._heap is None:
            self._heap = np.empty((self.capacity, 3), dtype=np.float64)
        return self._heap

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

    @property
    def stamps8(self) -> np.ndarray:
        """The 8-move search's int32 stamps, apart from its counts: the one array every neighbour reads."""
        if self._stamps8 is None:
            self._stamps8 = np.zeros(self.capacity, dtype=np.int32)
        return self._stamps8

    @property
    def counts8(self) -> np.ndarray:
        """The 8-move search's packed move counts, int64 a cell."""
        if self._counts8 is None:
            self._counts8 = np.zeros(self.capacity, dtype=np.int64)
        return self._counts8

    def grow(self, moves: int) -> None:
        """Double the open list's rows of the search with ``moves`` (it ran out of them); the other's stay."""
        if moves == 4:
            self.entries4 = np.empty((2 * len(self.entries4), 2), dtype=np.int32)
            return
        self.entries8 = np.empty((2 * len(self.entries8), 3), dtype=np.int64)
        self.band_f = np.empty(2 * len(self.band_f), dtype=np.float64)
        self.band_top = np.empty(2 * len(self.band_top), dtype=np.int64)

    def take_base(self) -> int:
        """A stamp base above every stamp so far, for Dijkstra: it stamps its cells from its own base up."""
        if self.next_base > 2**62:
            self.table[:, TABLE_STAMP] = 0
            self.next_base = 1
        base = self.next_base
        self.next_base += self.capacity + 2
        return base

    def take_base4(self) -> int:
        """The same for the 4-move search, whose stamps are int32 and take two values a search."""
        base, self.next_base4 = _int32_base(self.nodes[:, NODE_STAMP], self.next_base4)
        return base

    def take_base8(self) -> int:
        """The same for the 8-move search's int32 stamps."""
        base, self.next_base8 = _int32_base(self.stamps8, self.next_base8)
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
