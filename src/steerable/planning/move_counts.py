"""A path's cost as whole counts of its straight and diagonal moves, for the compiled A* and Dijkstra
(`steerable.planning.astar_kernels`, `steerable.planning.dijkstra`).

The counts are packed in one int64, straight moves in the high 32 bits and diagonal ones in the low, and read
as ``straight + sqrt 2 * diagonal`` in float64: equal costs are then equal floats whatever order their moves
were added in (float sums of 1 and sqrt 2 are not, and A*'s ties would break at random), and `cost_field` and
`astar_path` give the same float for the same pair. 8 bytes a cell wherever a search keeps a cost.

numba's cache (``cache=True``) checks only the file of the function it compiled: after editing this module,
clear the ``__pycache__`` of the kernels that use it.
"""

from __future__ import annotations

import math

import numba

from steerable.maps.moves import MOVE_DX as MOVE_DX
from steerable.maps.moves import MOVE_DY as MOVE_DY

SQRT2 = math.sqrt(2.0)

STRAIGHT = 1 << 32
"""One straight move in packed counts."""
DIAGONAL = 1
"""One diagonal move in packed counts."""
LOW = (1 << 32) - 1
"""The diagonal moves' bits of packed counts."""


@numba.njit(cache=True, inline="always")
def counts_cost(counts: int) -> float:
    """The float cost of packed move counts."""
    return (counts >> 32) + SQRT2 * (counts & LOW)
