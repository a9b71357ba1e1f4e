"""A run whose ``--out`` is a storage URL: trained in node-local scratch, committed to storage as one unit.

The run folder is built in scratch (:func:`scratch_dir`: ``$PRODVI_SCRATCH`` or
``~/.cache/sb3_prodvi/scratch``, then a hash of the URL) exactly as a local run's, and at every
checkpoint and at the end the whole folder (logs, ``config.json``, ``run.json``, monitor csvs,
``best_model.zip``, the checkpoint's files and the run's ``train.log``) is committed as one unit
(:func:`sb3_prodvi.experiments.run.storage.commit_unit`). A committed run at ``URL`` holds:

* ``URL/COMMIT.json``: the pointer, ``{"unit", "step", "files": {name: {"bytes", "sha256"}},
  "checkpoint": "checkpoints/step-<N>-<token>" or null}``, written last;
* ``URL/units/<step>-<nonce>/...``: the unit it names (older units deleted once it is written);
* ``URL/lease.json`` while a sweep worker trains it (:class:`sb3_prodvi.experiments.run.storage.Lease`).

A resume, on any node, downloads the committed unit into fresh scratch, puts the checkpoint's
links back, and goes on from it as a local resume does. Readers (``--status``, ``prodvi report``)
download the unit's logs only (:func:`committed_logs`), never the checkpoint.
"""

from __future__ import annotations

import hashlib
import os
import shutil
from pathlib import Path
from typing import Any

from sb3_prodvi.experiments.run import storage

__all__ = ["LOG", "RunMirror", "committed_logs", "log_view", "scratch_dir"]

LOG = "train.log"  # the run's printed lines (a sweep worker's stdout), part of each unit
#: what a reader needs of a unit: the logs, the checkpoint's manifest (its step; "a checkpoint to resume")
_LOG_FILES = ("config.json", "run.json", "evaluations.jsonl", "result.json")


def scratch_dir(url: str) -> Path:
    """This node's scratch folder for the run at ``url`` (its run folder is ``<scratch>/run``)."""
    root = os.environ.get("PRODVI_SCRATCH")
    base = Path(root).expanduser() if root else Path.home() / ".cache" / "sb3_prodvi" / "scratch"
    return base / hashlib.sha256(url.rstrip("/").encode()).hexdigest()[:16]


class RunMirror:
    """The scratch folder of the run at ``url`` and its commits to storage."""

    def __init__(self, url: str, lease: storage.Lease | None = None, probe: bool = True) -> None:
        self.url = url.rstrip("/")
        self.store = storage.open_store(self.url, probe=probe)
        self.scratch = scratch_dir(self.url)
        self.folder = self.scratch / "run"
        self.log = self.scratch / LOG
        self.lease = lease

    def committed(self) -> dict[str, Any] | None:
        return storage.read_commit(self.store)

    def prepare(self, resume: bool) -> None:
        """Fresh scratch; with ``resume`` the committed unit downloaded into it (links restored).

        :raises ValueError: a fresh run where one is committed, or a resume with nothing committed."""
        pointer = self.committed()
        if not resume and pointer is not None:
            raise ValueError(
                f"--out {self.url} holds a committed run (step {pointer['step']}); pass --resume to "
                "continue it, or choose a new URL"
            )
        if resume and pointer is None:
            raise ValueError(f"--resume: {self.url} holds no resumable run (no {storage.COMMIT})")
        shutil.rmtree(self.scratch, ignore_errors=True)
        self.scratch.mkdir(parents=True)
        if pointer is None:
            return
        storage.download_unit(self.store, pointer, self.folder)
        if (self.folder / LOG).is_file():  # appended to by the resumed run
            os.replace(self.folder / LOG, self.log)
        if pointer.get("checkpoint"):
            from sb3_prodvi.experiments.run.checkpoint import CURRENT, remove_stale

            os.symlink(pointer["checkpoint"], self.folder / CURRENT)
            remove_stale(self.folder)  # the model.zip / replay_buffer.pkl links

    def commit(self, step: int) -> None:
        """The scratch run folder (and its log) as one new unit; the lease checked before the pointer."""
        from sb3_prodvi.experiments.run.checkpoint import CURRENT

        link = self.folder / CURRENT
        checkpoint = os.readlink(link) if os.path.islink(link) else None
        if self.log.is_file():
            shutil.copyfile(self.log, self.folder / LOG)
        try:
            storage.commit_unit(
                self.store,
                self.folder,
                step,
                {"checkpoint": checkpoint},
                before_pointer=self.lease.check if self.lease is not None else None,
            )
        finally:
            (self.folder / LOG).unlink(missing_ok=True)

    def clean(self) -> None:
        """Remove the scratch folder (the run is committed)."""
        shutil.rmtree(self.scratch, ignore_errors=True)


def committed_logs(store: storage.Store, dest: Path, pointer: dict[str, Any] | None = None) -> dict[str, Any] | None:
    """The committed unit's logs in ``dest`` (``config.json``, ``run.json``, ``evaluations.jsonl``,
    ``result.json``, and its checkpoint's ``manifest.json`` as ``dest/checkpoint/manifest.json``),
    for the readers of a local run folder; returns the pointer (None: nothing committed)."""
    pointer = pointer if pointer is not None else storage.read_commit(store)
    if pointer is None:
        return None
    dest.mkdir(parents=True, exist_ok=True)
    storage.download_unit(store, pointer, dest, only=lambda name: name in _LOG_FILES)
    if pointer.get("checkpoint"):
        from sb3_prodvi.experiments.run.checkpoint import CURRENT, MANIFEST

        manifest = f"{pointer['checkpoint']}/{MANIFEST}"
        if manifest in pointer["files"]:
            storage.download_unit(store, pointer, dest, only=lambda name: name == manifest)
            (dest / CURRENT).mkdir(exist_ok=True)
            os.replace(dest / manifest, dest / CURRENT / MANIFEST)
    return pointer


_VIEWS: list[Path] = []


def _views_root() -> Path:
    """This process's folder of :func:`log_view` views (another process refreshing its own never
    pulls a file from under this one's readers), removed at exit."""
    if not _VIEWS:
        import atexit
        import tempfile

        _VIEWS.append(Path(tempfile.mkdtemp(prefix="prodvi-views-")))
        atexit.register(shutil.rmtree, _VIEWS[0], True)
    return _VIEWS[0]


def log_view(url: str) -> Path:
    """A local folder holding the committed logs of the run at ``url`` (:func:`committed_logs`; empty
    before its first commit), for the readers of run folders (status, revisions, versions). Read only:
    refreshed when the pointer names another unit, so one call costs a read of ``COMMIT.json``."""
    store = storage.open_store(url, probe=False)
    # the URL's own path, so that a message naming the view names the run
    protocol, _, rest = url.rstrip("/").partition("://")
    parts = [part for part in rest.split("/") if part not in ("", ".", "..")]
    view = _views_root() / protocol / Path(*parts)
    pointer = storage.read_commit(store)
    unit = pointer["unit"] if pointer is not None else ""
    marker = view / ".unit"
    if view.is_dir() and marker.is_file() and marker.read_text() == unit:
        return view
    shutil.rmtree(view, ignore_errors=True)
    fresh = view.with_name(f".{view.name}.{os.getpid()}.tmp")
    shutil.rmtree(fresh, ignore_errors=True)
    fresh.mkdir(parents=True)
    committed_logs(store, fresh, pointer)
    (fresh / ".unit").write_text(unit)
    os.replace(fresh, view) if not view.exists() else shutil.rmtree(fresh, ignore_errors=True)
    return view
