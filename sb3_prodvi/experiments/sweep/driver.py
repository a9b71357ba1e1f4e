"""``prodvi sweep``: tasks x variants x seeds on Ray (local by default, a cluster by ``--address``).

One run is one ``prodvi train --out DIR/runs/<algo>/<task>/<variant>/seed<k>`` (the run protocol
of :mod:`sb3_prodvi.experiments.run.train`: evaluations every ``eval_freq`` steps, checkpoints, ``evaluations.jsonl``), so
``prodvi report DIR`` reads a sweep like any other runs. The sweep is resumable: a run with a
``result.json`` for at least ``--steps`` is skipped, one with a checkpoint is resumed (``--resume``;
a finished run a larger ``--steps`` extends, too), any other starts afresh. Priors are distilled
first, once per (prior, seed, settings), as Ray tasks of their own, so the runs that share a
pretrained encoder (``noaux+prodvi`` and ``backbone+prodvi``) find it in the pretraining cache
instead of racing to build it. Two drivers on one folder share the
work: a worker holds its run's lock (:mod:`sb3_prodvi.experiments.run.lock`) from the look at its state to the end of its
training, and a driver leaves a run another one holds to it, reporting it as running.

Variant names, presets and the plan of runs: :mod:`sb3_prodvi.experiments.sweep.grid`; the sweep's own record (``sweep.json``,
its revision and package versions): :mod:`sb3_prodvi.experiments.sweep.record` (both re-exported here).
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

from sb3_prodvi.experiments.run.lock import beat_file, heartbeat, is_running, run_lock
from sb3_prodvi.experiments.run.storage import is_url
from sb3_prodvi.experiments.run.train import TrainConfig, train_config
from sb3_prodvi.experiments.sweep.errors import SweepRunsFailed
from sb3_prodvi.experiments.sweep.grid import PRESETS, TASK_SETS, RunSpec, parse_variant, plan, run_status, unextendable_steps
from sb3_prodvi.experiments.sweep.progress import kept_name, status_table, unextendable_runs
from sb3_prodvi.experiments.sweep.record import (
    check_node,
    check_revision,
    check_versions,
    read_sweep_file,
    sweep_versions,
    write_sweep_file,
)
from sb3_prodvi.experiments.sweep.schedule import HELD_ELSEWHERE, RaySchedule

__all__ = [
    "HELD_ELSEWHERE",
    "PRESETS",
    "TASK_SETS",
    "RunSpec",
    "check_revision",
    "check_trial_resources",
    "check_versions",
    "failed_message",
    "is_running",
    "parse_variant",
    "plan",
    "read_sweep_file",
    "run_one",
    "run_status",
    "run_sweep",
    "status_table",
    "sweep_versions",
    "unextendable_runs",
    "write_sweep_file",
]


def check_trial_resources(
    address: str | None, cpus_per_trial: float, gpus_per_trial: float, specs: Sequence[RunSpec] = ()
) -> None:
    """Refuse trial resources Ray would reject or never schedule, before Ray starts: a local Ray
    has ``os.cpu_count()`` CPUs, and a trial that reserves no GPU sees none (Ray hides them)."""
    if not cpus_per_trial > 0:
        raise ValueError(f"--cpus-per-trial {cpus_per_trial}: must be positive")
    if not gpus_per_trial >= 0:
        raise ValueError(f"--gpus-per-trial {gpus_per_trial}: must be >= 0")
    if address is None and cpus_per_trial > (os.cpu_count() or 1):
        raise ValueError(
            f"--cpus-per-trial {cpus_per_trial:g}: this machine has {os.cpu_count()} CPUs, so a local "
            "Ray would never start a run"
        )
    gpu_runs = [s for s in specs if str(s.config.device).startswith("cuda")]
    if gpu_runs and gpus_per_trial == 0:
        raise ValueError(
            f"--device {gpu_runs[0].config.device} needs --gpus-per-trial > 0 (Ray hides the GPUs from "
            "a run that reserves none)"
        )


def _keep_aside(out: Path, finished: int) -> Path:
    """Move the run folder and its log beside it (``<kept>`` and ``<kept>.log``), for a rerun from zero."""
    if out.is_symlink():
        raise RuntimeError(
            f"{out} is a symlink; --restart-unextendable moves run folders, not links: move "
            f"{out.resolve()} aside yourself and rerun"
        )
    kept = kept_name(out, finished)
    os.rename(out, kept)
    if (log := out.with_name(f"{out.name}.log")).is_file():
        os.rename(log, kept.with_name(f"{kept.name}.log"))
    return kept


def run_one(
    config: dict[str, Any], threads: int, restart_unextendable: bool = False, expect: dict[str, Any] | None = None
) -> dict[str, Any]:
    """One run of a sweep, as a Ray worker runs it (or in this process): resume a checkpoint, else start afresh.
    ``config``: the run's :class:`TrainConfig` fields (``asdict``; older revisions' names are read too).
    A run that finished at fewer steps and has no checkpoint to extend is refused, or with
    ``restart_unextendable`` moved aside with its log (:func:`_keep_aside`; ``prodvi report`` counts
    whichever of the two has more evaluations and names the other) and rerun from zero.
    ``expect``: the revision and versions the driver checked, refused on a node that differs (:func:`check_node`).
    The sweep driver hands a prior run that starts from zero to a worker once its distillation is in
    the pretraining cache (a resumed run needs none).

    The run's lock (:func:`sb3_prodvi.experiments.run.lock.run_lock`) is held from the look at its state to the end of its
    training; a run another worker holds is left to it: ``{HELD_ELSEWHERE: True, "out": ...}``."""
    import torch

    from sb3_prodvi.experiments.run.train import run_training
    from sb3_prodvi.experiments.sweep.cluster import beats_on  # a dead node's last beat is no live worker's

    check_node(expect)
    torch.set_num_threads(threads)
    cfg = train_config(config)
    if is_url(cfg.out):  # a lease instead of the lock, scratch instead of the folder
        from sb3_prodvi.experiments.sweep.storage_runs import run_one_in_storage

        return run_one_in_storage(cfg, restart_unextendable, HELD_ELSEWHERE)
    out = Path(cfg.out)  # type: ignore[arg-type]
    with run_lock(out) as held:
        # a live heartbeat without the lock: a worker on a filesystem where flock does not reach
        if not held or (run_status(out, cfg.steps) != "done" and beats_on(out)):
            return {HELD_ELSEWHERE: True, "out": str(out)}
        status = run_status(out, cfg.steps)  # under the lock: no other worker changes it now
        if status == "done":
            return json.loads((out / "result.json").read_text())
        if (finished := unextendable_steps(out, cfg.budget)) is not None:
            if not restart_unextendable:
                raise RuntimeError(
                    f"{out} finished at fewer steps than {cfg.steps} and has no checkpoint to extend; "
                    "pass --restart-unextendable to rerun it from zero (its folder is kept beside "
                    "it), or use another --out (its logs are kept)"
                )
            _keep_aside(out, finished)
        if status == "pending" and out.exists():
            shutil.rmtree(out)  # died before its first checkpoint: nothing to keep
        # beside the run folder, not in it: a fresh run needs an empty --out
        with open(out.with_name(f"{out.name}.log"), "a") as log, contextlib.redirect_stdout(log), heartbeat(beat_file(out)):
            return run_training(cfg, progress_bar=False, resume=status == "partial")


def _distill_one(config: dict[str, Any], threads: int, expect: dict[str, Any] | None = None) -> str:
    """Build the run's model once so that its prior is distilled into the pretraining cache
    (``expect``: :func:`run_one`'s)."""
    import torch

    from sb3_prodvi.envs import make_env
    from sb3_prodvi.experiments.run.train import algorithm_class, model_kwargs

    check_node(expect)
    torch.set_num_threads(threads)
    cfg = train_config(config)
    env = make_env(cfg.env_id, seed=cfg.seed)
    try:
        with contextlib.ExitStack() as stack:
            if is_url(cfg.out):  # into <sweep URL>/pretraining_cache/, where the runs look first
                from sb3_prodvi.experiments.sweep.storage_runs import shared_pretraining_cache, sweep_root

                stack.enter_context(shared_pretraining_cache(sweep_root(str(cfg.out))))
            model: Any = algorithm_class(cfg.algo)("MlpPolicy", env, seed=cfg.seed, device=cfg.device, **model_kwargs(cfg))
            return str(model.prior_info["report"].get("cache_path"))  # a ProDVI model (a prior run): its distillation
    finally:
        env.close()


def _run_shipped(*args: Any) -> dict[str, Any]:
    """:func:`run_one` on a node of a cluster with a local ``--out``, its logs returned where the node does not
    see it (:func:`sb3_prodvi.experiments.sweep.shipped.run_shipped`)."""
    from sb3_prodvi.experiments.sweep.shipped import run_shipped

    return run_shipped(run_one, HELD_ELSEWHERE, *args)


def _distill_shipped(*args: Any) -> dict[str, Any]:
    """:func:`_distill_one` on such a cluster, its cache entry returned
    (:func:`sb3_prodvi.experiments.sweep.shipped.distill_shipped`)."""
    from sb3_prodvi.experiments.sweep.shipped import distill_shipped

    return distill_shipped(_distill_one, *args)


def run_sweep(
    specs: list[RunSpec],
    *,
    address: str | None = None,
    cpus_per_trial: float = 1.0,
    gpus_per_trial: float = 0.0,
    progress: bool = True,
    restart_unextendable: bool = False,
    expect: dict[str, Any] | None = None,
) -> dict[str, int]:
    """Run every spec that is not done on Ray; returns the final counts: ``done``, ``running``
    (trained by another driver on the same folder now: left to it, not a failure), ``partial``,
    ``pending``. ``restart_unextendable``, ``expect``: :func:`run_one`'s.

    Ray is started locally (or, with ``address``, connected to) only when there is a run to do,
    and shut down on every way out when this call started it; a Ray the caller initialised stays.
    :raises SweepRunsFailed: naming each failed run, once the others are done.
    """
    from sb3_prodvi._extras import require

    ray = require("ray", "sweep", "prodvi sweep")
    check_trial_resources(address, cpus_per_trial, gpus_per_trial, specs)
    # each seed's variants together, so that a sweep cut short leaves paired comparisons
    todo = sorted((s for s in specs if s.status() != "done"), key=lambda s: (s.config.env_id, s.config.seed))
    # a run another driver trains now is left to it (its lock would turn this driver's worker away anyway)
    elsewhere = {s.out for s in todo if is_running(s.out)}
    todo = [s for s in todo if s.out not in elsewhere]
    failed: list[str] = []
    if todo:
        started = not ray.is_initialized()
        if started and address:  # a cluster: this code shipped to its nodes, one line for a refused connection
            from sb3_prodvi.experiments.run.log import source_revision
            from sb3_prodvi.experiments.sweep.cluster import connect

            connect(ray, address, expect["revision"] if expect else source_revision())
        elif started:  # "local": a new instance of our own, never one found on this machine
            ray.init(address="local", include_dashboard=False, log_to_driver=False, num_cpus=os.cpu_count())
        try:
            with _node_check(address, todo) as check:
                if check is not None:
                    _say_blind_nodes(ray, todo, check)
                failed, held = _run_on_ray(
                    ray,
                    todo,
                    len(specs),
                    cpus_per_trial,
                    gpus_per_trial,
                    progress,
                    lookahead=1 if address else 0,
                    restart_unextendable=restart_unextendable,
                    expect=expect,
                    check=check,
                )
        finally:
            if started:
                ray.shutdown()
        elsewhere |= held
    if failed:
        raise SweepRunsFailed(failed_message(failed, len(todo)))
    counts = dict.fromkeys(("done", "running", "partial", "pending"), 0)
    for s in specs:
        state = s.status()
        counts["running" if state != "done" and s.out in elsewhere else state] += 1
    return counts


def _node_check(address: str | None, todo: list[RunSpec]) -> contextlib.AbstractContextManager[tuple[str, str] | None]:
    """On a cluster with a local ``--out``, the token file that tells a node whether it sees ``--out``
    (:func:`sb3_prodvi.experiments.sweep.shipped.node_check_file`), for the sweep's duration; else None."""
    if not address or not todo or any(is_url(str(s.config.out)) for s in todo):  # a storage URL: every node reaches it
        return contextlib.nullcontext(None)
    from sb3_prodvi.experiments.sweep.shipped import node_check_file

    return node_check_file(todo[0].out.parents[4])  # DIR/runs/<algo>/<task>/<variant>/seed<k>


def _say_blind_nodes(ray: Any, todo: list[RunSpec], check: tuple[str, str]) -> None:
    """One line naming the nodes that do not see ``--out`` now
    (:func:`sb3_prodvi.experiments.sweep.shipped.nodes_without`): their runs send their logs back through
    Ray. Every run on a cluster with a local ``--out`` is given the check, since a node may join later."""
    from sb3_prodvi.experiments.sweep.shipped import SHIPPED_NOTE, nodes_without

    if blind := nodes_without(ray, check):
        nodes = f"node {blind[0]}" if len(blind) == 1 else f"{len(blind)} nodes ({', '.join(blind)})"
        print(SHIPPED_NOTE.format(nodes=nodes, out=todo[0].out.parents[4]), flush=True)


def failed_message(failed: list[str], attempted: int) -> str:
    """:class:`SweepRunsFailed`'s message: how to go on, then a line per failed run."""
    hint = "rerun the same command to resume"
    if any("--restart-unextendable" in line for line in failed):  # rerunning as before refuses them again
        hint += "; a run that names --restart-unextendable needs that flag"
    return f"{len(failed)} of {attempted} runs failed ({hint}):\n" + "\n".join(failed)


def _slots(ray: Any, cpus_per_trial: float, gpus_per_trial: float) -> int:
    """How many runs the Ray cluster holds at once with these reservations (at least 1)."""
    resources = ray.cluster_resources()
    slots = int(resources.get("CPU", 1) // cpus_per_trial)
    if gpus_per_trial > 0:
        slots = min(slots, int(resources.get("GPU", 0) // gpus_per_trial))
    return max(1, slots)


def _run_on_ray(
    ray: Any,
    todo: list[RunSpec],
    total: int,
    cpus_per_trial: float,
    gpus_per_trial: float,
    progress: bool,
    lookahead: int = 0,
    restart_unextendable: bool = False,
    expect: dict[str, Any] | None = None,
    check: tuple[str, str] | None = None,
) -> tuple[list[str], set[Path]]:
    """Run ``todo`` in its order, as many at once as the cluster holds (the order and the distillations:
    :class:`sb3_prodvi.experiments.sweep.schedule.RaySchedule`); returns (each failed run named, the runs
    another driver held).

    On a cluster (``lookahead`` 1) one task more than the slots waits in Ray's queue, so that an
    autoscaler sees the demand for another node, and the slots are counted again at least once a
    minute, so that nodes that join are used. A task whose node dies is retried (``SWEEP.max_retries``
    times) on another. ``check``: a cluster with a local ``--out`` (:func:`_node_check`); a run on a node
    that does not see it sends its logs back through Ray, and every distillation its cache entry
    (:mod:`sb3_prodvi.experiments.sweep.shipped`). A run that finished on a node but whose
    ``result.json`` is not in ``--out`` counts as failed."""
    from sb3_prodvi.experiments.sweep import shipped as shipping
    from sb3_prodvi.hyperparams import SWEEP

    threads = max(1, int(cpus_per_trial))
    options = {"num_cpus": cpus_per_trial, "num_gpus": gpus_per_trial, "max_retries": SWEEP.max_retries}
    shipped = check is not None
    distill = ray.remote(_distill_shipped if shipped else _distill_one).options(**options)
    train = ray.remote(_run_shipped if shipped else run_one).options(**options)

    def submit_train(config: TrainConfig, entry: Any) -> Any:  # shipped: the ref of its cache entry's bytes, or None
        args = (asdict(config), threads, restart_unextendable, expect)
        return train.remote(check, *args, entry) if shipped else train.remote(*args)

    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=total, initial=total - len(todo), desc="sweep runs", unit="run")
    schedule = RaySchedule(
        todo,
        lambda config: distill.remote(asdict(config), threads, expect),
        submit_train,
        keep_distilled=(lambda result: shipping.keep_distilled(ray, result)) if shipped else None,
        keep_finished=_keep_shipped if shipped else None,
        bar=bar,
    )
    while schedule.busy():
        schedule.fill(_slots(ray, cpus_per_trial, gpus_per_trial) + lookahead)
        if not schedule.pending:  # the last runs failed with their distillation
            break
        ready, _ = ray.wait(list(schedule.pending), num_returns=1, timeout=60.0 if lookahead else None)
        if ready:  # else a cluster: count its slots again
            schedule.take(ready[0], ray.get)
    if bar is not None:
        bar.close()
    return schedule.failed + _missing_here(schedule.finished), schedule.held


def _keep_shipped(spec: RunSpec, result: dict[str, Any]) -> None:
    """A run's logs returned by a node that does not see ``--out`` written into it. A run there that had
    finished at fewer steps with no checkpoint to extend (the sweep goes on only with
    ``--restart-unextendable``) was trained from zero in the node's scratch: its old folder is kept beside
    it first, as on a node that sees ``--out``."""
    from sb3_prodvi.experiments.sweep.shipped import write_shipped

    if result["files"] and (finished := unextendable_steps(spec.out, spec.config.budget)) is not None:
        _keep_aside(spec.out, finished)
    write_shipped(spec.out, result["files"])


def _missing_here(finished: list[RunSpec]) -> list[str]:
    """A line per run a worker finished whose ``result.json`` is not in this driver's ``--out`` (a node
    that wrote it where this driver does not see it): never counted done, never an exit 0."""
    return [
        f"{s.out}: finished on a node, but its result.json for {s.config.steps} steps is not in this "
        "driver's --out (does the node share the folder?); rerun the same command to train it again"
        for s in finished
        if s.status() != "done"
    ]
