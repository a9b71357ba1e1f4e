"""The filesystem under a storage URL (``s3://bucket/prefix``, ``gs://...``, any that fsspec knows), each operation retried.

The one module that knows fsspec (the ``[cloud]`` extra: ``fsspec``, ``s3fs``, ``gcsfs``, imported
lazily); the rest of the code reaches it through :mod:`sb3_prodvi.experiments.run.storage`. A local
path (an NFS mount too) never comes here: it keeps the local layout of
:mod:`sb3_prodvi.experiments.run.checkpoint`.

Credentials come from where the store's own library looks (for S3: ``AWS_ACCESS_KEY_ID`` /
``AWS_SECRET_ACCESS_KEY``, ``~/.aws``, an instance role); an endpoint other than AWS (MinIO, a
test server) from ``AWS_ENDPOINT_URL``, which botocore reads. Nothing here writes them anywhere,
and a URL that carries them (``s3://KEY:SECRET@bucket``) is refused.

Each operation is retried with bounded backoff (:data:`sb3_prodvi.hyperparams.STORAGE`); a store that
stays down ends in :class:`StorageError`, one line, with the last committed unit intact. Conditional
writes (:meth:`Store.create`, :meth:`Store.replace`) are what a lease is built on
(:mod:`sb3_prodvi.experiments.run.lease`).
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import random
import secrets
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

from sb3_prodvi.hyperparams import STORAGE

__all__ = ["StorageError", "Store", "is_url", "join", "open_store", "sha256_bytes"]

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
        scheme, _, rest = str(url).partition("://")
        if not rest.strip("/"):
            raise StorageError(f"{url}: a storage URL names a bucket or a path after {scheme or 'its scheme'}://")
        self.url = str(url).rstrip("/")
        self.protocol = scheme
        netloc = rest.split("/", 1)[0]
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
        """Conditional writes hold across processes on this store (see :data:`_CONDITIONAL`). An S3 endpoint
        is asked once per process and bucket (:meth:`_honours_conditions`): an S3-compatible server that
        ignores ``If-None-Match`` / ``If-Match`` would let two drivers both take a lease."""
        if self.protocol not in _CONDITIONAL:
            return False
        if self.protocol == "memory":
            return True
        # the endpoint the client talks to: fsspec's config (FSSPEC_S3_ENDPOINT_URL) or botocore's variables
        endpoint = getattr(self.fs, "endpoint_url", None) or os.environ.get(
            "AWS_ENDPOINT_URL_S3", os.environ.get("AWS_ENDPOINT_URL", "")
        )
        key = (f"{self.protocol}:{endpoint}", self.root.split("/", 1)[0])
        if key not in _HONOURS:
            _HONOURS[key] = self._honours_conditions()
        return _HONOURS[key]

    def _honours_conditions(self) -> bool:
        """Whether the server refuses a second create of one object and a write with a stale ETag."""
        probe = f".prodvi-conditional-probe-{secrets.token_hex(6)}"
        try:
            if not self.create(probe, b"1"):
                return False
            etag = self.etag(probe) or ""
            honoured = not self.create(probe, b"2") and not self.replace(probe, b"3", f'"{"0" * 32}"')
            return honoured and self.etag(probe) == etag
        except StorageError:  # e.g. 501 Not Implemented
            return False
        finally:
            with contextlib.suppress(StorageError):
                self.delete([probe])


_MEMORY_LOCK = threading.Lock()
_HONOURS: dict[tuple[str, str], bool] = {}  # ("protocol:endpoint", bucket) -> conditional writes honoured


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
