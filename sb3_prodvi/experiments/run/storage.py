"""Storage URLs for run and sweep folders (``s3://bucket/prefix``, ``gs://...``, any filesystem fsspec knows).

The one module that knows fsspec (the ``[cloud]`` extra: ``fsspec``, ``s3fs``, ``gcsfs``, imported
lazily). It lives in ``run/``, the lowest stage, and not in ``sweep/`` as ARCHITECTURE.md has it:
``prodvi train --out URL`` (run), the sweep driver and ``prodvi report URL`` all need it, and the
stages import one way (run <- sweep, run <- report). A local path (an NFS mount too) never comes
here: it keeps the local layout of :mod:`sb3_prodvi.experiments.run.checkpoint`.

Credentials come from where the store's own library looks (for S3: ``AWS_ACCESS_KEY_ID`` /
``AWS_SECRET_ACCESS_KEY``, ``~/.aws``, an instance role); an endpoint other than AWS (MinIO, a
test server) from ``AWS_ENDPOINT_URL``, which botocore reads. Nothing here writes them anywhere,
and a URL that carries them (``s3://KEY:SECRET@bucket``) is refused.

Object stores have no rename, so what must be seen whole is written as a *unit*
(:func:`commit_unit`): its files under a new prefix ``units/<step>-<nonce>/``, then one small
pointer ``COMMIT.json`` naming that prefix and each file's size and sha256 (one PUT: a reader sees
the old pointer or the new one), then the older units are deleted. Readers follow the pointer
(:func:`read_commit`, :func:`download_unit`), so they never see a half-uploaded unit. Each
operation is retried with bounded backoff (:data:`sb3_prodvi.hyperparams.STORAGE`); a store that
stays down ends in :class:`StorageError`, one line, with the last committed unit intact.

Two drivers on one URL: a run's ``lease.json`` (``{"owner", "expiry"}``) is created with a
conditional write (S3 ``If-None-Match: *``), renewed by its worker and taken over, again
conditionally (``If-Match`` its ETag), only once expired (:class:`Lease`); a sweep worker that finds it
held watches it and takes over the lease of a holder that stopped renewing (:func:`acquire_lease`). A store without
conditional writes cannot hold a lease safely: there :func:`acquire_lease` refuses a second driver
with one line.
"""

from __future__ import annotations

import hashlib
import json
import os
import random
import secrets
import socket
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

from sb3_prodvi.hyperparams import STORAGE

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
    "open_store",
    "read_commit",
    "sha256_bytes",
    "unit_files",
]

COMMIT, LEASE, UNITS = "COMMIT.json", "lease.json", "units"
#: protocols whose conditional writes hold across processes (memory:// is one process, so exact too)
_CONDITIONAL = ("s3", "s3a", "memory")
T = TypeVar("T")


class StorageError(ValueError):
    """A storage URL that cannot be used; the message is one line that says what to do (a ValueError:
    ``prodvi`` prints it as one line, not a traceback)."""


def is_url(out: str | os.PathLike | None) -> bool:
    """``out`` names a storage URL (``scheme://...``) rather than a local path (``file://`` is local)."""
    text = str(out) if out is not None else ""
    return "://" in text and not text.startswith("file://")


def join(base: str, *parts: str) -> str:
    """``base/part/...`` for a URL (``pathlib`` would fold its ``//``)."""
    return "/".join([str(base).rstrip("/"), *(str(p).strip("/") for p in parts if str(p))])


def sha256_bytes(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _fatal(err: BaseException) -> bool:
    """Errors a retry cannot mend: a missing object, a refused condition, denied access, bad input."""
    if isinstance(err, (FileNotFoundError, FileExistsError, PermissionError, ValueError, TypeError)):
        return True
    text = str(err)
    return any(
        code in text
        for code in ("AccessDenied", "InvalidAccessKeyId", "SignatureDoesNotMatch", "NoSuchBucket", "pre-conditions")
    )


def _retry(what: str, url: str, op: Callable[[], T], attempts: int | None = None) -> T:
    """``op()``, tried up to ``STORAGE.attempts`` times with doubling, jittered waits between."""
    attempts = attempts or STORAGE.attempts
    for i in range(attempts):
        try:
            return op()
        except Exception as err:
            if _fatal(err) or i == attempts - 1:
                if _fatal(err) and isinstance(err, (FileNotFoundError, FileExistsError)):
                    raise
                first = (str(err).strip().splitlines() or [repr(err)])[0]
                tried = "" if _fatal(err) else f" after {attempts} tries"
                raise StorageError(
                    f"{url}: {what} failed{tried} ({type(err).__name__}: {first}); check the URL, "
                    "the credentials (AWS_* variables, ~/.aws) and AWS_ENDPOINT_URL, then rerun "
                    "(the last committed checkpoint is kept)"
                ) from None
            time.sleep(min(STORAGE.backoff_s * 2**i, STORAGE.max_backoff_s) * random.uniform(0.5, 1.0))
    raise AssertionError("unreachable")


class Store:
    """A storage URL's root and its fsspec filesystem; keys are ``/``-separated paths under the root."""

    def __init__(self, url: str) -> None:
        from sb3_prodvi._extras import require

        fsspec = require("fsspec", "cloud", "a storage URL")
        self.url = str(url).rstrip("/")
        self.protocol = self.url.split("://", 1)[0]
        netloc = self.url.split("://", 1)[1].split("/", 1)[0]
        if "@" in netloc:
            raise StorageError(
                f"{self.url.split('@')[-1]}: a storage URL must not carry credentials; give them "
                "the standard way (AWS_ACCESS_KEY_ID / AWS_SECRET_ACCESS_KEY, ~/.aws, a role)"
            )
        if self.protocol in ("s3", "s3a"):
            require("s3fs", "cloud", "an s3:// URL")
        elif self.protocol in ("gs", "gcs"):
            require("gcsfs", "cloud", "a gs:// URL")
        try:
            # no listings cache: two processes share a prefix, and a stale listing would hide a new unit; no
            # instance cache: the credentials and endpoint are read from the environment as it is now
            options = {} if self.protocol == "memory" else {"use_listings_cache": False, "skip_instance_cache": True}
            self.fs, self.root = fsspec.core.url_to_fs(self.url, **options)
        except (ImportError, ValueError) as err:
            raise StorageError(f"{self.url}: not a storage URL fsspec can open ({err})") from None
        self.root = self.root.rstrip("/")

    def path(self, key: str) -> str:
        return f"{self.root}/{key.strip('/')}" if key else self.root

    def child(self, key: str) -> Store:
        """The store at ``key`` under this one (same filesystem)."""
        sub = Store.__new__(Store)
        sub.__dict__.update(self.__dict__, url=join(self.url, key), root=self.path(key))
        return sub

    def get(self, key: str) -> bytes | None:
        """The object's bytes, None when there is none."""

        def op() -> bytes | None:
            try:
                return bytes(self.fs.cat_file(self.path(key)))
            except FileNotFoundError:
                return None

        return _retry(f"reading {key}", self.url, op)

    def put(self, key: str, data: bytes) -> None:
        """One object, whole (a single PUT on an object store)."""
        _retry(f"writing {key}", self.url, lambda: self.fs.pipe_file(self.path(key), data))

    def put_file(self, local: Path, key: str) -> None:
        _retry(f"uploading {key}", self.url, lambda: self.fs.put_file(str(local), self.path(key)))

    def get_file(self, key: str, local: Path) -> None:
        local.parent.mkdir(parents=True, exist_ok=True)
        _retry(f"downloading {key}", self.url, lambda: self.fs.get_file(self.path(key), str(local)))

    def keys(self, prefix: str = "") -> list[str]:
        """Every object key under ``prefix`` (sorted, relative to the root)."""

        def op() -> list[str]:
            try:
                found = self.fs.find(self.path(prefix))
            except FileNotFoundError:
                return []
            return sorted(str(p)[len(self.root) + 1 :] for p in found)

        return _retry(f"listing {prefix or '/'}", self.url, op)

    def delete(self, keys: list[str]) -> None:
        if keys:
            _retry("deleting old objects", self.url, lambda: self.fs.rm([self.path(k) for k in keys]))

    def create(self, key: str, data: bytes) -> bool:
        """Write ``key`` only if it does not exist (conditional write); False when it does."""
        try:
            _retry(f"creating {key}", self.url, lambda: self.fs.pipe_file(self.path(key), data, mode="create"))
        except FileExistsError:
            return False
        return True

    def etag(self, key: str) -> str | None:
        def op() -> str | None:
            try:
                info = self.fs.info(self.path(key))
            except FileNotFoundError:
                return None
            return str(info.get("ETag") or info.get("etag") or info.get("created") or info.get("size"))

        return _retry(f"reading {key}", self.url, op)

    def replace(self, key: str, data: bytes, etag: str) -> bool:
        """Overwrite ``key`` only if it still has ``etag`` (S3 ``If-Match``); False when it changed."""
        if self.protocol == "memory":  # one process: compare and write under a lock is exact
            with _MEMORY_LOCK:
                if self.etag(key) != etag:
                    return False
                self.put(key, data)
                return True
        if self.protocol not in ("s3", "s3a"):  # no If-Match: compare, then write (best effort, see acquire_lease)
            if self.etag(key) != etag:
                return False
            self.put(key, data)
            return True
        bucket, path, _ = self.fs.split_path(self.path(key))
        try:
            _retry(
                f"renewing {key}",
                self.url,
                lambda: self.fs.call_s3("put_object", Bucket=bucket, Key=path, Body=data, IfMatch=etag),
            )
        except FileNotFoundError:  # deleted since (a successor took it and released it): changed too
            return False
        except StorageError as err:
            if "pre-conditions" in str(err) or "PreconditionFailed" in str(err):
                return False
            raise
        finally:
            self.fs.invalidate_cache(self.path(key))
        return True

    @property
    def conditional(self) -> bool:
        """Conditional writes hold across processes on this store (see :data:`_CONDITIONAL`)."""
        return self.protocol in _CONDITIONAL


_MEMORY_LOCK = threading.Lock()


def open_store(url: str, probe: bool = True) -> Store:
    """The :class:`Store` at ``url``, with ``probe`` checked usable first: a small object written, read
    back and deleted.

    :raises StorageError: one line saying what failed and what to do, before any work starts."""
    store = Store(url)
    if probe:
        key, data = f".prodvi-probe-{secrets.token_hex(6)}", b"sb3-prodvi storage probe"
        try:
            _retry("a test write", store.url, lambda: store.fs.pipe_file(store.path(key), data), attempts=2)
            back = _retry("a test read", store.url, lambda: bytes(store.fs.cat_file(store.path(key))), attempts=2)
            _retry("a test delete", store.url, lambda: store.fs.rm(store.path(key)), attempts=2)
        except (FileNotFoundError, FileExistsError) as err:
            raise StorageError(
                f"{store.url}: cannot be used ({type(err).__name__}: {err}); check that the bucket exists and is writable"
            ) from None
        if back != data:
            raise StorageError(f"{store.url}: a test object read back differs from what was written")
    return store


# ---- units: many objects seen whole through one pointer ------------------------------------------------------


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


# ---- leases: one driver per run ------------------------------------------------------------------------------


def owner_id() -> str:
    """Who holds a lease: host, process and a random part (two workers of one process differ)."""
    return f"{socket.gethostname()}:{os.getpid()}:{secrets.token_hex(4)}"


class Lease:
    """A held ``lease.json`` of a run prefix, renewed by a daemon thread until :meth:`release`."""

    def __init__(self, store: Store, owner: str, etag: str) -> None:
        self.store, self.owner, self._etag, self.lost = store, owner, etag, False
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._renew_loop, daemon=True, name="storage-lease")
        self._thread.start()

    def renew(self) -> None:
        """Push the expiry on (conditionally: a lease taken over since is :attr:`lost`)."""
        if self.lost:
            return
        body = _lease_body(self.owner)
        if not self.store.replace(LEASE, body, self._etag):
            self.lost = True
            return
        self._etag = self.store.etag(LEASE) or self._etag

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
