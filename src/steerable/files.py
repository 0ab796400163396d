"""Files: reading input with one-line errors, and writing text, JSON and arrays safely (a file is replaced whole or
not at all, so nothing already written is lost). Arrays are safetensors, never pickle."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from safetensors import safe_open
from safetensors.numpy import load_file, save_file

from steerable.errors import InputError


def read_text_file(path: str | Path, kind: str) -> str:
    """The UTF-8 text of ``path``; a missing file, a directory or undecodable bytes are one `InputError` line
    naming ``kind`` (say "map file")."""
    path = Path(path)
    try:
        return path.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise InputError(f"{path}: no such {kind}") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a directory, not a {kind}") from None
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a UTF-8 text file") from None


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file and a rename; parent folders are created."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise InputError(f"{path}: its folder {path.parent} is a file") from None
    if path.is_dir():
        raise InputError(f"{path}: is a directory")
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(text)
        os.chmod(tmp, 0o644)  # mkstemp makes it private; results are for reading
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_json_atomic(path: str | Path, data: Any, *, indent: int | None = 2) -> Path:
    """`write_text_atomic` of ``data`` as JSON (indented unless ``indent=None``: large results stay small)."""
    return write_text_atomic(path, json.dumps(data, indent=indent) + "\n")


def write_arrays(path: Path, arrays: dict[str, np.ndarray], meta: dict[str, Any], *, kind: str) -> None:
    """Named numpy arrays and a JSON-able header as one safetensors file of format ``kind``, written to a
    temporary name and renamed (a run killed while writing leaves the previous file intact)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    contiguous = {k: np.ascontiguousarray(v) for k, v in arrays.items()}
    save_file(contiguous, str(tmp), metadata={"format": kind, "meta": json.dumps(meta)})
    tmp.replace(path)


def read_arrays(path: Path, *, kind: str) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Arrays and header of a file `write_arrays` wrote; a missing, damaged or foreign file is an `InputError`
    naming it."""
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
