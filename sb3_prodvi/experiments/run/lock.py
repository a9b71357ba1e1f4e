"""Who trains a sweep's run now: a per-run lock, and a heartbeat for the progress view.

Beside each run folder ``<run>`` (not in it: a fresh run needs an empty folder):

* ``<run>.lock``: a sweep worker holds an exclusive ``flock`` on it for as long as it decides
  about and trains the run (:func:`run_lock`). Two drivers on one ``--out`` therefore never train
  one run twice, and the check of a run's state and the training that follows are one step. The
  kernel drops the lock when its process dies, however it dies, so a killed sweep never blocks
  the next. The file itself stays (removing it would let two processes lock different files).
* ``<run>.running``: the heartbeat, ``{"host", "pid", "time"}`` touched every
  ``PROTOCOL.heartbeat_s`` seconds while the run trains (:func:`heartbeat`), read by :func:`is_running`
  for ``--status``, which must not take the lock (a probe could make a worker skip its run).

``flock`` works across hosts on a shared filesystem that supports it (NFSv4, most cluster
filesystems); where it does not, the heartbeat still keeps a second driver off a run.
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path

from sb3_prodvi.hyperparams import PROTOCOL

__all__ = ["beat_file", "heartbeat", "is_running", "lock_file", "run_lock"]


def lock_file(run_dir: Path) -> Path:
    """``<run>.lock`` beside the run folder."""
    return Path(run_dir).with_name(f"{Path(run_dir).name}.lock")


def beat_file(run_dir: Path) -> Path:
    """``<run>.running`` beside the run folder."""
    return Path(run_dir).with_name(f"{Path(run_dir).name}.running")


@contextlib.contextmanager
def run_lock(run_dir: Path) -> Iterator[bool]:
    """Hold the run's lock while the body runs; yields ``True``, or ``False`` at once (no wait)
    when another process holds it, i.e. another driver's worker is deciding about or training it."""
    import fcntl

    path = lock_file(run_dir)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            held = False
        else:
            held = True
        try:
            yield held
        finally:
            if held:
                fcntl.flock(fd, fcntl.LOCK_UN)
    finally:
        os.close(fd)


@contextlib.contextmanager
def heartbeat(path: Path, every: float = PROTOCOL.heartbeat_s) -> Iterator[None]:
    """Touch ``path`` every ``every`` seconds while the body runs, and remove it afterwards.

    ``--status`` calls a run ``running`` while the file is fresh (and, on the same host, its
    process alive); a killed run stops touching it. A shared filesystem is all a cluster needs.
    """
    stop = threading.Event()

    def touch() -> None:
        path.write_text(json.dumps({"host": socket.gethostname(), "pid": os.getpid(), "time": time.time()}))

    def beat() -> None:
        while not stop.wait(every):
            touch()

    touch()  # before the body starts: the run is "running" from its first moment
    thread = threading.Thread(target=beat, daemon=True, name="sweep-heartbeat")
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join()
        path.unlink(missing_ok=True)


def is_running(run_dir: Path, stale_after: float = PROTOCOL.stale_after_beats * PROTOCOL.heartbeat_s) -> bool:
    """A sweep worker is training this run now: its heartbeat file is fresh and, on this host,
    its process is alive (a worker killed a moment ago does not block a restarted sweep)."""
    beat = beat_file(run_dir)
    try:
        if time.time() - beat.stat().st_mtime >= stale_after:
            return False
        info = json.loads(beat.read_text())
    except (FileNotFoundError, ValueError):
        return False
    if not isinstance(info, dict):
        return False
    if info.get("host") != socket.gethostname():
        return True  # another host of the cluster: the fresh file is all we can know
    try:
        os.kill(int(info["pid"]), 0)
    except (ProcessLookupError, KeyError, TypeError, ValueError):
        return False
    except PermissionError:
        return True  # alive, another user's
    return True
