"""A sweep on a Ray cluster (``prodvi sweep --address``): the connection and the code its nodes run.
Used by :mod:`sb3_prodvi.experiments.sweep.driver`; runs on nodes that do not see a local ``--out``:
:mod:`sb3_prodvi.experiments.sweep.shipped`.

* :func:`connect`: ``ray.init`` to the cluster with one line for what goes wrong (nothing listens
  at the address; this machine is no node of it; this machine's Ray token missing or not the
  cluster's), never a traceback.
* The code: the driver ships its ``sb3_prodvi`` (with the shipped data, as a wheel lays it out) to
  every node with Ray's ``runtime_env`` (``py_modules``), so a node with only the dependencies
  installed runs the sweep's revision. The copy is named by its content hash
  (:func:`sb3_prodvi.experiments.run.log.package_hash`), and a node whose copy has the driver's hash
  records the driver's revision (``$PRODVI_SOURCE_REVISION``); the versions of the dependencies are
  still each node's own, checked by :func:`sb3_prodvi.experiments.sweep.record.check_node`.
* :func:`beats_on`: whether a run's heartbeat written on another host is a live worker's.
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import socket
import tempfile
from pathlib import Path
from typing import Any

__all__ = ["beats_on", "connect", "shipped_code"]

_DEFAULT_GCS_PORT = 6379  # Ray's default port of the head's GCS
_DEFAULT_CLIENT_PORT = 10001  # Ray's default port of its Ray Client server


def _token_hint() -> str:
    """What to do about the Ray token, and where this machine's comes from now."""
    if os.environ.get("RAY_AUTH_TOKEN"):
        have = "this machine's token (from $RAY_AUTH_TOKEN) is not the cluster's"
    elif (path := os.environ.get("RAY_AUTH_TOKEN_PATH")) and Path(path).expanduser().is_file():
        have = f"this machine's token ({path}, from $RAY_AUTH_TOKEN_PATH) is not the cluster's"
    elif not os.environ.get("RAY_AUTH_TOKEN_PATH") and (Path.home() / ".ray" / "auth_token").is_file():
        have = f"this machine's token ({Path.home() / '.ray' / 'auth_token'}) is not the cluster's"
    else:
        have = "this machine has no Ray token"
    return (
        f"the cluster refused the connection ({have}): copy the token `ray get-auth-token` prints on the head "
        "to ~/.ray/auth_token here, or to a file that RAY_AUTH_TOKEN_PATH names, or set RAY_AUTH_TOKEN"
    )


def _gcs_endpoint(address: str) -> tuple[str, int] | None:
    """(host, port) of a ``host[:port]`` or ``ray://host[:port]`` address (Ray Client: its server's port,
    10001 by default); None for one Ray resolves itself (``auto``) or another scheme."""
    client = address.startswith("ray://")
    if client:
        address = address[len("ray://") :]
    if "://" in address or address in ("auto", "local"):
        return None
    m = re.fullmatch(r"\[?(?P<host>[^\]]+?)\]?(?::(?P<port>\d+))?", address.strip())
    if m is None:
        return None
    return m["host"], int(m["port"] or (_DEFAULT_CLIENT_PORT if client else _DEFAULT_GCS_PORT))


def _is_a_node_of(port: int) -> bool | None:
    """Whether a raylet on this machine belongs to a cluster whose GCS listens on ``port`` (a driver given
    ``HOST:PORT`` must run on a node; Ray waits a minute and more before it says it found none). None when
    Ray's process scan is unavailable."""
    try:
        from ray._private.services import find_gcs_addresses
    except ImportError:
        return None
    try:
        found = find_gcs_addresses()
    except Exception:
        return None
    return any(str(a).rsplit(":", 1)[-1] == str(port) for a in found)


def _probe(address: str) -> None:
    """Refuse, at once, an address where nothing listens (Ray itself would wait minutes)."""
    from sb3_prodvi.hyperparams import SWEEP

    endpoint = _gcs_endpoint(address)
    if endpoint is None:
        return
    try:
        with socket.create_connection(endpoint, timeout=SWEEP.connect_timeout_s):
            pass
    except OSError as err:
        raise ValueError(
            f"--address {address}: nothing answers there ({err.strerror or err}); start the head "
            "with `ray start --head --port PORT` and pass its HOST:PORT"
        ) from None
    if not address.startswith("ray://") and _is_a_node_of(endpoint[1]) is False:
        raise ValueError(
            f"--address {address}: this machine is not a node of that cluster (a driver given HOST:PORT runs on "
            f"one): run prodvi sweep on the head (ssh, or `ray attach` for `ray up`), or use Ray Client from here, "
            f"--address ray://{endpoint[0]}:{_DEFAULT_CLIENT_PORT}"
        )


def shipped_code(revision: str | None) -> tuple[dict[str, Any], Path]:
    """(the ``runtime_env`` that ships this ``sb3_prodvi`` to the nodes, the staging folder to remove
    once Ray has uploaded it): the package with its data inside ``_data/``, as a wheel holds it."""
    import sb3_prodvi
    from sb3_prodvi._data import NAMES, data_dir
    from sb3_prodvi.experiments.run.log import package_hash

    staging = Path(tempfile.mkdtemp(prefix="prodvi-ship-"))
    package = staging / "sb3_prodvi"
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    shutil.copytree(Path(sb3_prodvi.__file__).parent, package, ignore=ignore)
    for name in NAMES:
        if not (package / "_data" / name).is_dir():  # a source checkout keeps them at its top level
            shutil.copytree(data_dir(name), package / "_data" / name, ignore=ignore)
    env_vars = {"PRODVI_SOURCE_HASH": package_hash(package)}
    if revision:
        env_vars["PRODVI_SOURCE_REVISION"] = revision
    return {"py_modules": [str(package)], "env_vars": env_vars}, staging


def _is_auth_error(err: BaseException) -> bool:
    with contextlib.suppress(ImportError):
        from ray.exceptions import AuthenticationError

        if isinstance(err, AuthenticationError):
            return True
    text = str(err).lower()
    return "authentication" in text or "auth token" in text or "unauthenticated" in text


@contextlib.contextmanager
def _stderr_kept_unless_failed() -> Any:
    """File descriptor 2 into a temporary file while the body runs: written back to stderr when the
    body succeeds, dropped when it raises (its one-line error says it all)."""
    import sys

    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as caught:
        os.dup2(caught.fileno(), 2)
        failed = True
        try:
            yield
            failed = False
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
            if not failed:
                caught.seek(0)
                sys.stderr.write(caught.read().decode(errors="replace"))
                sys.stderr.flush()


def connect(ray: Any, address: str, revision: str | None) -> None:
    """``ray.init`` to the cluster at ``address``, shipping this code (:func:`shipped_code`).

    :raises ValueError: one line saying what to do, for an address where nothing listens, a missing
        or wrong token, or another refused connection."""
    _probe(address)
    runtime_env, staging = shipped_code(revision)
    here = os.getcwd()
    try:
        # Ray puts the driver's working folder first on its workers' path: a checkout there would shadow
        # the shipped copy on a node that has one at the same path (this machine's nodes, for one)
        os.chdir(staging)
        with _stderr_kept_unless_failed():  # Ray's own lines about a refused connection (C++ too) are not ours
            ray.init(address=address, include_dashboard=False, log_to_driver=False, runtime_env=runtime_env)
    except Exception as err:
        with contextlib.suppress(Exception):
            ray.shutdown()
        if _is_auth_error(err):
            raise ValueError(f"--address {address}: {_token_hint()}") from None
        last = (str(err).strip().splitlines() or [type(err).__name__])[-1]
        if isinstance(err, (ConnectionError, TimeoutError)):
            raise ValueError(f"--address {address}: Ray could not connect ({last})") from None
        raise ValueError(f"--address {address}: Ray refused the connection ({type(err).__name__}: {last})") from None
    finally:
        os.chdir(here)
        shutil.rmtree(staging, ignore_errors=True)


def beats_on(run_dir: Path, period: float | None = None) -> bool:
    """Whether the run's fresh heartbeat (:func:`sb3_prodvi.experiments.run.lock.is_running`) is a live
    worker's. One written on another host may be a worker that died a moment ago with its node (and
    this task Ray's retry of it, holding the lock the dead one dropped): it must beat again within one
    and a half heartbeat ``period`` (default: the lock's) to count as live."""
    import inspect
    import json
    import time

    from sb3_prodvi.experiments.run.lock import beat_file, heartbeat, is_running

    if not is_running(run_dir):
        return False
    beat = beat_file(run_dir)
    try:
        host, before = json.loads(beat.read_text()).get("host"), beat.stat().st_mtime
    except (OSError, ValueError, AttributeError):
        return False
    if host == socket.gethostname():
        return True  # is_running found its process alive
    period = period if period is not None else float(inspect.signature(heartbeat).parameters["every"].default)
    deadline = time.monotonic() + 1.5 * period
    while time.monotonic() < deadline:
        time.sleep(min(1.0, period / 4))
        try:
            if beat.stat().st_mtime != before:
                return True
        except FileNotFoundError:
            return False
    return False
