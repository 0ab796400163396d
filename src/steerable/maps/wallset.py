"""`WallSet`: a map's walls as a set of ``(x, y)`` positions, held as its boolean mask.

A `frozenset` of positions costs about 130 bytes a wall (the tuple, its two ints, the hash table's slot):
117 MB for the 881,493 walls of orz900d (1491 x 656). A `WallSet` answers the same questions (``pos in
walls``, ``len``, iteration, equality with any set of positions) from the mask alone, one byte a cell.
"""

from __future__ import annotations

from collections.abc import Iterator, Set
from functools import cached_property

import numpy as np

Pos = tuple[int, int]


class WallSet(Set[Pos]):
    """The positions ``(x, y)`` where ``mask[y, x]`` is True, for a read-only (height, width) bool mask."""

    def __init__(self, mask: np.ndarray) -> None:
        mask = np.array(mask, dtype=bool) if mask.dtype != bool or not mask.flags.c_contiguous else mask
        if mask.flags.writeable:
            mask = mask.copy()
            mask.setflags(write=False)
        self.mask = mask

    def __contains__(self, pos: object) -> bool:
        if not isinstance(pos, tuple) or len(pos) != 2:
            return False
        x, y = pos
        height, width = self.mask.shape
        return 0 <= x < width and 0 <= y < height and bool(self.mask[y, x])

    @cached_property
    def _count(self) -> int:
        return int(self.mask.sum())

    def __len__(self) -> int:
        return self._count

    def __iter__(self) -> Iterator[Pos]:
        """Row by row."""
        ys, xs = np.nonzero(self.mask)
        return zip(xs.tolist(), ys.tolist(), strict=True)

    def __eq__(self, other: object) -> bool:
        if isinstance(other, WallSet):
            return self.mask.shape == other.mask.shape and bool(np.array_equal(self.mask, other.mask))
        return super().__eq__(other)

    def __hash__(self) -> int:
        return self._frozen_hash

    @cached_property
    def _frozen_hash(self) -> int:
        """A frozenset of the same positions' hash (they compare equal); built once, when asked (rarely)."""
        return hash(frozenset(self))

    def __repr__(self) -> str:
        return f"WallSet({self._count} walls on {self.mask.shape[1]} x {self.mask.shape[0]})"
