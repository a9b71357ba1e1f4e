"""Storage URLs for run and sweep folders (``s3://bucket/prefix``, ``gs://...``, any filesystem fsspec knows).

The names the rest of the code uses of a storage URL, from three modules: the filesystem and its
retries (:mod:`sb3_prodvi.experiments.run.store`: :class:`Store`, :func:`open_store`,
:class:`StorageError`), the commit units seen whole through one pointer
(:mod:`sb3_prodvi.experiments.run.units`: :func:`commit_unit`, :func:`read_commit`,
:func:`download_unit`) and the one-driver-per-run lease (:mod:`sb3_prodvi.experiments.run.lease`:
:class:`Lease`, :func:`acquire_lease`).

It lives in ``run/``, the lowest stage, and not in ``sweep/`` as ARCHITECTURE.md has it:
``prodvi train --out URL`` (run), the sweep driver and ``prodvi report URL`` all need it, and the
stages import one way (run <- sweep, run <- report). A local path (an NFS mount too) never comes
here: it keeps the local layout of :mod:`sb3_prodvi.experiments.run.checkpoint`.
"""

from __future__ import annotations

from sb3_prodvi.experiments.run.lease import LEASE, Lease, acquire_lease, lease_held, read_lease
from sb3_prodvi.experiments.run.store import StorageError, Store, is_url, join, open_store, sha256_bytes
from sb3_prodvi.experiments.run.units import COMMIT, commit_unit, download_unit, read_commit, unit_files

__all__ = [
    "COMMIT",
    "LEASE",
    "Lease",
    "StorageError",
    "Store",
    "acquire_lease",
    "commit_unit",
    "download_unit",
    "is_url",
    "join",
    "lease_held",
    "open_store",
    "read_commit",
    "read_lease",
    "sha256_bytes",
    "unit_files",
]
