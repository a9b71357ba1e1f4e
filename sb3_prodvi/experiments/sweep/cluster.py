"""A sweep on a Ray cluster (``prodvi sweep --address``): the connection, the code its nodes run, and
runs on nodes that do not see the sweep's folder. Used by :mod:`sb3_prodvi.experiments.sweep.driver`.

* :func:`connect`: ``ray.init`` to the cluster with one line for what goes wrong (nothing listens
  at the address; this machine's Ray token missing or not the cluster's), never a traceback.
* The code: the driver ships its ``sb3_prodvi`` (with the shipped data, as a wheel lays it out) to
  every node with Ray's ``runtime_env`` (``py_modules``), so a node with only the dependencies
  installed runs the sweep's revision. The copy is named by its content hash
  (:func:`sb3_prodvi.experiments.run.log.package_hash`), and a node whose copy has the driver's hash
  records the driver's revision (``$PRODVI_SOURCE_REVISION``); the versions of the dependencies are
  still each node's own, checked by :func:`sb3_prodvi.experiments.sweep.record.check_node`.
* :func:`nodes_without`: which alive nodes do not see a local ``--out`` (a token file the driver
  writes for the sweep's duration, :func:`node_check_file`, read by a task pinned to each node). Each
  run reads it too (:func:`run_shipped`), so a node that joins later is checked as well: on a node
  that does not see ``--out`` the run trains in node-local scratch and its logs come back through
  Ray's object store to the driver, which writes them into its ``--out`` (:func:`write_shipped`).
  The pretraining cache entry a distillation makes comes back the same way (:func:`distill_shipped`)
  into the driver's cache and goes to the runs that need it, whichever node they land on. Checkpoints
  stay on the nodes, so a lost node restarts its runs from zero (a retry on the same node resumes
  from its scratch checkpoint).
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import re
import secrets
import shutil
import socket
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

__all__ = [
    "SHIPPED_NOTE",
    "beats_on",
    "connect",
    "distill_shipped",
    "keep_distilled",
    "node_check_file",
    "nodes_without",
    "run_shipped",
    "shipped_code",
    "write_cache_entry",
    "write_shipped",
]

#: the one line a sweep prints when its runs' logs come back through Ray
SHIPPED_NOTE = (
    "{nodes} of the cluster do not see {out}: a run there trains in node-local scratch and its logs and "
    "results come back to {out} through Ray; checkpoints stay on the nodes, so a lost node restarts its "
    "runs from zero"
)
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


def _sees(path: str, content: str) -> bool:
    try:
        return Path(path).read_text() == content
    except OSError:
        return False


@contextlib.contextmanager
def node_check_file(out: Path) -> Iterator[tuple[str, str]]:
    """A token file in ``out`` for the sweep's duration, ``(its path, its content)``: a task reads it to
    know whether its node sees ``out`` (:func:`nodes_without` at the start, :func:`run_shipped` for each
    run, so that a node joining later is checked too)."""
    out.mkdir(parents=True, exist_ok=True)
    token, content = out / f".node-check-{secrets.token_hex(8)}", secrets.token_hex(16)
    token.write_text(content)
    try:
        yield str(token), content
    finally:
        token.unlink(missing_ok=True)


def nodes_without(ray: Any, check: tuple[str, str], timeout: float = 600.0) -> list[str]:
    """The alive nodes that do not see the token file ``check`` (:func:`node_check_file`), as
    ``<ip> (<node id[:8]>)``, found by a task pinned to each; a node that does not answer within
    ``timeout`` counts as one that does not see it."""
    from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

    sees = ray.remote(_sees)
    refs = {}
    for node in ray.nodes():
        if node.get("Alive"):
            name = f"{node.get('NodeManagerAddress')} ({node['NodeID'][:8]})"
            strategy = NodeAffinitySchedulingStrategy(node["NodeID"], soft=False)
            refs[name] = sees.options(num_cpus=0, scheduling_strategy=strategy, max_retries=0).remote(*check)
    ready, _ = ray.wait(list(refs.values()), num_returns=len(refs), timeout=timeout)
    missing = []
    for name, ref in refs.items():
        try:
            seen = ref in ready and bool(ray.get(ref))
        except Exception:  # the node died meanwhile: it saw nothing
            seen = False
        if not seen:
            missing.append(name)
    return missing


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


def _scratch(out: str) -> Path:
    """Where a node trains the run of the driver's folder ``out``: ``$PRODVI_SCRATCH`` (else
    ``~/.cache/sb3_prodvi/scratch``)``/shipped/<hash of out>/<its name>`` (the name kept: its log is beside it)."""
    base = os.environ.get("PRODVI_SCRATCH")
    root = Path(base).expanduser() if base else Path.home() / ".cache" / "sb3_prodvi" / "scratch"
    return root / "shipped" / hashlib.sha256(out.encode()).hexdigest()[:16] / Path(out).name


#: the files of a run folder that come back to the driver (its logs and results, not its checkpoints)
_SHIPPED_SUFFIXES = (".json", ".jsonl", ".csv")


def _pack(run: Path) -> dict[str, bytes]:
    """The run folder's logs and results, ``{path relative to the run's parent: bytes}``, with its ``.log``."""
    files = {}
    for path in sorted(run.rglob("*")):
        rel = path.relative_to(run)
        if path.is_file() and not path.is_symlink() and path.suffix in _SHIPPED_SUFFIXES and rel.parts[0] != "checkpoints":
            files[f"{run.name}/{rel.as_posix()}"] = path.read_bytes()
    log = run.with_name(f"{run.name}.log")
    if log.is_file():
        files[log.name] = log.read_bytes()
    return files


def write_cache_entry(name: str, data: bytes, cache: Path | None = None) -> Path:
    """A pretraining cache entry written whole into ``cache`` (default: this process's cache), unless it has it."""
    from sb3_prodvi.distill.cache import default_cache_dir

    path = (cache or default_cache_dir()) / Path(name).name
    if not path.is_file():
        path.parent.mkdir(parents=True, exist_ok=True)
        _write_bytes(path, data)
    return path


def run_shipped(
    run_one: Callable[..., dict[str, Any]],
    held_key: str,
    check: tuple[str, str],
    config: dict[str, Any],
    threads: int,
    restart_unextendable: bool = False,
    expect: dict[str, Any] | None = None,
    cache_entries: dict[str, bytes] | None = None,
) -> dict[str, Any]:
    """``run_one`` (:func:`sb3_prodvi.experiments.sweep.driver.run_one`) on a cluster node, with
    ``cache_entries`` (the distillation it needs, ``{file name: bytes}``) put in this node's pretraining
    cache first. A node that sees the driver's folder (the token file ``check``, :func:`node_check_file`)
    trains the run there; one that does not trains it in scratch (:func:`_scratch`) and returns its logs.
    Returns ``{"result", "files" (:func:`_pack`; empty where the node sees the folder), "node"}``, or
    ``run_one``'s answer for a run held elsewhere (``held_key`` set)."""
    import platform

    for name, data in (cache_entries or {}).items():
        write_cache_entry(name, data)
    if _sees(*check):
        result = run_one(config, threads, restart_unextendable, expect)
        return result if result.get(held_key) else {"result": result, "files": {}, "node": platform.node()}
    scratch = _scratch(str(config["out"]))
    scratch.parent.mkdir(parents=True, exist_ok=True)
    result = run_one({**config, "out": str(scratch)}, threads, restart_unextendable, expect)
    if result.get(held_key):
        return result
    files = _pack(scratch)
    _drop_checkpoints(scratch)
    return {"result": result, "files": files, "node": platform.node()}


def _drop_checkpoints(run: Path) -> None:
    """A finished run's checkpoints off the node's scratch (its replay buffer is most of it). Its logs
    stay: Ray's retry of a task whose answer the driver never got finds the run done and sends them
    again. The driver's ``--out`` holds no checkpoint of such a run, so none could extend it."""
    from sb3_prodvi.experiments.run.checkpoint import CURRENT, FOLDERS, LINKED

    for name in (CURRENT, *LINKED):
        if os.path.islink(run / name):
            os.unlink(run / name)
    shutil.rmtree(run / FOLDERS, ignore_errors=True)


def distill_shipped(
    distill_one: Callable[..., str], config: dict[str, Any], threads: int, expect: dict[str, Any] | None = None
) -> dict[str, Any]:
    """``distill_one`` (the driver's distillation task) on such a node: ``{"cache_path" (the node's),
    "name", "data"}``, the entry's bytes for the driver's cache and the runs (empty without one)."""
    cache_path = distill_one(config, threads, expect)
    path = Path(cache_path)
    data = path.read_bytes() if cache_path not in ("", "None") and path.is_file() else b""
    return {"cache_path": cache_path, "name": path.name, "data": data}


def keep_distilled(ray: Any, shipped: dict[str, Any]) -> Any:
    """A distillation's returned entry (:func:`distill_shipped`) written into this driver's cache; returns
    the object ref of ``{file name: bytes}`` (empty without an entry) that the runs needing it get."""
    if not shipped["data"]:
        return ray.put({})
    write_cache_entry(shipped["name"], shipped["data"])
    return ray.put({shipped["name"]: shipped["data"]})


def _write_bytes(path: Path, data: bytes) -> None:
    from sb3_prodvi.experiments.run.atomic import atomic_write

    def write(tmp: Path) -> None:
        tmp.write_bytes(data)

    atomic_write(path, write)


def write_shipped(run_out: Path, files: dict[str, bytes]) -> None:
    """Write a run's returned files (:func:`_pack`) beside and into ``run_out``, each whole, ``result.json`` last
    (a run counts as done only once every other file is in place)."""
    parent = run_out.parent
    last = f"{run_out.name}/result.json"
    for rel in sorted(files, key=lambda r: r == last):
        target = parent / rel
        if not target.resolve().is_relative_to(parent.resolve()):
            raise ValueError(f"{rel}: a returned file outside {parent}")
        target.parent.mkdir(parents=True, exist_ok=True)
        _write_bytes(target, files[rel])
