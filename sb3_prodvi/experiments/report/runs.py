"""The run folders ``prodvi report`` reads: one :class:`Run` per folder, duplicates dropped.

A run folder (at any depth under the report's ``DIR``) holds ``config.json`` (``env_id``,
``algo``, ``steps``, ``seed``, ``aux``, ``prior_k``, optionally ``variant``),
``evaluations.jsonl`` (one ``{"step", "returns", ...}`` per evaluation, :mod:`sb3_prodvi.experiments.run.log`) and,
once finished, ``result.json``; a run without a ``result.json`` for at least the steps
``config.json`` plans (a finished run being extended, say: :func:`sb3_prodvi.experiments.run.log.finished_steps`) is
*partial*. A run's score at an evaluation is the mean of that evaluation's episode returns. Two
folders holding the same run (same algo, env, variant and seed: a copied run folder, or one
``prodvi sweep --restart-unextendable`` kept beside its rerun, say) count once: the one with the
most evaluations is kept (ties: the first path in sorted order), and a note names the other.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sb3_prodvi.experiments.report import aggregate
from sb3_prodvi.experiments.report.budgets import format_steps
from sb3_prodvi.hyperparams import is_dmc_id
from sb3_prodvi.registry import ALGORITHMS, task
from sb3_prodvi.scores import normalized_score

__all__ = ["FAMILIES", "Run", "derive_variant", "load_run", "load_runs", "suite_of"]

CONFIG, EVALUATIONS, RESULT = "config.json", "evaluations.jsonl", "result.json"
#: ``--algo`` name -> family (td3 | sac), from the registry
FAMILIES = {spec.name: spec.family for spec in ALGORITHMS}


def derive_variant(config: dict[str, Any]) -> str:
    """``config["variant"]`` if set, else deep_* -> ``deep``; otherwise ``backbone`` (aux) or
    ``noaux``, plus ``+prodvi`` for prior 1, ``+prodvi#k`` for prior k, nothing without a prior.

    A prior run whose config sets distillation settings (``n_synthetic``, ``shrink_alpha``, as the
    sensitivity sweep does) gets them appended in ``prodvi sweep``'s spelling,
    ``backbone+prodvi[n=1000000,shrink_alpha=1]``, so runs of different settings stay apart (a
    config of an older revision says ``alpha``: the same setting)."""
    if config.get("variant"):
        return str(config["variant"])
    if str(config["algo"]).startswith("deep_"):
        return "deep"
    base = "backbone" if config.get("aux") else "noaux"
    k = config.get("prior_k")
    if k is None:
        return base
    shrink_alpha = config.get("shrink_alpha", config.get("alpha"))
    opts = ([f"n={int(config['n_synthetic'])}"] if config.get("n_synthetic") is not None else []) + (
        [f"shrink_alpha={float(shrink_alpha):g}"] if shrink_alpha is not None else []
    )
    return base + ("+prodvi" if int(k) == 1 else f"+prodvi#{int(k)}") + (f"[{','.join(opts)}]" if opts else "")


def suite_of(env_id: str) -> str:
    """The registry's suite of a task (``gym`` | ``dmc``), but ``other`` (raw returns, reported apart
    from the paper's aggregates) for a row without ``in_paper``; for a task outside the registry ``dmc``
    for a ``dm_control/...`` id (raw returns), else ``other``."""
    spec = task(env_id)
    if spec is not None:
        return spec.suite if spec.in_paper else "other"
    return "dmc" if is_dmc_id(env_id) else "other"


@dataclass
class Run:
    """One run's config and evaluations (``scores``: mean return over each evaluation's episodes)."""

    path: str
    env_id: str
    algo: str
    variant: str
    seed: int
    steps: int  # planned (config.json)
    finished: bool
    eval_steps: np.ndarray
    scores: np.ndarray
    revisions: tuple[str, ...] = ()  # the code revisions it ran under (run.json: start, then each resume)
    #: the distinct NUMERIC_PACKAGES version sets it ran with, each as sorted (name, version) pairs
    versions: tuple[tuple[tuple[str, str], ...], ...] = ()

    @property
    def family(self) -> str:
        return FAMILIES[self.algo]

    @property
    def suite(self) -> str:
        return suite_of(self.env_id)

    @property
    def last_step(self) -> int:
        return int(self.eval_steps[-1])

    @property
    def reached(self) -> int:
        """How far the run got: its planned steps once finished, else its last evaluation."""
        return self.steps if self.finished else self.last_step

    def progress(self) -> str:
        """How far the run got, in words (for the report's notes)."""
        if self.finished:
            return f"finished, planned for {format_steps(self.steps)} steps"
        return f"partial, last evaluation at {format_steps(self.last_step)} of {format_steps(self.steps)} planned"

    def normalized(self) -> np.ndarray:
        """Scores in the section's units: Deep-TD3/Deep-SAC-normalised (by family) on Gym, else raw."""
        if self.suite != "gym":
            return self.scores.astype(np.float64)
        return normalized_score(self.env_id, self.scores, reference=f"deep_{self.family}")

    def at_budget(self, step: float) -> tuple[int, float, bool] | None:
        """``(eval step, score, short)`` at env step ``step``: the evaluation at the largest step
        <= it; ``short``: the run never got to ``step`` (:attr:`reached`), so that evaluation is
        its last one, not one at the budget. None: no evaluation at or before ``step``."""
        hit = aggregate.score_at_budget(self.eval_steps, self.normalized(), step)
        if hit is None:
            return None
        return hit[0], hit[1], self.reached < step


def _read_evaluations(path: Path) -> dict[int, float]:
    """``{step: mean of the episode returns}`` (a repeated step keeps its last line).

    :raises ValueError: a line (other than a half-written last one) is not an evaluation.
    """
    by_step: dict[int, float] = {}
    lines = path.read_text().splitlines() if path.is_file() else []
    for i, line in enumerate(lines):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            if i < len(lines) - 1:
                raise ValueError(f"{path}: line {i + 1} is not JSON") from None
            continue  # a half-written last line of a killed run: drop it
        try:
            returns = rec.get("returns")
            by_step[int(rec["step"])] = float(np.mean(returns)) if returns else float(rec["mean"])
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise ValueError(
                f'{path}: line {i + 1} is not an evaluation ({{"step", "returns"}}): {type(exc).__name__}: {exc}'
            ) from None
    return by_step


def _read_config(path: Path) -> dict[str, Any]:
    try:
        config = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not JSON ({exc})") from None
    if not isinstance(config, dict):
        raise ValueError(f"{path}: not a JSON object")
    missing = [k for k in ("env_id", "algo", "steps", "seed") if k not in config]
    if missing:
        raise ValueError(f"{path}: missing {', '.join(missing)}")
    if config["algo"] not in FAMILIES:
        raise ValueError(f"{path}: unknown algo {config['algo']!r}; known: {', '.join(FAMILIES)}")
    try:
        config["steps"], config["seed"] = int(config["steps"]), int(config["seed"])
        config["variant"] = derive_variant(config)
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"{path}: {type(exc).__name__}: {exc}") from None
    return config


def _check_result(folder: Path, by_step: dict[int, float], planned: int) -> bool:
    """Whether the run finished its ``planned`` steps (:func:`sb3_prodvi.experiments.run.log.result_steps`); its
    ``result.json``'s ``final_return``, when it has one, is its log's evaluation at its last step, to the digit.

    :raises ValueError: naming the file, when it is not a run result or reports a number its log does not hold.
    """
    from sb3_prodvi.experiments.run.log import read_result, result_steps

    result = read_result(folder)
    if result is None:
        return False
    if "final_return" in result:
        step = int(result.get("steps", max(by_step)))
        logged = by_step.get(step)
        if logged is None or not np.isclose(float(result["final_return"]), logged, rtol=1e-9, atol=1e-9):
            raise ValueError(
                f"{folder / RESULT}: final_return {result['final_return']} at step {step} disagrees "
                f"with {EVALUATIONS} ({'no evaluation at that step' if logged is None else logged})"
            )
    return result_steps(result) >= planned


def load_run(folder: Path, root: Path | None = None) -> Run | None:
    """The run in ``folder``; None when it has no evaluation yet.

    :raises ValueError: naming the file: ``config.json`` is not JSON, lacks a required key or
        names an unknown ``algo``, a line of ``evaluations.jsonl`` is not an evaluation, or
        ``result.json`` reports a final return its log does not hold.
    """
    config = _read_config(folder / CONFIG)
    by_step = _read_evaluations(folder / EVALUATIONS)
    if not by_step:
        return None
    finished = _check_result(folder, by_step, int(config["steps"]))
    from sb3_prodvi.experiments.run.log import run_revisions, run_versions

    steps = np.array(sorted(by_step))
    return Run(
        path=str(folder.relative_to(root)) if root else str(folder),
        env_id=str(config["env_id"]),
        algo=str(config["algo"]),
        variant=config["variant"],
        seed=config["seed"],
        steps=config["steps"],
        finished=finished,
        eval_steps=steps,
        scores=np.array([by_step[s] for s in steps]),
        revisions=tuple(dict.fromkeys(run_revisions(folder))),
        versions=tuple(dict.fromkeys(tuple(sorted(v.items())) for v in run_versions(folder))),
    )


def _drop_duplicates(runs: list[Run]) -> tuple[list[Run], list[str]]:
    """One run per (algo, env, variant, seed): the one with the most evaluations, ties to the first path."""
    same: dict[tuple[str, str, str, int], list[Run]] = {}
    for r in sorted(runs, key=lambda r: r.path):
        same.setdefault((r.algo, r.env_id, r.variant, r.seed), []).append(r)
    kept, notes = [], []
    for (algo, env_id, variant, seed), group in same.items():
        best = max(group, key=lambda r: len(r.eval_steps))  # max keeps the first of equals
        kept.append(best)
        dropped = [r for r in group if r is not best]
        if dropped:
            differ = sorted({format_steps(r.steps) for r in dropped if r.steps != best.steps})
            if differ:  # not a copy: the same run planned for other lengths (e.g. a sweep extended)
                notes.append(
                    f"{algo}, `{env_id}`, {variant}, seed {seed}: runs planned for "
                    f"{', '.join(differ)} steps beside {format_steps(best.steps)}: one is kept (below)"
                )
            notes.append(
                f"{', '.join(f'`{r.path}` ({len(r.eval_steps)} evaluations)' for r in dropped)}: "
                f"duplicate of `{best.path}` ({len(best.eval_steps)} evaluations; {algo}, `{env_id}`, "
                f"{variant}, seed {seed}): left out"
            )
    return kept, notes


def load_runs(root: str | Path) -> tuple[list[Run], list[str]]:
    """Every run folder under ``root`` (any depth), duplicates dropped, sorted; and notes on the
    folders left out (no evaluation yet, duplicates)."""
    root = Path(root)
    runs, notes = [], []
    for cfg in sorted(root.rglob(CONFIG)):
        run = load_run(cfg.parent, root)
        if run is None:
            notes.append(f"`{cfg.parent.relative_to(root)}` has no evaluation yet: left out")
        else:
            runs.append(run)
    runs, duplicates = _drop_duplicates(runs)
    runs.sort(key=lambda r: (r.family, r.suite, r.env_id, r.variant, r.seed))
    return runs, notes + duplicates
