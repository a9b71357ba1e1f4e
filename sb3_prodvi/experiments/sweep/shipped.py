"""Runs of a sweep on a cluster whose nodes do not all see its local ``--out`` (used by
:mod:`sb3_prodvi.experiments.sweep.driver`).

:func:`nodes_without` finds which alive nodes do not see ``--out``: a token file the driver writes for
the sweep's duration (:func:`node_check_file`), read by a task pinned to each node. Each run reads it
too (:func:`run_shipped`), so a node that joins later is checked as well: on a node that does not see
``--out`` the run trains in node-local scratch and its logs come back through Ray's object store to
the driver, which writes them into its ``--out`` (:func:`write_shipped`). The pretraining cache entry a
distillation makes comes back the same way (:func:`distill_shipped`) into the driver's cache and goes
to the runs that need it, whichever node they land on. Checkpoints stay on the nodes, so a lost node
restarts its runs from zero (a retry on the same node resumes from its scratch checkpoint).
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import secrets
import shutil
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

__all__ = [
    "SHIPPED_NOTE",
    "distill_shipped",
    "keep_distilled",
    "node_check_file",
    "nodes_without",
    "run_shipped",
    "write_cache_entry",
    "write_shipped",
]

#: the one line a sweep prints when its runs' logs come back through Ray
SHIPPED_NOTE = (
    "{nodes} of the cluster do not see {out}: a run there trains in node-local scratch and its logs and "
    "results come back to {out} through Ray; checkpoints stay on the nodes, so a lost node restarts its "
    "runs from zero"
)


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
