"""A run directory's files, read without torch: its header (config.json) and its networks' weights as numpy
arrays. `steerable.methods.paper.run` builds the paper's networks from them, and a ``train maps`` run steers from
its move model's weights alone (`steerable.methods.maps.run`), so steering starts without importing torch."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from safetensors import SafetensorError, safe_open

from steerable.errors import InputError
from steerable.files import write_json_atomic
from steerable.version import __version__

RUN_FORMAT = "steerable-run"
RUN_VERSION = 1
CONFIG_FILE = "config.json"
MAPS_TASK = "maps"
"""The ``task`` of a run header written by `steerable train maps`."""


def read_header(path: Path) -> dict[str, Any]:
    """A run directory's config.json, checked for format and version."""
    if not path.is_dir():
        raise InputError(f"{path}: no such run directory")
    config_path = path / CONFIG_FILE
    try:
        header = json.loads(config_path.read_text("utf-8"))
    except FileNotFoundError:
        raise InputError(f"{path}: not a run directory (no {CONFIG_FILE}; was training interrupted?)") from None
    except (json.JSONDecodeError, UnicodeDecodeError):
        raise InputError(f"{config_path}: corrupt (not JSON)") from None
    if not isinstance(header, dict) or header.get("format") != RUN_FORMAT:
        raise InputError(f"{config_path}: not a steerable run")
    if header.get("version") != RUN_VERSION:
        raise InputError(
            f"{config_path}: run format version {header.get('version')}, this steerable reads {RUN_VERSION}"
        )
    return header


def write_header(out: Path, fields: dict[str, Any]) -> None:
    """A run directory's config.json: format, version, the steerable that wrote it, then ``fields``. Written
    last, its presence marks a complete run (`read_header` reads it)."""
    header = {"format": RUN_FORMAT, "version": RUN_VERSION, "steerable": __version__, **fields}
    write_json_atomic(out / CONFIG_FILE, header)


def weights_metadata(name: str) -> dict[str, str]:
    """The tags a network's safetensors file carries, which `read_weights` checks."""
    return {"format": RUN_FORMAT, "version": str(RUN_VERSION), "steerable": __version__, "network": name}


def refuse_taken_run_dir(out: str | Path) -> Path:
    """``out`` as a path, refused when it already holds a run or is a file: the CLI asks before training."""
    out = Path(out)
    if (out / CONFIG_FILE).exists():
        raise InputError(f"{out}: already holds a run; choose another --out or remove it first")
    if out.exists() and not out.is_dir():
        raise InputError(f"{out}: exists and is not a directory")
    return out


def new_run_dir(out: str | Path) -> Path:
    """Create the run directory ``out``, refusing one that already holds a run."""
    out = refuse_taken_run_dir(out)
    out.mkdir(parents=True, exist_ok=True)
    return out


def read_weights(file: Path, name: str, shapes: dict[str, tuple[int, ...]] | None = None) -> dict[str, np.ndarray]:
    """The weights of network ``name`` in ``file`` (safetensors, tagged as `save_module` writes them), as numpy
    arrays; with ``shapes``, checked to be exactly those. A missing, corrupt, foreign or misfitting file is an
    `InputError` naming it."""
    if not file.exists():
        raise InputError(f"{file}: missing checkpoint")
    try:
        with safe_open(str(file), framework="np") as handle:
            meta = handle.metadata() or {}
            weights = {key: handle.get_tensor(key) for key in handle.keys()}  # noqa: SIM118  (not a dict)
    except (SafetensorError, OSError, ValueError) as err:
        raise InputError(f"{file}: corrupt checkpoint ({str(err).splitlines()[0][:80]})") from None
    if meta.get("format") != RUN_FORMAT or meta.get("network") != name:
        raise InputError(f"{file}: not a steerable {name} checkpoint")
    if shapes is not None and {k: tuple(v.shape) for k, v in weights.items()} != shapes:
        raise InputError(f"{file}: does not fit the network its run's config describes")
    return weights


def read_metrics(file: Path) -> list[dict[str, float]]:
    """The rows of a run's metrics.jsonl; none where it is missing."""
    try:
        return [json.loads(line) for line in file.read_text("utf-8").splitlines() if line.strip()]
    except FileNotFoundError:
        return []
    except (json.JSONDecodeError, UnicodeDecodeError):
        raise InputError(f"{file}: corrupt (not JSON lines)") from None
