"""A sweep whose ``--out`` is a storage URL (:mod:`sb3_prodvi.experiments.run.storage`): its workers and its record.

* A worker (:func:`run_one_in_storage`) takes the run's lease instead of the ``flock`` (which does
  not reach object stores), reads the run's state from its committed unit, and trains it in
  node-local scratch (:class:`sb3_prodvi.experiments.run.remote.RunMirror`), committing each checkpoint.
* The pretraining cache of a sweep at ``URL`` is ``URL/pretraining_cache/<key>.pt``
  (:func:`shared_pretraining_cache`): a worker downloads the entries it lacks into a local cache
  before it builds its model and uploads the ones it made after (each one object, one PUT: whole
  or absent), so the runs that share a distillation find it whichever node they run on.
* ``sweep.json`` is read and written through a local copy (:func:`record_folder`, :func:`publish_record`).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from sb3_prodvi.experiments.run import storage
from sb3_prodvi.experiments.run.remote import RunMirror, log_view
from sb3_prodvi.experiments.run.train import TrainConfig

__all__ = ["CACHE_PREFIX", "publish_record", "record_folder", "run_one_in_storage", "shared_pretraining_cache"]

CACHE_PREFIX = "pretraining_cache"
SWEEP_FILE = "sweep.json"


def sweep_root(run_url: str) -> str:
    """The sweep URL a run URL (``<sweep>/runs/<algo>/<task>/<variant>/seed<k>``) belongs to."""
    return run_url.rsplit("/runs/", 1)[0]


@contextlib.contextmanager
def shared_pretraining_cache(sweep_url: str) -> Iterator[Path]:
    """``$PRODVI_CACHE`` pointed at a local mirror of ``<sweep_url>/pretraining_cache/`` while the body runs."""
    store = storage.open_store(storage.join(sweep_url, CACHE_PREFIX), probe=False)
    base = os.environ.get("PRODVI_SCRATCH")
    root = Path(base).expanduser() if base else Path.home() / ".cache" / "sb3_prodvi" / "scratch"
    local = root / "pretraining_cache" / hashlib.sha256(sweep_url.encode()).hexdigest()[:16]
    local.mkdir(parents=True, exist_ok=True)
    remote = {k for k in store.keys() if k.endswith(".pt") and "/" not in k}
    for key in sorted(remote - {p.name for p in local.glob("*.pt")}):
        tmp = local / f".{key}.{os.getpid()}.tmp"
        store.get_file(key, tmp)
        os.replace(tmp, local / key)
    before, saved = os.environ.get("PRODVI_CACHE"), None
    os.environ["PRODVI_CACHE"] = str(local)
    try:
        yield local
    finally:
        saved = before
        if saved is None:
            os.environ.pop("PRODVI_CACHE", None)
        else:
            os.environ["PRODVI_CACHE"] = saved
        for path in sorted(local.glob("*.pt")):
            if path.name not in remote:
                store.put(path.name, path.read_bytes())  # one PUT: the entry is whole or absent


def _keep_aside(store: storage.Store, url: str, finished: int) -> str:
    """Copy the run's objects to ``<url>.finished-<n>`` (a free name) and delete them: a rerun from zero."""
    n, kept = 1, f"{url}.finished-{finished}"
    while storage.open_store(kept, probe=False).keys():
        n += 1
        kept = f"{url}.finished-{finished}-{n}"
    target = storage.open_store(kept, probe=False)
    keys = [k for k in store.keys() if k != storage.LEASE]
    for key in keys:
        if key != storage.COMMIT:
            target.put(key, store.get(key) or b"")
    if storage.COMMIT in keys:
        target.put(storage.COMMIT, store.get(storage.COMMIT) or b"")  # the pointer last, as in a commit
    store.delete(keys)
    return kept


def run_one_in_storage(cfg: TrainConfig, restart_unextendable: bool, held_key: str) -> dict[str, Any]:
    """:func:`sb3_prodvi.experiments.sweep.driver.run_one` for a run at a storage URL: the run's lease
    is held from the look at its state to its last commit; a run whose lease another worker holds
    and renews is left to it (``{held_key: True, "out": url}``), and one whose holder stopped renewing
    (its node died) is taken over at the lease's expiry and resumed from its last committed unit."""
    from sb3_prodvi.experiments.run.train import run_in_storage
    from sb3_prodvi.experiments.sweep.grid import run_status, unextendable_steps

    url = str(cfg.out)
    store = storage.open_store(url)  # the probe: an unusable store says so before any work
    # watched: Ray retries a run whose node died at once, before the dead worker's lease expires
    lease = storage.acquire_lease(store, watch=True)
    if lease is None:
        return {held_key: True, "out": url}
    try:
        view = log_view(url)
        status = run_status(view, cfg.steps)
        if status == "done":
            return dict(json.loads((view / "result.json").read_text()))
        if (finished := unextendable_steps(view, int(cfg.steps or 0))) is not None:
            if not restart_unextendable:
                raise RuntimeError(
                    f"{url} finished at fewer steps than {cfg.steps} and has no checkpoint to extend; "
                    "pass --restart-unextendable to rerun it from zero (its objects are kept beside "
                    "it), or use another --out"
                )
            _keep_aside(store, url, finished)
            status = "pending"
        if status == "pending":  # nothing committed, or kept aside: leftovers of an upload cut short go
            store.delete([k for k in store.keys() if k != storage.LEASE])
        mirror = RunMirror(url, lease=lease, probe=False)
        with contextlib.ExitStack() as stack:
            if cfg.prior_k is not None and status == "pending":
                stack.enter_context(shared_pretraining_cache(sweep_root(url)))
            return run_in_storage(cfg, resume=status == "partial", mirror=mirror, capture_log=True)
    finally:
        lease.release()


def record_folder(out: str) -> Path:
    """Where ``sweep.json`` is read and written: ``out`` itself, or for a URL a local copy of its
    ``sweep.json`` (none yet: an empty folder); :func:`publish_record` puts it back."""
    if not storage.is_url(out):
        return Path(out)
    store = storage.open_store(out)  # the probe, before sweep.json is read or anything runs
    folder = Path(tempfile.mkdtemp(prefix="prodvi-sweep-record-"))
    data = store.get(SWEEP_FILE)
    if data is not None:
        (folder / SWEEP_FILE).write_bytes(data)
    return folder


def publish_record(out: str, folder: Path) -> None:
    """Upload the local ``sweep.json`` of a sweep at a URL (one PUT); nothing for a local ``out``."""
    if storage.is_url(out) and (folder / SWEEP_FILE).is_file():
        storage.open_store(out, probe=False).put(SWEEP_FILE, (folder / SWEEP_FILE).read_bytes())
