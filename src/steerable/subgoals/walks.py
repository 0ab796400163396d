"""Walks: a finished episode's path on one stage, the unit that memory editing turns into D_s samples, and
their files (safetensors, never pickle)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np

from steerable.errors import InputError
from steerable.files import read_arrays, write_arrays

WALKS_FORMAT = "steerable-trajectories"


class Trajectory(NamedTuple):
    """A finished episode's walk on one stage: positions ``p_0 .. p_T`` (T + 1, 2), actions (T,), whether it
    left the grid, and the stage (key-door episodes are cut at every door, so editing never crosses one)."""

    positions: np.ndarray
    actions: np.ndarray
    left_grid: bool
    stage: int = 0
    cleared: bool = False
    """It ended by passing its stage's door holding the key (key-door): the last cell is the door, where a walk
    that holds the key leaves the stage."""


def pack_walks(walks: Sequence[Trajectory], prefix: str = "") -> dict[str, np.ndarray]:
    """Walks as six flat arrays (positions and actions concatenated, with lengths)."""
    return {
        f"{prefix}positions": np.concatenate([w.positions for w in walks]).astype(np.int64)
        if walks
        else np.zeros((0, 2), dtype=np.int64),
        f"{prefix}actions": np.concatenate([w.actions for w in walks]).astype(np.int64)
        if walks
        else np.zeros(0, dtype=np.int64),
        f"{prefix}lengths": np.array([len(w.actions) for w in walks], dtype=np.int64),
        f"{prefix}stages": np.array([w.stage for w in walks], dtype=np.int64),
        f"{prefix}left_grid": np.array([w.left_grid for w in walks], dtype=np.int64),
        f"{prefix}cleared": np.array([w.cleared for w in walks], dtype=np.int64),
    }


def unpack_walks(arrays: dict[str, np.ndarray], prefix: str = "") -> list[Trajectory]:
    """The inverse of `pack_walks`."""
    walks, p, a = [], 0, 0
    positions, actions = arrays[f"{prefix}positions"], arrays[f"{prefix}actions"]
    lengths = arrays[f"{prefix}lengths"]
    cleared = arrays.get(f"{prefix}cleared", np.zeros(len(lengths), dtype=np.int64))  # files before it: none
    for n, stage, left, done in zip(
        lengths, arrays[f"{prefix}stages"], arrays[f"{prefix}left_grid"], cleared, strict=True
    ):
        walks.append(
            Trajectory(positions[p : p + n + 1].copy(), actions[a : a + n].copy(), bool(left), int(stage), bool(done))
        )
        p, a = p + n + 1, a + n
    return walks


def write_walks(path: Path, walks: Sequence[Trajectory]) -> None:
    """Walks (the trajectories behind a D_s) as one safetensors file, written atomically."""
    write_arrays(path, pack_walks(walks), {"walks": len(walks)}, kind=WALKS_FORMAT)


def read_walks(path: Path) -> list[Trajectory]:
    arrays, _ = read_arrays(path, kind=WALKS_FORMAT)
    try:
        return unpack_walks(arrays)
    except (KeyError, ValueError):
        raise InputError(f"{path}: corrupt trajectories file") from None
