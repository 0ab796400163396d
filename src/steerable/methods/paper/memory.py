"""What training keeps of its episodes beyond D: the walks behind D_s, the last N episodes' walks, and visit
counts of every cell every episode passed."""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np

from steerable.envs.vector import Task
from steerable.subgoals.walks import Trajectory, pack_walks, unpack_walks


class EpisodeMemory:
    """The walks behind D_s (every ``stride``-th episode, the last ``keep_episodes`` of them, or all with 0), the
    walks of the last ``keep_last`` episodes, and per-stage visit counts.

    Kept with editing "none" too, so that sub-goal variants can be learned from them later (`learn_subgoals`).
    """

    def __init__(
        self, task: Task, *, stride: int, keep_episodes: int, keep_last: int, keep_novel: bool = False
    ) -> None:
        self.task, self.stride, self.keep_last, self.keep_novel = task, stride, keep_last, keep_novel
        self._reachable: np.ndarray | None = None
        """(stages, cells) bool: the cells each stage's start joins (found at the first `coverage`)."""
        self.kept: deque[list[Trajectory]] = deque(maxlen=keep_episodes or None)
        self.last: deque[list[Trajectory]] = deque(maxlen=keep_last or 1)
        self.visits = np.zeros((task.num_stages, task.grid_map.width * task.grid_map.height), dtype=np.int64)

    def behind_subgoals(self, index: int) -> bool:
        """Whether episode ``index`` (from 0) feeds D_s."""
        return index % self.stride == 0

    def store(self, index: int, walks: list[Trajectory], *, novel: bool = False) -> None:
        """Episode ``index``'s walks, one per stage it played; ``novel``: it tried a move the exploration's memory
        had not (kept behind D_s too, with ``keep_novel``)."""
        for walk in walks:
            cells = self.task.grid_map.cells_of(walk.positions)
            self.visits[walk.stage, cells] += 1  # a repeated index takes the += once: once per distinct cell
        if self.behind_subgoals(index) or (self.keep_novel and novel):
            self.kept.append(walks)
        if self.keep_last:
            self.last.append(walks)

    def coverage(self) -> float:
        """The share of the cells that every stage's start joins, visited by some episode so far."""
        if self._reachable is None:
            from steerable.planning.bfs import regions

            reach = []
            for stage_map in self.task.maps:
                labels, _ = regions(stage_map)
                start = stage_map.start or stage_map.free_cells[0]
                reach.append(labels.reshape(-1) == labels[start[1], start[0]])
            self._reachable = np.stack(reach)
        visited = (self.visits > 0) & self._reachable
        return float(visited.sum() / self._reachable.sum())

    @property
    def subgoal_walks(self) -> list[Trajectory]:
        return [walk for episode in self.kept for walk in episode]

    @property
    def last_walks(self) -> list[Trajectory]:
        return [walk for episode in self.last for walk in episode] if self.keep_last else []

    def state(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        arrays = {"visits": self.visits}
        for name, episodes in (("kept", self.kept), ("last", self.last)):
            arrays.update(pack_walks([w for e in episodes for w in e], f"{name}/"))
            arrays[f"{name}/episode_walks"] = np.array([len(e) for e in episodes], dtype=np.int64)
        return arrays, {}

    def restore(self, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
        self.visits[...] = arrays["visits"]
        for name, episodes in (("kept", self.kept), ("last", self.last)):
            walks = unpack_walks(arrays, f"{name}/")
            episodes.clear()
            at = 0
            for n in arrays[f"{name}/episode_walks"].tolist():
                episodes.append(walks[at : at + n])
                at += n
