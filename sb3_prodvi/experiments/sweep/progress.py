"""A sweep's progress view (``prodvi sweep --status`` and the line after a sweep): its runs counted by
state, each run not done with its last evaluated step, and the runs that finished short with no
checkpoint to extend (what ``--restart-unextendable`` does to them)."""

from __future__ import annotations

import os
from pathlib import Path

from sb3_prodvi.experiments.sweep.grid import RunSpec, unextendable_steps

__all__ = ["kept_name", "status_table", "unextendable_runs"]


def _last_step(run_dir: Path) -> int:
    from sb3_prodvi.experiments.run.log import read_evaluations

    evals = read_evaluations(run_dir)
    return evals[-1]["step"] if evals else 0


def status_table(specs: list[RunSpec], restart_unextendable: bool = False) -> str:
    """The progress view: counts (done / running / partial, i.e. a checkpoint to resume / left), then one
    line per run that is not done with the step of its last evaluation. A run that finished at fewer
    steps with no checkpoint to extend says what ``--restart-unextendable`` does to it; with
    ``restart_unextendable`` (``--status`` with the flag: a preview), that the same command without
    ``--status`` does it."""
    states = [(s, s.status()) for s in specs]
    states = [(s, "running" if st != "done" and s.running() else st) for s, st in states]
    counts = {k: sum(st == k for _, st in states) for k in ("done", "running", "partial", "pending")}
    lines = [
        f"{counts['done']} done, {counts['running']} running, {counts['partial']} partial (to resume), "
        f"{counts['pending']} left of {len(specs)} runs"
    ]
    who = "this command without --status" if restart_unextendable else "--restart-unextendable"
    for s, st in states:
        if st != "done":
            lines.append(
                f"  {st:8s} {s.config.env_id} {s.variant} seed {s.config.seed}: step {_last_step(s.out)} of {s.config.steps}"
            )
            if st == "pending" and (finished := unextendable_steps(s.out, s.config.budget)) is not None:
                kept = f"{s.url.rsplit('/', 1)[-1]}.finished-{finished}" if s.url else kept_name(s.out, finished).name
                lines[-1] += (
                    f", finished at {finished} with no checkpoint to extend: {who} reruns it from "
                    f"zero (its folder is kept as {kept})"
                )
    return "\n".join(lines)


def kept_name(out: Path, finished: int) -> Path:
    """Where ``--restart-unextendable`` keeps a run that finished at ``finished`` steps: beside it, a free name."""
    kept, n = out.with_name(f"{out.name}.finished-{finished}"), 1
    while os.path.lexists(kept) or os.path.lexists(kept.with_name(f"{kept.name}.log")):  # a dangling link too
        n += 1
        kept = out.with_name(f"{out.name}.finished-{finished}-{n}")
    return kept


def unextendable_runs(specs: list[RunSpec]) -> list[str]:
    """A line per run that finished at fewer steps than planned and has no checkpoint to extend."""
    return [
        f"{s.out} (finished at {n} of {s.config.steps})"
        for s in specs
        if (n := unextendable_steps(s.out, s.config.budget)) is not None
    ]
