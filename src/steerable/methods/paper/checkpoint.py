"""The training state: everything the loop carries from one update to the next, saved to one safetensors file
and resumed from it, so that a resumed run ends with the numbers of one never interrupted."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import torch

from steerable.config import TrainConfig
from steerable.errors import InputError
from steerable.files import read_arrays, write_arrays

STATE_FORMAT = "steerable-state"
STATE_LAYOUT = 2
"""Raised when what a checkpoint holds changes; a checkpoint of another layout is refused with one line."""

State = tuple[dict[str, np.ndarray], dict[str, Any]]


class Stateful(Protocol):
    """A piece of the loop that owns state: its arrays and a JSON-able header, and the way back."""

    def state(self) -> State: ...

    def restore(self, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> None: ...


@dataclass(frozen=True)
class Checkpointing:
    """Save the whole training state to ``path`` every ``every`` episodes; `train` resumes from the file when
    it exists, and the resumed run ends with the same numbers as one never interrupted."""

    path: Path
    every: int = 5000

    def next_after(self, episodes: int) -> int:
        """The episode count at which the next checkpoint is due."""
        return (episodes // self.every + 1) * self.every


class Modules:
    """Torch modules' weights as a `Stateful`."""

    def __init__(self, modules: Mapping[str, torch.nn.Module]) -> None:
        self.modules = modules

    def state(self) -> State:
        arrays = {
            f"{name}/{k}": v.detach().numpy().copy()
            for name, m in self.modules.items()
            for k, v in m.state_dict().items()
        }
        return arrays, {}

    def restore(self, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
        for name, module in self.modules.items():
            prefix = f"{name}/"
            module.load_state_dict(
                {k[len(prefix) :]: torch.from_numpy(v) for k, v in arrays.items() if k.startswith(prefix)}
            )


class RandomStream:
    """A numpy generator's position in its stream as a `Stateful`."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng

    def state(self) -> State:
        return {}, {"bit_generator": self.rng.bit_generator.state}

    def restore(self, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
        self.rng.bit_generator.state = meta["bit_generator"]


def save_checkpoint(path: Path, config: TrainConfig, parts: Mapping[str, Stateful]) -> None:
    """Every part's state in one file (written whole or not at all), with the config it belongs to."""
    arrays: dict[str, np.ndarray] = {}
    meta: dict[str, Any] = {"config": config.to_dict(), "layout": STATE_LAYOUT}
    for name, part in parts.items():
        part_arrays, meta[name] = part.state()
        arrays.update({f"{name}/{k}": v for k, v in part_arrays.items()})
    write_arrays(path, arrays, meta, kind=STATE_FORMAT)


def load_checkpoint(path: Path, config: TrainConfig, parts: Mapping[str, Stateful]) -> None:
    """Restore every part from ``path``; a checkpoint of another config or layout is an `InputError`."""
    arrays, meta = read_arrays(path, kind=STATE_FORMAT)
    if meta.get("config") != config.to_dict():
        raise InputError(f"{path}: a checkpoint of another config; remove it to start afresh")
    try:
        if meta.get("layout") != STATE_LAYOUT:
            raise ValueError("another layout")
        for name, part in parts.items():
            prefix = f"{name}/"
            part.restore({k[len(prefix) :]: v for k, v in arrays.items() if k.startswith(prefix)}, meta[name])
    except (KeyError, ValueError, RuntimeError):
        raise InputError(f"{path}: a checkpoint of another steerable version; remove it to start afresh") from None
