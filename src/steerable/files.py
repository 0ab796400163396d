"""Reading input files with one-line errors, and writing results safely: a file is replaced whole or not at all,
so nothing already written is lost."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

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
