"""A real S3 server on 127.0.0.1 (moto's server mode) and a filesystem whose writes fail on demand (the
storage tests' fixtures built on them are in conftest.py)."""

from __future__ import annotations

import contextlib
import logging
import socket
import uuid
from collections.abc import Callable, Iterator

import pytest

# distinctive strings: a test greps every written object for them
ACCESS_KEY, SECRET_KEY = "AKIAPRODVITESTKEY0042", "prodvi-test-secret-Zq9xWv7Lk3"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextlib.contextmanager
def moto_server(port: int | None = None) -> Iterator[tuple[object, str]]:
    """A moto S3 server thread on 127.0.0.1 (its buckets live in this process: a server started again
    on the same port sees them); yields (server, endpoint URL)."""
    moto = pytest.importorskip("moto.server")
    logging.getLogger("werkzeug").setLevel(logging.ERROR)  # its request lines would mix into the CLI's stderr
    server = moto.ThreadedMotoServer(ip_address="127.0.0.1", port=port or free_port(), verbose=False)
    server.start()
    host, bound = server.get_host_and_port()
    try:
        yield server, f"http://{host}:{bound}"
    finally:
        with contextlib.suppress(Exception):
            server.stop()


def s3_env(monkeypatch: pytest.MonkeyPatch, endpoint: str) -> None:
    """The standard places a user gives S3 credentials and an endpoint: the environment."""
    for key, value in {
        "AWS_ACCESS_KEY_ID": ACCESS_KEY,
        "AWS_SECRET_ACCESS_KEY": SECRET_KEY,
        "AWS_ENDPOINT_URL": endpoint,
        "AWS_DEFAULT_REGION": "us-east-1",
        "AWS_MAX_ATTEMPTS": "1",
        "AWS_RETRY_MODE": "standard",
    }.items():
        monkeypatch.setenv(key, value)


def new_bucket() -> str:
    """A fresh bucket on the moto server named by the environment."""
    import s3fs

    name = f"prodvi-{uuid.uuid4().hex[:10]}"
    s3fs.S3FileSystem(skip_instance_cache=True).mkdir(name)
    return name


def flaky_filesystem() -> type:
    """``flaky://``: an in-memory filesystem whose writes raise ``ConnectionError`` while ``FAIL(path)`` says so
    (a storage server that stops mid-upload). It has no conditional write a lease could use."""
    import fsspec
    from fsspec.implementations.memory import MemoryFileSystem

    class FlakyFileSystem(MemoryFileSystem):
        protocol = ("flaky",)
        store: dict = {}  # noqa: RUF012 (fsspec's own layout: a class-level store)
        pseudo_dirs = [""]  # noqa: RUF012
        FAIL: Callable[[str], bool] | None = None
        writes = 0

        @classmethod
        def _strip_protocol(cls, path):  # type: ignore[no-untyped-def]
            path = str(path)
            return super()._strip_protocol("memory://" + path[len("flaky://") :] if path.startswith("flaky://") else path)

        def _maybe_fail(self, path: str) -> None:
            type(self).writes += 1
            if type(self).FAIL is not None and type(self).FAIL(path):
                raise ConnectionError(f"injected: the server went away writing {path}")

        def put_file(self, lpath, rpath, *args, **kwargs):  # type: ignore[no-untyped-def]
            self._maybe_fail(rpath)
            return super().put_file(lpath, rpath, *args, **kwargs)

        def pipe_file(self, path, value, *args, **kwargs):  # type: ignore[no-untyped-def]
            self._maybe_fail(path)
            return super().pipe_file(path, value, *args, **kwargs)

    fsspec.register_implementation("flaky", FlakyFileSystem, clobber=True)
    return FlakyFileSystem


def folder_of(tmp_path, **files):
    """``tmp_path`` holding ``files`` ({relative name: text})."""
    for name, text in files.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text)
    return tmp_path
