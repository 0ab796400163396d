"""Map-conditioned sub-goal networks: what steers on a map it never saw.

`MapsSubgoalNet` (ours) is a value iteration network (Tamar et al., 2016) whose transition model is learned and
local: a small convolution reads the walls around each cell and says, for each of the four moves, how likely
the move is to leave the cell. Value iteration over that model gives Q(s, a; g) for every cell at once, with
``-1`` a step and ``0`` at the goal, so a value is minus the steps left. Nothing in it knows the map's size, so
what it learns on small maps runs on any map (32 x 32 measured); value iteration runs until the values settle.

`PatchNet`, the alternative we measured against it, sees only a local wall patch beside the goal offset.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn
from torch.nn import functional

from steerable.maps.generate import MAX_SIDE
from steerable.maps.grid_map import move_cost, moves_of
from steerable.subgoals.move_table import MoveTable

NUM_ACTIONS = 4


def map_planes(walls: torch.Tensor, pad: int = 1) -> torch.Tensor:
    """Walls (B, H, W) as the input planes (B, 2, H + 2 pad, W + 2 pad): wall, and outside the map."""
    sides = (pad, pad, pad, pad)
    wall = functional.pad(walls.float(), sides, value=0.0)
    outside = functional.pad(torch.zeros_like(walls, dtype=torch.float32), sides, value=1.0)
    return torch.stack([wall, outside], dim=1)


def neighbour_values(values: torch.Tensor, floor: float, num_moves: int = 4) -> torch.Tensor:
    """Values (B, H, W) of the cell each of ``num_moves`` moves leads to (B, M, H, W); ``floor`` beyond the edge."""
    padded = functional.pad(values, (1, 1, 1, 1), value=floor)
    height, width = values.shape[1:]
    offsets = moves_of(num_moves)
    return torch.stack([padded[:, 1 + dy : 1 + dy + height, 1 + dx : 1 + dx + width] for dx, dy in offsets], dim=1)


class MapsSubgoalNet(nn.Module):
    """Q(s, a; g, map) by value iteration over a learned local move model (see the module's doc)."""

    def __init__(self, hidden: int = 16, num_moves: int = NUM_ACTIONS) -> None:
        super().__init__()
        self.num_moves = num_moves
        """4 (`MOVES`) or the benchmark's 8 (`MOVES_8`: diagonals cost sqrt 2 and may not cut a corner)."""
        self.model = nn.Sequential(
            nn.Conv2d(2, hidden, 3),
            nn.ReLU(),
            nn.Conv2d(hidden, hidden, 1),
            nn.ReLU(),
            nn.Conv2d(hidden, num_moves, 1),
        )
        self.step_costs = torch.tensor([move_cost(a) for a in range(num_moves)]).view(1, num_moves, 1, 1)
        """Each move's cost (1, M, 1, 1): 1, or sqrt 2 for a diagonal (not weights: not in the checkpoint)."""

    def move_logits(self, walls: torch.Tensor) -> torch.Tensor:
        """Logits (B, M, H, W) that each move leaves its cell (rather than bumping into a wall)."""
        return self.model(map_planes(walls))

    def believed_moves(self, walls: np.ndarray) -> np.ndarray:
        """The move model on one map (H, W): which of its moves the network believes leave each cell
        (M, H, W) bool, logit > 0 as `plan` thresholds. Looked up in the network's `MoveTable` (its answer for
        each of the 8,192 inputs its 3 x 3 convolution can see), so a 2048 x 2048 map costs one lookup a cell
        and no activations."""
        return self.move_table().believed(walls)

    def move_table(self) -> MoveTable:
        """The move model tabulated over its every input, from the current weights (`MoveTable`)."""
        return MoveTable.of_weights({k: v.detach().numpy() for k, v in self.state_dict().items()})

    @staticmethod
    def moves_for_learning(logits: torch.Tensor) -> torch.Tensor:
        """Move probabilities whose gradient is linear in the logits (a straight-through estimator).

        Forward, ``sigmoid(logits)``. Backward, ``d/d logits = 1/4`` (the sigmoid's slope at 0) everywhere: with
        the sigmoid's own slope, the Bellman error of a bump into a wall vanished once the many open moves had
        saturated the logits, and walls stayed open (``MapsConfig.move_gradient = "sigmoid"``, a variant of
        `steerable reproduce unseen`).
        """
        return torch.sigmoid(logits).detach() + 0.25 * (logits - logits.detach())

    @staticmethod
    def floor(walls: torch.Tensor) -> float:
        """The value of 'never': below any path's length on a map of this size."""
        return -2.0 * walls.shape[1] * walls.shape[2]

    def q_values(self, moves: torch.Tensor, values: torch.Tensor, floor: float) -> torch.Tensor:
        """One Bellman backup: Q (B, M, H, W) from move probabilities and the values (B, H, W); a move costs 1,
        a diagonal sqrt 2."""
        step = -1.0 if self.num_moves == 4 else -self.step_costs
        # added in this order (float addition does not associate: a tie in Q must break as it always did)
        return step + moves * neighbour_values(values, floor, self.num_moves) + (1.0 - moves) * values.unsqueeze(1)

    def plan(
        self,
        walls: torch.Tensor,
        goals: torch.Tensor,
        *,
        hard: bool = True,
        max_iterations: int | None = None,
        tolerance: float = 1e-3,
    ) -> tuple[torch.Tensor, torch.Tensor, int]:
        """Value iteration to its fixed point, without gradients.

        Returns ``(values (B, H, W), move probabilities (B, 4, H, W), iterations run)``. ``goals`` (B, 2) are
        ``[x, y]``. With ``hard`` the move model is thresholded at 0.5: the agent acts on what it believes, so
        a wall it is 99% sure of does not leak value through.
        """
        with torch.no_grad():
            probs = torch.sigmoid(self.move_logits(walls))
            moves = (probs > 0.5).float() if hard else probs
            batch, height, width = walls.shape
            floor = self.floor(walls)
            at_goal = torch.zeros((batch, height, width), dtype=torch.bool)
            at_goal[torch.arange(batch), goals[:, 1], goals[:, 0]] = True
            values = torch.full((batch, height, width), floor)
            values[at_goal] = 0.0
            limit = max_iterations if max_iterations is not None else height * width + 1
            steps = 0
            for steps in range(1, limit + 1):  # noqa: B007  (the count is returned)
                new = self.q_values(moves, values, floor).amax(dim=1).clamp_(min=floor)
                new[at_goal] = 0.0
                change = float((new - values).abs().max())
                values = new
                if change < tolerance:
                    break
        return values, moves, steps


class PatchNet(nn.Module):
    """The local alternative: an MLP on the wall patch around the agent and the goal offset; Q is the
    discounted return of -1 a step (`PATCH_DISCOUNT` in `steerable.methods.maps.train`)."""

    def __init__(self, radius: int = 2, hidden: int = 128) -> None:
        super().__init__()
        self.radius = radius
        side = 2 * radius + 1
        self.net = nn.Sequential(
            nn.Linear(2 * side * side + 2, hidden),
            nn.ReLU(),
            nn.Linear(hidden, hidden),
            nn.ReLU(),
            nn.Linear(hidden, NUM_ACTIONS),
        )

    def features(
        self, planes: torch.Tensor, index: torch.Tensor, pos: torch.Tensor, goal: torch.Tensor
    ) -> torch.Tensor:
        """Inputs (N, .) for positions ``pos`` (N, 2) on maps ``planes[index]`` (planes padded by `radius`)."""
        r = self.radius
        offsets = torch.arange(-r, r + 1)
        ys = (pos[:, 1, None] + 1 + r + offsets)[:, :, None]
        xs = (pos[:, 0, None] + 1 + r + offsets)[:, None, :]
        patch = planes[index[:, None, None], :, ys, xs]  # (N, side, side, 2)
        offset = (goal - pos).float() / MAX_SIDE
        return torch.cat([patch.flatten(1), offset], dim=1)

    @staticmethod
    def padded_planes(walls: torch.Tensor, radius: int) -> torch.Tensor:
        """The map's planes with room for a patch around every cell: padded by 1 + ``radius``."""
        return map_planes(walls, pad=1 + radius)

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        return self.net(features)


def true_moves(walls: torch.Tensor, num_moves: int = 4) -> torch.Tensor:
    """Whether each move leaves its cell (B, M, H, W), from the walls themselves: what `MapsSubgoalNet.move_logits`
    learns. Off the map counts as leaving (the run ends there); a diagonal needs both cells beside it free."""
    leaves = neighbour_values(walls.float(), 0.0, num_moves) < 0.5  # the cell a move points at is no wall
    if num_moves == 8:
        offsets = moves_of(8)
        for a, (dx, dy) in enumerate(offsets[4:], start=4):
            beside = (offsets.index((dx, 0)), offsets.index((0, dy)))
            leaves[:, a] &= leaves[:, beside[0]] & leaves[:, beside[1]]  # no corner cutting
    return leaves


def move_model_errors(net: MapsSubgoalNet, walls: torch.Tensor) -> dict[str, int]:
    """Moves from free cells the network's model gets wrong, split by what the move really does."""
    with torch.no_grad():
        believed = net.move_logits(walls) > 0
    truth = true_moves(walls, net.num_moves)
    free = ~walls.bool().unsqueeze(1).expand_as(truth)
    wrong = believed != truth
    return {
        "wall_moves": int((free & ~truth).sum()),
        "wall_moves_wrong": int((free & ~truth & wrong).sum()),
        "open_moves": int((free & truth).sum()),
        "open_moves_wrong": int((free & truth & wrong).sum()),
    }


def patch_q(net: PatchNet, walls: np.ndarray, pos: tuple[int, int], goal: tuple[int, int]) -> np.ndarray:
    """The patch network's Q-values (4,) at ``pos`` for ``goal`` on one map ``walls`` (H, W)."""
    planes = PatchNet.padded_planes(torch.from_numpy(walls[None]), net.radius)
    with torch.no_grad():
        feats = net.features(planes, torch.zeros(1, dtype=torch.long), torch.tensor([pos]), torch.tensor([goal]))
        return net(feats)[0].numpy()
