"""Arrays on disk, safetensors only (never pickle): trajectories, and the full state of a training run.

A state file is one safetensors file of named numpy arrays with a JSON header in its metadata; it is written
to a temporary name and renamed, so a run killed while writing leaves the previous file intact.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from safetensors.numpy import load_file, save_file

from steerable.errors import InputError

STATE_FORMAT = "steerable-state"
WALKS_FORMAT = "steerable-trajectories"


class Trajectory(NamedTuple):
    """A finished episode's walk on one stage: positions ``p_0 .. p_T`` (T + 1, 2), actions (T,), whether it
    left the grid, and the stage (key-door episodes are cut at every door, so editing never crosses one)."""

    positions: np.ndarray
    actions: np.ndarray
    left_grid: bool
    stage: int = 0


def pack_walks(walks: Sequence[Trajectory], prefix: str = "") -> dict[str, np.ndarray]:
    """Walks as five flat arrays (positions and actions concatenated, with lengths)."""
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
    }


def unpack_walks(arrays: dict[str, np.ndarray], prefix: str = "") -> list[Trajectory]:
    """The inverse of `pack_walks`."""
    walks, p, a = [], 0, 0
    positions, actions = arrays[f"{prefix}positions"], arrays[f"{prefix}actions"]
    for n, stage, left in zip(
        arrays[f"{prefix}lengths"], arrays[f"{prefix}stages"], arrays[f"{prefix}left_grid"], strict=True
    ):
        walks.append(Trajectory(positions[p : p + n + 1].copy(), actions[a : a + n].copy(), bool(left), int(stage)))
        p, a = p + n + 1, a + n
    return walks


def write_walks(path: Path, walks: Sequence[Trajectory]) -> None:
    """Walks (the trajectories behind a D_s) as one safetensors file, written atomically."""
    write_state(path, pack_walks(walks), {"walks": len(walks)}, kind=WALKS_FORMAT)


def read_walks(path: Path) -> list[Trajectory]:
    arrays, _ = read_state(path, kind=WALKS_FORMAT)
    try:
        return unpack_walks(arrays)
    except (KeyError, ValueError):
        raise InputError(f"{path}: corrupt trajectories file") from None


def write_state(path: Path, arrays: dict[str, np.ndarray], meta: dict[str, Any], *, kind: str = STATE_FORMAT) -> None:
    """Write arrays and a JSON-able header atomically."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    contiguous = {k: np.ascontiguousarray(v) for k, v in arrays.items()}
    save_file(contiguous, str(tmp), metadata={"format": kind, "meta": json.dumps(meta)})
    tmp.replace(path)


def read_state(path: Path, *, kind: str = STATE_FORMAT) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Arrays and header of a state file; a damaged or foreign file is an `InputError` naming it."""
    from safetensors import safe_open

    try:
        with safe_open(str(path), framework="np") as handle:
            header = handle.metadata() or {}
        arrays = load_file(str(path))
        if header.get("format") != kind:
            raise ValueError(f"not a {kind} file")
        meta = json.loads(header.get("meta", "{}"))
    except FileNotFoundError:
        raise InputError(f"{path}: missing") from None
    except Exception as err:  # safetensors raises several types for damaged files
        raise InputError(
            f"{path}: corrupt ({str(err).splitlines()[0][:60] if str(err) else type(err).__name__})"
        ) from None
    return arrays, meta
