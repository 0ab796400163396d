"""Every setting: one frozen dataclass per method whose every field says what it does, and their file format.

`TrainConfig` is the paper's method (`steerable train grid|keydoor`), here because the networks and sub-goal
learners it configures (`steerable.agent`, `steerable.subgoals`) sit below the methods and the map-conditioned
method shares them; the other methods keep their settings in their own folders (`steerable.methods.maps.config`,
`steerable.methods.terrain.config`), read with the same rules (`settings_from_dict`). A config file is JSON
(or TOML) with any subset of the fields; unknown keys, wrong types and choices not offered are refused. Library
code receives a config and never changes it.
"""

from __future__ import annotations

import dataclasses
import json
import tomllib
from dataclasses import dataclass, fields
from importlib import resources
from pathlib import Path
from typing import Any, Literal, get_args, get_origin, get_type_hints

from steerable.errors import InputError

PaperTask = Literal["grid", "keydoor"]
RndInput = Literal["obs", "one_hot", "state"]
EditingMode = Literal["bidirectional", "forward", "none"]
ReverseCost = Literal["entered", "forward"]
Schedule = Literal["during", "after"]
SubgoalObjective = Literal["paths", "sil"]
InverseInputs = Literal["offset", "pair"]
PathsTies = Literal["all", "first"]
PAPER_TASKS: tuple[str, ...] = get_args(PaperTask)


@dataclass(frozen=True)
class TrainConfig:
    """Everything `steerable.methods.paper.train.train` needs besides the map."""

    # --- the run
    task: PaperTask = "grid"
    """What is trained: grid (`steerable/Grid-v0`) or keydoor (`steerable/KeyDoor-v0`; see `KEYDOOR_DEFAULTS`)."""
    episodes: int = 10_000
    """Training episodes of the policy network (the paper: 10,000 on the grid)."""
    seed: int = 0
    """Seeds torch and the numpy generator (`steerable.seeding`)."""
    torch_threads: int = 1
    """Threads of torch and of numpy's BLAS; one is the fastest for networks this small."""
    num_envs: int = 16
    """Parallel copies of the env in the batched rollout."""
    num_steps: int = 8
    """Rollout length per copy between updates (n of the n-step returns)."""
    max_steps: int = 200
    """Episode length before truncation."""
    log_every: int = 20
    """Write a metrics row every this many updates."""

    # --- A2C
    learning_rate: float = 7e-4
    """Adam step size of the policy network, RND predictor and inverse module."""
    gamma: float = 0.99
    """Discount of extrinsic returns, SIL returns and sub-goal returns."""
    reward_scale: float = 1 / 30
    """Extrinsic rewards are multiplied by this (the target's +30 becomes 1)."""
    ent_coef: float = 0.01
    """Entropy bonus."""
    vf_coef: float = 0.5
    """Weight of the value losses."""
    max_grad_norm: float = 0.5
    """Gradient clipping."""
    hidden: int = 64
    """Width of the policy network."""

    # --- RND
    use_rnd: bool = True
    """Random network distillation as exploration bonus."""
    ext_coef: float = 2.0
    """Weight of the extrinsic advantage."""
    int_coef: float = 1.0
    """Weight of the intrinsic advantage."""
    int_gamma: float = 0.99
    """Discount of intrinsic returns."""
    int_episodic: bool = True
    """Cut intrinsic returns at episode ends: leaving the grid then costs the bonus still to come (on this task
    the non-episodic returns of RND's Atari setting taught the agent nothing before the episode budget ran out)."""
    rnd_input: RndInput = "obs"
    """What RND sees: obs (the observation), one_hot (column, row, stage and key one-hot: on the 4-number
    key-door observation RND's predictor generalised to unvisited cells and its bonus vanished), or state (the
    whole state, cell with stage and key, one-hot: no state's novelty carries to another)."""
    count_bonus: float = 0.0
    """Weight of a count bonus ``1 / sqrt(N(s))`` on the tabulated state (cell, stage, key), added to RND's error
    before the normalisation (0: RND alone)."""
    explore_memory: bool = False
    """Explore with memory (off: the paper's agent). The agent keeps what every move told it (where it
    led, or that it bumped), and walks by BFS over that to the nearest state with a move not tried yet, tries
    it, and again (the frontier explorer's rule, on its own moves: `steerable.agent.belief.route_into`;
    like the explorer it knows where the map ends, its position coming scaled by the map's size);
    the policy acts where no such state is left. Planned steps are left out of the policy gradient, and kept
    everywhere else (SIL's D, D_s, the inverse module, the values)."""
    stop_when_explored: bool = False
    """With ``explore_memory``: end training after the first update at which no move is left to try (all the
    start's region explored); ``episodes`` is then the most it plays."""
    rnd_hidden: int = 64
    """Width of RND's target and predictor."""
    rnd_out: int = 32
    """Output size of RND's target and predictor."""
    obs_norm_warmup: int = 4
    """Random-policy rollouts (of num_steps x num_envs) to initialise RND's observation normaliser."""

    # --- SIL
    use_sil: bool = True
    """Self-imitation learning on D for the policy network."""
    sil_updates: int = 4
    """SIL updates per A2C update."""
    sil_batch: int = 512
    """SIL batch size."""
    sil_value_coef: float = 0.01
    """beta of the SIL loss."""
    sil_capacity: int = 100_000
    """Transitions held in D."""
    sil_alpha: float = 0.6
    """Priority exponent of D."""
    sil_beta: float = 0.1
    """Importance-weight exponent of D."""

    # --- inverse module
    inverse_hidden: int = 64
    """Width of the inverse module."""
    inverse_batch: int = 256
    """Inverse module batch size (one update per A2C update)."""
    inverse_capacity: int = 50_000
    """Real moving transitions kept for the inverse module."""
    inverse_holdout: float = 0.1
    """Share of transitions held out to measure the inverse module's accuracy."""
    inverse_inputs: InverseInputs = "offset"
    """What the inverse module sees of a move: offset (``[s, s' - s]``, the difference in cells, which makes a
    move's action plain to read) or pair (``[s, s']`` in the observation's scale, the paper's inputs)."""

    # --- memory editing
    editing: EditingMode = "bidirectional"
    """Which trajectories feed D_s: bidirectional, forward (only), none (no sub-goal network)."""
    shaping: bool = True
    """Reward shaping for shorter paths (one point off per step above the shortest path)."""
    subgoal_reward: float = 10.0
    """r': the reward for reaching a sub-goal; large enough that shaped returns of sensible paths stay positive."""
    goals_per_step: int = 4
    """K: hindsight sub-goals sampled per step."""
    near_fraction: float = 0.75
    """Share of the K goals drawn from the near future (0.5 left the greedy agent dithering beside an
    occasional goal; 0.75 steered every scenario in every seed tried)."""
    near_window: int = 4
    """How far the near future reaches, in steps."""
    drop_wrong_reverse: bool = False
    """Cut reversed trajectories at the first step whose predicted action the env contradicts."""
    reverse_cost: ReverseCost = "entered"
    """On a terrain task (steps that cost, `steerable.envs.vector.terrain_task`), what a reversed step costs in
    the sub-goal returns: entered (ours: the cost of the cell it enters, as the walk observed it on entering
    that cell; a step into the walk's first cell, whose cost was never observed, ends the reversed walk) or
    forward (the paper's assumption: what the forward step it reverses cost). Unused where steps are free."""

    shared: bool = False
    """Ablation: no separate sub-goal network; the policy network (goal-conditioned, the training target as
    its goal) also imitates D_s, with as many updates as SIL on D."""
    shared_matched: bool = False
    """The shared ablation's D_s updates with the sub-goal network's settings: its value coefficient, learning
    rate and clipping, on an Adam of their own (set ``hidden`` to ``subgoal_hidden`` for its width too), so
    that the sharing is the difference; False: SIL's settings on the policy network's optimizer."""

    # --- sub-goal network
    subgoal_last_episodes: int = 0
    """Feed D_s from the last N episodes only (the paper used 300 on key-door); 0: every episode."""
    subgoal_episode_stride: int = 1
    """Feed D_s from every k-th episode only (1: each one): a sample across all of training that fits D_s's
    capacity on long runs (key-door: 50,000 episodes)."""
    subgoal_novel_episodes: bool = False
    """With ``explore_memory``: D_s also takes every episode that tried a move the memory had not (the walks
    that taught it something), beside every ``subgoal_episode_stride``-th, so that D_s's walks hold all that
    the exploration found."""
    subgoal_schedule: Schedule = "after"
    """Train the sub-goal network during policy training (interleaved) or after it."""
    subgoal_hidden: int = 128
    """Width of the sub-goal network (policy and value MLPs)."""
    subgoal_learning_rate: float = 1e-3
    """Adam step size of the sub-goal network."""
    subgoal_batch: int = 512
    """Sub-goal network batch size."""
    subgoal_updates_during: int = 1
    """Sub-goal updates per A2C update when the schedule is 'during'."""
    subgoal_updates_after: int = 3000
    """Sub-goal updates after policy training (with either schedule)."""
    subgoal_value_coef: float = 0.5
    """beta of the sub-goal network's SIL loss (its value is a separate MLP)."""
    subgoal_objective: SubgoalObjective = "paths"
    """How the sub-goal network learns: "paths", ours (the walks' moves, reversed ones and bumps into walls
    included, as one graph per stage with unknown moves assumed free, and cross-entropy on the moves that
    start its shortest paths between every pair: `steerable.subgoals.paths`), or "sil", the paper's (SIL on
    the edited, return-labelled samples of D_s), kept as its ablation."""
    paths_learning_rate: float = 3e-3
    """"paths": Adam step size of its cross-entropy updates (SIL's is ``subgoal_learning_rate``)."""
    paths_assume_free: bool = True
    """"paths": a move no walk made is assumed to go where it points (unknown space is free), unless it points
    off the grid or into a cell a walk bumped against; False: the graph holds the walks' own moves alone."""
    paths_ties: PathsTies = "all"
    """"paths": how the network's target spreads over the moves that start a shortest path: evenly ("all"), or
    mostly on the first in action order (up, down, left, right), the BFS oracle's own tie-break ("first":
    `steerable.subgoals.paths.FIRST_WEIGHT` of it, the rest evenly). Where the protocol counts a sub-goal stood
    on early, which of two equally short legs is walked moves the steps taken; "first" walks the oracle's, so
    that a ratio to it measures the learned paths and not the ties (key-door's default)."""
    subgoal_capacity: int = 4_000_000
    """Edited samples held in D_s (enough for every episode of a 10,000-episode grid run, about 3.2 million)."""
    subgoal_alpha: float = 0.0
    """Priority exponent of D_s (0: uniform sampling, which is cheap on a D_s this large)."""

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> TrainConfig:
        """Refuse, in one line, any setting out of range or any two that do not go together; the config itself
        when all is well. Called on construction: a `TrainConfig` that exists is valid."""
        positive = (  # noqa: SIM905  (the names read better as one sentence than as 17 lines)
            "episodes num_envs num_steps max_steps hidden sil_batch sil_capacity inverse_batch inverse_capacity "
            "goals_per_step subgoal_batch subgoal_capacity subgoal_hidden torch_threads log_every near_window "
            "subgoal_episode_stride"
        ).split()
        for name in positive:
            if getattr(self, name) < 1:
                raise InputError(f"config: {name} must be at least 1, got {getattr(self, name)}")
        if self.subgoal_novel_episodes and not self.explore_memory:
            raise InputError("config: subgoal_novel_episodes needs explore_memory (it is the memory that knows)")
        if self.stop_when_explored and not self.explore_memory:
            raise InputError("config: stop_when_explored needs explore_memory (it is the memory that knows)")
        if self.count_bonus < 0:
            raise InputError(f"config: count_bonus must be at least 0, got {self.count_bonus}")
        check_choices(self, "config: ")
        if self.task == "keydoor" and self.shared:
            raise InputError("config: the shared ablation is defined on the grid only")
        if self.subgoal_objective != "sil" and self.subgoal_schedule != "after":
            raise InputError(
                f"config: the {self.subgoal_objective} objective learns after policy training (schedule 'after')"
            )
        if self.shared_matched and not self.shared:
            raise InputError("config: shared_matched is a setting of the shared ablation: set shared true")
        if self.subgoal_objective != "sil" and self.shared:
            raise InputError("config: the shared ablation imitates D_s by SIL: set subgoal_objective 'sil'")
        if not 0.0 < self.gamma <= 1.0:
            raise InputError(f"config: gamma must be in (0, 1], got {self.gamma}")
        if self.subgoal_last_episodes < 0:
            raise InputError("config: subgoal_last_episodes must be 0 (all) or a positive count")
        if self.subgoal_last_episodes and self.subgoal_schedule == "during":
            raise InputError("config: the last N episodes are only known after training: use subgoal_schedule 'after'")
        return self

    @property
    def subgoal_max_grad_norm(self) -> float:
        """Gradient clipping of the sub-goal network's SIL updates (and of ``shared_matched``'s): ten times
        ``max_grad_norm``."""
        return self.max_grad_norm * 10

    def to_dict(self) -> dict[str, Any]:
        """Every setting by name, as a config file and a run's config.json hold them."""
        return dataclasses.asdict(self)

    def replace(self, **changes: Any) -> TrainConfig:
        return config_from_dict({**self.to_dict(), **changes}, source="overrides")


KEYDOOR_DEFAULTS: dict[str, Any] = {
    "task": "keydoor",
    "episodes": 50_000,  # the paper's budget
    "max_steps": 200,  # the env's episode length: nearly three times the 72 steps of the shortest clear
    "reward_scale": 0.01,  # the door's +100 becomes 1, the key's +10 0.1
    # D_s from every 10th episode, exploration included: the last 300 (the paper's) visit about a fifth of each
    # stage's pairs and none of the corners (docs/walls-diagnosis.md); `reproduce keydoor` reports both
    "subgoal_episode_stride": 10,
    # RND's predictor generalises over the 4-number observation and its bonus vanishes in the rooms after a key:
    # 4 of 10 trials never passed a door with RND alone (docs/walls-diagnosis.md); the count keeps them going
    "count_bonus": 0.01,
    # Ours explores with memory over the states (cell, stage, key): every trial's walks reach all four stages
    # within ~6,000 env steps whatever the policy's luck, and training ends when no move is left to try; D_s
    # holds every walk that taught the memory something. `reproduce keydoor` runs the paper's agent (none of
    # these three: the preset keydoor-paper) beside it
    "explore_memory": True,
    "stop_when_explored": True,
    "subgoal_novel_episodes": True,
    # every leg of ours was measured BFS-shortest (613 of 613 legs), yet 2% more steps than the oracle on some
    # held-out sets: the oracle's tie-break passes later sub-goals early by luck; learning its tie-break
    # leaves the ratio to what is learned
    "paths_ties": "first",
}
"""How `steerable train keydoor` differs from the grid's defaults (a config file overrides these too)."""


def default_config(task: str = "grid") -> TrainConfig:
    """The defaults of ``task``: `TrainConfig()` for the grid, with `KEYDOOR_DEFAULTS` for key-door."""
    return TrainConfig(**KEYDOOR_DEFAULTS) if task == "keydoor" else TrainConfig()


def choices(cls: type, name: str) -> tuple[str, ...] | None:
    """The strings a ``Literal`` field of config class ``cls`` may take (None for any other field)."""
    hint = get_type_hints(cls)[name]
    return get_args(hint) if get_origin(hint) is Literal else None


def check_choices(config: Any, prefix: str = "") -> None:
    """Refuse a ``Literal`` field of ``config`` set to a string it does not offer."""
    for field in fields(config):
        offered = choices(type(config), field.name)
        value = getattr(config, field.name)
        if offered is not None and value not in offered:
            raise InputError(f"{prefix}{field.name} must be one of {', '.join(offered)}, got {value!r}")


def _coerce(name: str, kind: str, value: Any, source: str) -> Any:
    if kind == "bool":
        if isinstance(value, bool):
            return value
    elif kind == "int":
        if isinstance(value, int) and not isinstance(value, bool):
            return value
    elif kind == "float":
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
    elif kind.startswith("tuple"):
        if isinstance(value, (list, tuple)) and all(isinstance(v, str) for v in value):
            return tuple(value)
        kind = "a list of names"
    elif isinstance(value, str):  # str, or a Literal of strings (checked against its choices after)
        return value
    else:
        kind = "str"
    raise InputError(f"{source}: field {name!r} must be {kind}, got {value!r}")


def settings_from_dict(cls: type, data: Any, *, source: str, command: str) -> dict[str, Any]:
    """The fields of config class ``cls`` in ``data``, each of its type; unknown keys are refused, naming
    ``command`` (whose ``--help`` lists them)."""
    if not isinstance(data, dict):
        raise InputError(f"{source}: a config is an object of settings")
    known = {f.name: str(f.type) for f in fields(cls)}
    unknown = sorted(set(data) - set(known))
    if unknown:
        raise InputError(f"{source}: unknown setting {unknown[0]!r} (see `{command} --help`)")
    return {name: _coerce(name, known[name], value, source) for name, value in data.items()}


def config_from_dict(data: dict[str, Any], *, source: str = "config") -> TrainConfig:
    """A validated `TrainConfig` from a mapping of field names; unknown keys and wrong types are refused."""
    values = settings_from_dict(TrainConfig, data, source=source, command="steerable train")
    try:
        return TrainConfig(**values)
    except InputError as err:
        raise InputError(f"{source}: {err}") from None


def load_config(path: str | Path, *, task: str = "grid") -> TrainConfig:
    """Read a JSON or TOML config file or preset (any subset of `TrainConfig`'s fields, over ``task``'s
    defaults)."""
    path = settings_path(path)
    data = read_settings_file(path)
    if data.get("task", task) != task:
        raise InputError(f"{path}: a config for task {data['task']!r}, but training {task!r}")
    return config_from_dict({**default_config(task).to_dict(), **data}, source=str(path))


SHIPPED_SUFFIXES = {"presets": (".json", ".toml"), "sweeps": (".toml",)}
"""The settings that ship inside the package, by folder of ``steerable/data``: presets, configs for a documented
path (``--config places``), in JSON or TOML; sweep specs in TOML (``steerable sweep four-rooms-subgoal``; the
scenario files they name lie beside them)."""


def shipped_settings(folder: str = "presets") -> dict[str, Path]:
    """The settings files shipped in ``folder`` (`SHIPPED_SUFFIXES`), by name."""
    shipped = resources.files("steerable") / "data" / folder
    return {
        entry.name.rsplit(".", 1)[0]: Path(str(entry))
        for entry in shipped.iterdir()
        if entry.name.endswith(SHIPPED_SUFFIXES[folder])
    }


def settings_path(name: str | Path, folder: str = "presets") -> Path:
    """A settings file given by path, or by the name of one shipped in ``folder`` (`shipped_settings`); a path
    that exists wins over a shipped name."""
    path = Path(name)
    if path.exists() or path.suffix or len(path.parts) > 1:
        return path
    shipped = shipped_settings(folder)
    if str(name) not in shipped:
        kind = "preset" if folder == "presets" else "shipped sweep"
        raise InputError(f"{name}: no such file, nor a {kind} (shipped: {', '.join(sorted(shipped))})")
    return shipped[str(name)]


def read_settings_file(path: str | Path, folder: str = "presets") -> dict[str, Any]:
    """A JSON or TOML file of settings (a path, or a shipped one's name: `settings_path`), as a dict; anything
    else is an `InputError` naming the file."""
    path = settings_path(path, folder)
    try:
        raw = path.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise InputError(f"{path}: no such config file") from None
    except (IsADirectoryError, UnicodeDecodeError):
        raise InputError(f"{path}: not a text config file") from None
    try:
        data = tomllib.loads(raw) if path.suffix == ".toml" else json.loads(raw)
    except (json.JSONDecodeError, tomllib.TOMLDecodeError) as err:
        raise InputError(f"{path}: not valid {'TOML' if path.suffix == '.toml' else 'JSON'}: {err}") from None
    if not isinstance(data, dict):
        raise InputError(f"{path}: a config is an object of settings")
    return data
