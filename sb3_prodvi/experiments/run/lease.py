"""One driver per run at a storage URL: the run's ``lease.json``, taken, renewed, watched and taken over.

Two drivers on one URL: a run's ``lease.json`` (``{"owner", "expiry"}``) is created with a
conditional write (S3 ``If-None-Match: *``), renewed by its worker and taken over, again
conditionally (``If-Match`` its ETag), only once expired (:class:`Lease`); a sweep worker that finds it
held watches it and takes over the lease of a holder that stopped renewing (:func:`acquire_lease`). A store without
conditional writes cannot hold a lease safely: there :func:`acquire_lease` refuses a second driver
with one line. Its periods are :data:`sb3_prodvi.hyperparams.STORAGE`'s.
"""

from __future__ import annotations

import json
import os
import secrets
import socket
import threading
import time
from typing import Any

from sb3_prodvi.experiments.run.store import StorageError, Store, join
from sb3_prodvi.hyperparams import STORAGE

__all__ = ["LEASE", "Lease", "acquire_lease", "lease_held", "owner_id", "read_lease"]

LEASE = "lease.json"


def owner_id() -> str:
    """Who holds a lease: host, process and a random part (two workers of one process differ)."""
    return f"{socket.gethostname()}:{os.getpid()}:{secrets.token_hex(4)}"


class Lease:
    """A held ``lease.json`` of a run prefix, renewed by a daemon thread until :meth:`release`."""

    def __init__(self, store: Store, owner: str, etag: str) -> None:
        self.store, self.owner, self._etag, self.lost = store, owner, etag, False
        self._lock = threading.Lock()  # the timer's renewal and a commit's check: one conditional write at a time
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._renew_loop, daemon=True, name="storage-lease")
        self._thread.start()

    def renew(self) -> None:
        """Push the expiry on (conditionally: a lease taken over since is :attr:`lost`)."""
        with self._lock:
            if self.lost:
                return
            if self.store.replace(LEASE, _lease_body(self.owner), self._etag):
                self._etag = self.store.etag(LEASE) or self._etag
                return
            # refused: taken over, or our own write whose answer was lost and whose retry the If-Match refused
            etag, lease = self.store.etag(LEASE), read_lease(self.store)
            if etag is not None and lease is not None and lease.get("owner") == self.owner:
                self._etag = etag
            else:
                self.lost = True

    def check(self) -> None:
        """Renew now, conditionally, and raise when the lease was lost (another driver took the run
        over): called before each commit's pointer, so a worker that stalled past its expiry never
        commits over its successor."""
        self.renew()
        if self.lost:
            raise StorageError(
                f"{join(self.store.url, LEASE)}: this worker's lease expired and another driver took "
                "the run over; its last committed checkpoint stands"
            )

    def _renew_loop(self) -> None:
        while not self._stop.wait(STORAGE.renew_s):
            try:
                self.renew()
            except StorageError:
                pass  # the next renewal (or the commit's check) tries again

    def release(self) -> None:
        self._stop.set()
        self._thread.join()
        with self._lock:
            if not self.lost and self.store.etag(LEASE) == self._etag:
                self.store.delete([LEASE])


def _lease_body(owner: str) -> bytes:
    return json.dumps({"owner": owner, "expiry": time.time() + STORAGE.lease_s}).encode()


def read_lease(store: Store) -> dict[str, Any] | None:
    """``lease.json`` (None without one, or one that does not parse: treated as expired)."""
    data = store.get(LEASE)
    try:
        lease = json.loads(data) if data is not None else None
        return lease if isinstance(lease, dict) and isinstance(lease.get("expiry"), (int, float)) else None
    except ValueError:
        return None


def lease_held(store: Store) -> bool:
    """Another worker holds the run's lease now (unexpired)."""
    lease = read_lease(store)
    return lease is not None and float(lease["expiry"]) > time.time()


def acquire_lease(store: Store, watch: bool = False) -> Lease | None:
    """The run's lease for this worker, or None when another holds it unexpired.

    ``watch`` (a sweep worker, which Ray may start at once on another node when the holder's node
    died): a lease held by another is watched instead (:func:`_watch_lease`), and taken over at its
    expiry when its holder stops renewing it.

    On a store without conditional writes two drivers could both take a free lease, so there a
    lease held by another is refused with one line instead (and a free one is written plainly,
    then read back after a moment: best effort, for the drivers that do not start in the same second).

    :raises StorageError: on a store without conditional writes, when another driver holds the lease."""
    owner = owner_id()
    if not store.conditional:
        return _acquire_plainly(store, owner)
    if store.create(LEASE, _lease_body(owner)):
        return Lease(store, owner, store.etag(LEASE) or "")
    etag = store.etag(LEASE)
    if etag is None:
        return None
    if lease_held(store):
        if not watch or (etag := _watch_lease(store, etag)) is None:
            if watch and store.etag(LEASE) is None and store.create(LEASE, _lease_body(owner)):
                return Lease(store, owner, store.etag(LEASE) or "")  # released while watched: free
            return None
    # expired (or watched past its dead holder's expiry): take it over only if nobody renewed or took it meanwhile
    if store.replace(LEASE, _lease_body(owner), etag):
        return Lease(store, owner, store.etag(LEASE) or "")
    return None


def _acquire_plainly(store: Store, owner: str) -> Lease:
    def refuse(lease: dict[str, Any]) -> StorageError:
        return StorageError(
            f"{join(store.url, LEASE)}: held by {lease.get('owner')} until "
            f"{time.strftime('%H:%M:%S', time.localtime(float(lease['expiry'])))}, and this store "
            f"({store.protocol}://) has no conditional write to share a run safely: a second driver "
            "is refused; wait for the first (or delete that lease.json if its driver is gone)"
        )

    lease = read_lease(store)
    if lease is not None and float(lease["expiry"]) > time.time():
        raise refuse(lease)
    store.put(LEASE, _lease_body(owner))
    time.sleep(1.0)
    lease = read_lease(store)
    if lease is None or lease.get("owner") != owner:
        raise refuse(lease or {"owner": "another driver", "expiry": time.time()})
    return Lease(store, owner, store.etag(LEASE) or "")


def _watch_lease(store: Store, etag: str) -> str | None:
    """The ETag of a held lease whose holder is dead, once it may be taken over; None when its holder is live.

    A live holder renews on a timer (:class:`Lease`, every ``STORAGE.renew_s``), so a lease that
    changes within ``STORAGE.renew_grace`` renewal periods has a live holder (or a new one). One that
    does not was left by a dead worker: it is waited out to its expiry plus ``STORAGE.takeover_margin_s``
    (at most ``STORAGE.lease_s`` from now plus the margin: a clock ahead of this one cannot make the
    wait longer), still watched, and the caller's conditional write takes it over (one taker wins)."""
    start = time.monotonic()
    live_by = start + STORAGE.renew_grace * STORAGE.renew_s
    poll = min(1.0, STORAGE.renew_s / 10)
    lease = read_lease(store)
    left = min(float(lease["expiry"]) - time.time(), STORAGE.lease_s) if lease is not None else 0.0
    take_at = max(live_by, start + left + STORAGE.takeover_margin_s)
    while time.monotonic() < take_at:
        time.sleep(poll)
        if store.etag(LEASE) != etag:
            return None  # renewed (a live holder), taken by another worker, or released
    return etag
