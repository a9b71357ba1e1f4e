"""The order in which a sweep hands its runs to Ray, one step per method (the sweep driver's ``_run_on_ray`` drives it).

Only a free slot gets a task, so runs start in the sweep's order (each seed's variants together): given all
at once, Ray would start a prior run only after every run that waited for nothing. A prior run that starts
from zero first gets its distillation, one task per distillation key (``noaux+prodvi`` and
``backbone+prodvi`` of a seed share it); the runs behind it may take the other slots meanwhile. A failed
distillation fails the runs that need it, each named.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from sb3_prodvi.experiments.run.train import TrainConfig
from sb3_prodvi.experiments.sweep.grid import RunSpec

#: The key of a worker's answer for a run another worker holds (left to it, not a failure).
HELD_ELSEWHERE = "held_elsewhere"


def distill_key(cfg: TrainConfig) -> tuple:
    """What one distillation is shared by: the runs with the same key find it in the pretraining cache."""
    return (cfg.env_id, cfg.prior_k, cfg.prior_path, cfg.seed, cfg.n_synthetic, cfg.shrink_alpha, cfg.hidden_dim, cfg.device)


def failure_line(out: Path, exc: Exception) -> str:
    """One line naming a failed run and the last line of its error."""
    return f"{out}: {type(exc).__name__}: {(str(exc).strip().splitlines() or [repr(exc)])[-1]}"


class RaySchedule:
    """The state of one sweep on Ray: the runs still queued, the tasks in flight, the distillations done
    (or failed), and what came back (failed runs named, runs held by another driver, runs finished).

    ``submit_distill(config)`` / ``submit_train(config, cache_entry)`` start a task and return its ref;
    ``keep_distilled(result)`` / ``keep_finished(spec, result)`` take a task's answer in (``shipped``
    sweeps: the cache entry's bytes and the run's logs come back through Ray)."""

    def __init__(
        self,
        todo: list[RunSpec],
        submit_distill: Any,
        submit_train: Any,
        keep_distilled: Any = None,
        keep_finished: Any = None,
        bar: Any = None,
    ) -> None:
        self.queue = list(todo)
        self.submit_distill, self.submit_train = submit_distill, submit_train
        self.keep_distilled, self.keep_finished, self.bar = keep_distilled, keep_finished, bar
        self.distilled: dict[tuple, Any] = {}  # key -> its cache path (or shipped entry), or the exception it failed with
        self.distilling: set[tuple] = set()
        self.pending: dict[Any, tuple[str, Any]] = {}  # ref -> ("train", spec) or ("distill", key)
        self.failed: list[str] = []
        self.held: set[Path] = set()
        self.finished: list[RunSpec] = []

    def busy(self) -> bool:
        """Runs queued or tasks in flight."""
        return bool(self.queue or self.pending)

    def _next(self) -> tuple[str, tuple | None, RunSpec] | None:
        """("distill", key, run) for a distillation to start, ("train", key or None, run) for a run to start
        (key None: it needs no distillation, e.g. no prior or resumed); None if every queued run waits."""
        for i, s in enumerate(self.queue):
            key = distill_key(s.config) if s.config.prior_k is not None and s.status() == "pending" else None
            if key is None or key in self.distilled:
                return "train", key, self.queue.pop(i)
            if key not in self.distilling:
                return "distill", key, s
        return None

    def fill(self, slots: int) -> None:
        """Start tasks until ``slots`` are in flight or every queued run waits for a distillation."""
        while len(self.pending) < slots and (task := self._next()) is not None:
            kind, key, spec = task
            done = self.distilled.get(key) if key is not None else None
            if kind == "distill" and key is not None:
                self.distilling.add(key)
                self.pending[self.submit_distill(spec.config)] = ("distill", key)
            elif isinstance(done, Exception):  # its distillation failed: so does the run, named
                self.failed.append(failure_line(spec.out, done))
                self._tick(spec)
            else:
                self.pending[self.submit_train(spec.config, done)] = ("train", spec)

    def take(self, ref: Any, get: Any) -> None:
        """Take the answer of the finished task ``ref`` in (``get(ref)``: its result, or what it raised)."""
        kind, what = self.pending.pop(ref)
        try:
            result = get(ref)
        except Exception as exc:  # one failed run does not stop the others; each is named at the end
            if kind == "distill":
                self.distilled[what] = exc
            else:
                self.failed.append(failure_line(what.out, exc))
        else:
            # taking a shipped answer in writes this driver's disk: a write that fails (a full disk) fails that
            # run or distillation, named, and the sweep goes on with the others
            if kind == "distill":
                try:
                    self.distilled[what] = self.keep_distilled(result) if self.keep_distilled else result
                except OSError as exc:
                    self.distilled[what] = exc
            elif result.get(HELD_ELSEWHERE):
                self.held.add(what.out)
            else:
                try:
                    if self.keep_finished is not None:
                        self.keep_finished(what, result)
                except OSError as exc:
                    self.failed.append(failure_line(what.out, exc))
                else:
                    self.finished.append(what)
        if kind == "distill":
            self.distilling.discard(what)
        else:
            self._tick(what)

    def _tick(self, spec: RunSpec) -> None:
        """The progress bar: one run more accounted for."""
        if self.bar is not None:
            self.bar.update(1)
            self.bar.set_postfix_str(
                f"{len(self.pending) + len(self.queue)} running or left; last: "
                f"{spec.config.env_id} {spec.variant} seed {spec.config.seed}"
            )
