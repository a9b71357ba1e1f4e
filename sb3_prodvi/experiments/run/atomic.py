"""Files that hold their old content or their new one, never half: fsynced temp file + rename."""

from __future__ import annotations

import os
import secrets
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = ["atomic_text", "atomic_write", "fsync_dir", "fsync_file"]


def fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def fsync_file(path: Path) -> None:
    with open(path, "rb+") as f:
        os.fsync(f.fileno())


def atomic_write(path: Path, write: Callable[[Path], Any]) -> None:
    """``write(tmp)``, fsync, then rename ``tmp`` to ``path``; ``tmp`` ends in ``.tmp`` so SB3 adds no suffix.

    ``tmp`` is this writer's own (pid and a random token): two processes writing one file (two
    sweep drivers writing ``sweep.json``) never rename or remove each other's temp file."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}-{secrets.token_hex(4)}.tmp")
    try:
        write(tmp)
        fsync_file(tmp)
        os.replace(tmp, path)
        fsync_dir(path.parent)
    finally:
        if tmp.exists():
            tmp.unlink()


def atomic_text(path: Path, text: str) -> None:
    """``path`` holds ``text`` whole or keeps what it held (fsynced temp file + rename)."""
    atomic_write(path, lambda tmp: tmp.write_text(text))
