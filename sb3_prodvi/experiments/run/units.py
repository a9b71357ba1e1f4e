"""Many objects of a storage URL seen whole through one pointer: a run's commit *unit*.

Object stores have no rename, so what must be seen whole is written as a *unit*
(:func:`commit_unit`): its files under a new prefix ``units/<step>-<nonce>/``, then one small
pointer ``COMMIT.json`` naming that prefix and each file's size and sha256 (one PUT: a reader sees
the old pointer or the new one), then the older units are deleted. Readers follow the pointer
(:func:`read_commit`, :func:`download_unit`), so they never see a half-uploaded unit.
"""

from __future__ import annotations

import hashlib
import json
import secrets
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from sb3_prodvi.experiments.run.store import StorageError, Store, join, sha256_bytes

__all__ = ["COMMIT", "commit_unit", "download_unit", "read_commit", "unit_files"]

COMMIT, UNITS = "COMMIT.json", "units"


def unit_files(folder: Path) -> list[str]:
    """The files a unit of ``folder`` holds: every regular file, relative, links and ``.``-names left out."""
    return sorted(
        str(p.relative_to(folder))
        for p in folder.rglob("*")
        if p.is_file() and not p.is_symlink() and not any(part.startswith(".") for part in p.relative_to(folder).parts)
    )


def commit_unit(
    store: Store,
    folder: Path,
    step: int,
    extra: dict[str, Any] | None = None,
    before_pointer: Callable[[], None] | None = None,
) -> str:
    """Upload ``folder``'s files (:func:`unit_files`) as a new unit, then the pointer, then delete older units.

    ``extra``: more fields of ``COMMIT.json``; ``before_pointer``: a last check (the lease) that may
    raise to leave the old pointer in place. Returns the new unit's prefix."""
    prefix = f"{UNITS}/{int(step):09d}-{secrets.token_hex(4)}"
    files = {}
    for name in unit_files(folder):
        data_path = folder / name
        h = hashlib.sha256()
        with open(data_path, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
        files[name] = {"bytes": data_path.stat().st_size, "sha256": h.hexdigest()}
        store.put_file(data_path, f"{prefix}/{name}")
    if before_pointer is not None:
        before_pointer()
    pointer = {"format": 1, "unit": prefix, "step": int(step), "files": files, "time": time.time(), **(extra or {})}
    store.put(COMMIT, json.dumps(pointer, indent=2).encode())  # the commit point
    stale = [k for k in store.keys(UNITS) if not k.startswith(prefix + "/")]
    store.delete(stale)
    return prefix


def read_commit(store: Store) -> dict[str, Any] | None:
    """The run's ``COMMIT.json`` (None before its first commit).

    :raises StorageError: naming it, when it is not a pointer this module wrote."""
    data = store.get(COMMIT)
    if data is None:
        return None
    try:
        pointer = json.loads(data)
        str(pointer["unit"]), int(pointer["step"]), dict(pointer["files"])
    except (ValueError, KeyError, TypeError) as err:
        raise StorageError(f"{join(store.url, COMMIT)}: not a commit pointer ({type(err).__name__}: {err})") from None
    return dict(pointer)


def download_unit(store: Store, pointer: dict[str, Any], dest: Path, only: Callable[[str], bool] | None = None) -> list[str]:
    """The files of the committed unit ``pointer`` names (those ``only`` accepts) into ``dest``, each
    checked against the pointer's size and sha256; returns their names.

    :raises StorageError: a file that is missing or differs (the store changed under the reader)."""
    names = [n for n in pointer["files"] if only is None or only(n)]
    for name in names:
        store.get_file(f"{pointer['unit']}/{name}", dest / name)
        want = pointer["files"][name]
        got = (dest / name).read_bytes()
        if len(got) != want["bytes"] or sha256_bytes(got) != want["sha256"]:
            raise StorageError(
                f"{join(store.url, pointer['unit'], name)}: differs from {COMMIT} (a newer commit "
                "replaced it while it was read?); rerun"
            )
    return names
