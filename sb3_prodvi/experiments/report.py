"""``prodvi report DIR``: the paper's tables and plots, recomputed from the raw run logs.

A run folder (at any depth under ``DIR``) holds ``config.json`` (``env_id``, ``algo``, ``steps``,
``seed``, ``aux``, ``prior_k``, optionally ``variant``), ``evaluations.jsonl`` (one
``{"step", "returns", ...}`` per evaluation) and, once finished, ``result.json``; a run without
``result.json`` is *partial*: it counts with what it has, and the tables flag (†) every number
that uses a partial run's last evaluation in place of one at the budget.

The runs split into sections by algorithm family (TD3: ``prodvi_td3``/``deep_td3``; SAC:
``prodvi_sac``/``deep_sac``) and suite: ``gym`` (the paper's five ``-v5`` MuJoCo tasks, scored
Deep-TD3- or Deep-SAC-normalised by the family), ``dmc`` (``dm_control/...``, raw returns) and
``other`` (raw returns). Per section and budget (a fraction of each run's ``steps``), each
variant gets the mean and IQM over runs x tasks with 95% stratified bootstrap CIs, and each task
the mean over seeds with a 95% bootstrap CI (:mod:`.aggregate`). When a variant's tasks have
different numbers of scored runs, every task uses the common minimum (lowest seeds first) and
the section's notes say so. Writes ``report.md``, ``report.json`` and PNGs (:mod:`.plots`).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sb3_prodvi.experiments import aggregate
from sb3_prodvi.experiments.report_md import format_markdown
from sb3_prodvi.hyperparams import is_dmc_id
from sb3_prodvi.scores import REFERENCE_SCORES, normalized_score

__all__ = ["Run", "derive_variant", "load_run", "load_runs", "build_report", "write_report", "VARIANT_ORDER"]

CONFIG, EVALUATIONS, RESULT = "config.json", "evaluations.jsonl", "result.json"
FAMILIES = {"prodvi_td3": "td3", "deep_td3": "td3", "prodvi_sac": "sac", "deep_sac": "sac"}
SUITES = ("gym", "dmc", "other")
#: Table row order; other variants follow in name order, then ``deep``.
VARIANT_ORDER = ("noaux", "noaux+prodvi", "backbone", "backbone+prodvi")
_CURVE_POINTS = 60  # at most this many points per learning curve


def derive_variant(config: dict[str, Any]) -> str:
    """``config["variant"]`` if set, else deep_* -> ``deep``; otherwise ``backbone`` (aux) or
    ``noaux``, plus ``+prodvi`` for prior 1, ``+prodvi#k`` for prior k, nothing without a prior.

    A prior run whose config sets distillation settings (``n_synthetic``, ``alpha``, as the
    sensitivity sweep does) gets them appended in ``prodvi sweep``'s spelling,
    ``backbone+prodvi[n=1000000,alpha=1]``, so runs of different settings stay apart."""
    if config.get("variant"):
        return str(config["variant"])
    if str(config["algo"]).startswith("deep_"):
        return "deep"
    base = "backbone" if config.get("aux") else "noaux"
    k = config.get("prior_k")
    if k is None:
        return base
    opts = ([f"n={int(config['n_synthetic'])}"] if config.get("n_synthetic") is not None else []) + \
        ([f"alpha={float(config['alpha']):g}"] if config.get("alpha") is not None else [])
    return base + ("+prodvi" if int(k) == 1 else f"+prodvi#{int(k)}") + (f"[{','.join(opts)}]" if opts else "")


def suite_of(env_id: str) -> str:
    """``gym`` for the paper's Gym tasks, ``dmc`` for ``dm_control/...``, else ``other``."""
    return "gym" if env_id in REFERENCE_SCORES else "dmc" if is_dmc_id(env_id) else "other"


@dataclass
class Run:
    """One run's config and evaluations (``scores``: mean return over each evaluation's episodes)."""

    path: str
    env_id: str
    algo: str
    variant: str
    seed: int
    steps: int
    finished: bool
    eval_steps: np.ndarray
    scores: np.ndarray

    @property
    def family(self) -> str:
        return FAMILIES[self.algo]

    @property
    def suite(self) -> str:
        return suite_of(self.env_id)

    @property
    def last_step(self) -> int:
        return int(self.eval_steps[-1])

    def normalized(self) -> np.ndarray:
        """Scores in the section's units: Deep-TD3/Deep-SAC-normalised (by family) on Gym, else raw."""
        if self.suite != "gym":
            return self.scores.astype(np.float64)
        return normalized_score(self.env_id, self.scores, reference=f"deep_{self.family}")

    def at_budget(self, fraction: float) -> tuple[int, float, bool] | None:
        """``(step, score, short)`` at ``fraction`` of ``steps``; ``short``: a partial run that
        stopped before the budget (its last evaluation stands in). None: no evaluation yet."""
        budget_step = fraction * self.steps
        hit = aggregate.score_at_budget(self.eval_steps, self.normalized(), budget_step)
        if hit is None:
            return None
        return hit[0], hit[1], (not self.finished) and self.last_step < budget_step


def _read_evaluations(path: Path) -> list[dict[str, Any]]:
    records = []
    lines = path.read_text().splitlines() if path.is_file() else []
    for i, line in enumerate(lines):
        if not line.strip():
            continue
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError:
            if i < len(lines) - 1:
                raise ValueError(f"{path}: line {i + 1} is not JSON") from None
            # a half-written last line of a killed run: drop it
    return records


def load_run(folder: Path, root: Path | None = None) -> Run | None:
    """The run in ``folder``; None when it has no evaluation yet.

    :raises ValueError: ``config.json`` lacks a required key or names an unknown ``algo``.
    """
    config = json.loads((folder / CONFIG).read_text())
    missing = [k for k in ("env_id", "algo", "steps", "seed") if k not in config]
    if missing:
        raise ValueError(f"{folder / CONFIG}: missing {', '.join(missing)}")
    if config["algo"] not in FAMILIES:
        raise ValueError(f"{folder / CONFIG}: unknown algo {config['algo']!r}; known: {', '.join(FAMILIES)}")
    by_step: dict[int, float] = {}
    for rec in _read_evaluations(folder / EVALUATIONS):
        returns = rec.get("returns")
        by_step[int(rec["step"])] = float(np.mean(returns)) if returns else float(rec["mean"])  # last one wins
    if not by_step:
        return None
    steps = np.array(sorted(by_step))
    return Run(path=str(folder.relative_to(root)) if root else str(folder), env_id=str(config["env_id"]),
               algo=str(config["algo"]), variant=derive_variant(config), seed=int(config["seed"]),
               steps=int(config["steps"]), finished=(folder / RESULT).is_file(), eval_steps=steps,
               scores=np.array([by_step[s] for s in steps]))


def load_runs(root: str | Path) -> tuple[list[Run], list[str]]:
    """Every run folder under ``root`` (any depth), sorted; and notes on folders left out."""
    root = Path(root)
    runs, notes = [], []
    for cfg in sorted(root.rglob(CONFIG)):
        run = load_run(cfg.parent, root)
        if run is None:
            notes.append(f"`{cfg.parent.relative_to(root)}` has no evaluation yet: left out")
        else:
            runs.append(run)
    runs.sort(key=lambda r: (r.family, r.suite, r.env_id, r.variant, r.seed))
    return runs, notes


def _variant_key(v: str) -> tuple[int, str]:
    return (VARIANT_ORDER.index(v), "") if v in VARIANT_ORDER else (len(VARIANT_ORDER) + (v == "deep"), v)


def score_label(family: str, suite: str) -> str:
    """What a section's numbers are."""
    return f"Deep-{family.upper()}-normalised score" if suite == "gym" else "raw return"


def _group(runs: list[Run]) -> dict[str, dict[str, list[Run]]]:
    """``{variant: {task: runs sorted by seed}}`` in table order."""
    out: dict[str, dict[str, list[Run]]] = {}
    for r in sorted(runs, key=lambda r: (_variant_key(r.variant), r.env_id, r.seed)):
        out.setdefault(r.variant, {}).setdefault(r.env_id, []).append(r)
    return out


def _budget_table(groups: dict[str, dict[str, list[Run]]], fraction: float, reps: int, seed: int
                  ) -> tuple[dict[str, Any], list[str]]:
    """Aggregate and per-task estimates of one section at one budget, and notes."""
    notes: list[str] = []
    per_task: dict[str, dict[str, Any]] = {}
    agg: dict[str, Any] = {}
    for variant, tasks in groups.items():
        scored: dict[str, list[tuple[Run, int, float, bool]]] = {}
        for task, runs in tasks.items():
            hits = [(r, *h) for r in runs if (h := r.at_budget(fraction)) is not None]
            if len(hits) < len(runs):
                notes.append(f"{variant} on {task}: {len(runs) - len(hits)} run(s) have no evaluation at or before "
                             f"this budget")
            if not hits:
                continue
            scored[task] = hits
            est = aggregate.interval_estimates({"x": np.array([[h[2]] for h in hits])}, ("mean",), reps, seed)["x"]
            per_task.setdefault(task, {})[variant] = {
                "mean": est["mean"].as_dict(), "n": len(hits), "seeds": [h[0].seed for h in hits],
                "scores": [h[2] for h in hits], "steps": [h[1] for h in hits], "partial": any(h[3] for h in hits)}
        if not scored:
            continue
        counts = {t: len(h) for t, h in scored.items()}
        n = min(counts.values())
        if len(set(counts.values())) > 1:
            notes.append(f"{variant}: tasks have {', '.join(f'{t} {c}' for t, c in counts.items())} runs; "
                         f"the aggregate uses the common minimum, the {n} lowest seeds of each task")
        used = {t: h[:n] for t, h in scored.items()}
        matrix = np.array([[h[2] for h in used[t]] for t in used]).T  # (runs, tasks)
        est = aggregate.interval_estimates({"x": matrix}, aggregate.METRICS, reps, seed)["x"]
        agg[variant] = {**{m: e.as_dict() for m, e in est.items()}, "tasks": list(used), "runs_per_task": n,
                        "seeds": {t: [h[0].seed for h in hs] for t, hs in used.items()},
                        "partial": any(h[3] for hs in used.values() for h in hs)}
    return {"budget": fraction, "aggregate": agg, "per_task": per_task}, notes


def _common_runs(tasks: dict[str, list[Run]]) -> dict[str, list[Run]]:
    n = min(len(rs) for rs in tasks.values())
    return {t: rs[:n] for t, rs in tasks.items()}


def _grid(values: np.ndarray) -> np.ndarray:
    values = np.unique(values)
    if len(values) <= _CURVE_POINTS:
        return values
    return values[np.linspace(0, len(values) - 1, _CURVE_POINTS).astype(int)]


def _run_curve(run: Run, grid_steps: np.ndarray) -> np.ndarray:
    """The run's score at each grid step (NaN before its first evaluation and after a partial run's last)."""
    y = aggregate.scores_on_grid(run.eval_steps, run.normalized(), grid_steps)
    if not run.finished:
        y[grid_steps > run.last_step] = np.nan
    return y


def _curve(stack: np.ndarray, x: np.ndarray, metric: str, reps: int, seed: int) -> dict[str, list[float]] | None:
    """Bootstrap band over the grid points where every run has a score; ``stack``: (runs, tasks, points)."""
    keep = np.all(np.isfinite(stack), axis=(0, 1))
    if not keep.any():
        return None
    point, lo, hi = aggregate.curve_estimates(stack[..., keep], metric, reps, seed)
    return {"x": x[keep].tolist(), "point": point.tolist(), "lo": lo.tolist(), "hi": hi.tolist()}


def _curves(groups: dict[str, dict[str, list[Run]]], reps: int, seed: int) -> dict[str, Any]:
    """Per-task learning curves (mean over seeds, env steps) and the aggregate IQM curve (fractions)."""
    per_task: dict[str, dict[str, Any]] = {}
    agg: dict[str, Any] = {}
    all_runs = [r for tasks in groups.values() for rs in tasks.values() for r in rs]
    fractions = _grid(np.concatenate([r.eval_steps / r.steps for r in all_runs]))
    for variant, tasks in groups.items():
        for task, runs in tasks.items():
            grid = _grid(np.concatenate([r.eval_steps for r in all_runs if r.env_id == task]))
            stack = np.stack([_run_curve(r, grid) for r in runs])[:, None, :]
            curve = _curve(stack, grid, "mean", reps, seed)
            if curve:
                per_task.setdefault(task, {})[variant] = {**curve, "partial": any(not r.finished for r in runs)}
        common = _common_runs(tasks)
        stack = np.stack([[_run_curve(r, fractions * r.steps) for r in rs] for rs in common.values()], axis=1)
        curve = _curve(stack, fractions, "iqm", reps, seed)
        if curve:
            agg[variant] = {**curve, "partial": any(not r.finished for rs in common.values() for r in rs)}
    return {"per_task": per_task, "aggregate_iqm": agg}


def build_report(runs: list[Run], budgets: tuple[float, ...] = (0.25, 0.5, 1.0), reps: int = 2000, seed: int = 0,
                 curves: bool = True) -> dict[str, Any]:
    """Everything ``report.json`` holds: the runs, and per (family, suite) section the budget
    tables (aggregate and per task) and the learning curves."""
    if not budgets or any(not 0 < b <= 1 for b in budgets):
        raise ValueError(f"budgets must be fractions in (0, 1], got {budgets}")
    sections = []
    for family in ("td3", "sac"):
        for suite in SUITES:
            chosen = [r for r in runs if r.family == family and r.suite == suite]
            if not chosen:
                continue
            groups = _group(chosen)
            tables, at = [], {}  # at: note -> the budgets it holds for
            for b in budgets:
                table, table_notes = _budget_table(groups, b, reps, seed)
                tables.append(table)
                for n in table_notes:
                    at.setdefault(n, []).append(f"{b:g}")
            notes = [f"budget{'s' if len(bs) > 1 else ''} {', '.join(bs)}: {n}" for n, bs in at.items()]
            sections.append({"family": family, "suite": suite, "score": score_label(family, suite),
                             "variants": list(groups), "tasks": sorted({r.env_id for r in chosen}),
                             "steps": sorted({r.steps for r in chosen}), "budgets": tables, "notes": notes,
                             "curves": _curves(groups, reps, seed) if curves else None})
    return {
        "budgets": list(budgets), "reps": reps, "seed": seed, "confidence": 0.95,
        "method": "stratified percentile bootstrap over runs within each task (rliable)",
        "runs": [{"path": r.path, "env_id": r.env_id, "algo": r.algo, "variant": r.variant, "seed": r.seed,
                  "steps": r.steps, "finished": r.finished, "last_step": r.last_step} for r in runs],
        "sections": sections,
    }


def write_report(root: str | Path, out: str | Path | None = None, budgets: tuple[float, ...] = (0.25, 0.5, 1.0),
                 reps: int = 2000, seed: int = 0, plots: bool = True) -> Path:
    """Load the runs under ``root``, write ``report.md``, ``report.json`` and the PNGs to ``out``
    (default ``root/report``); returns the path of ``report.md``.

    :raises FileNotFoundError: no run with an evaluation under ``root``.
    """
    root = Path(root)
    out = Path(out) if out is not None else root / "report"
    runs, load_notes = load_runs(root)
    if not runs:
        raise FileNotFoundError(f"no run folder (config.json + evaluations.jsonl) under {root}")
    report = build_report(runs, tuple(budgets), reps, seed, curves=plots)
    report["source"], report["notes"] = str(root), load_notes
    out.mkdir(parents=True, exist_ok=True)
    images: list[str] = []
    if plots:
        from sb3_prodvi.experiments.plots import plot_report

        images = [str(p.relative_to(out)) for p in plot_report(report, out)]
    report["plots"] = images
    (out / "report.json").write_text(json.dumps(report, indent=2))
    md = out / "report.md"
    md.write_text(format_markdown(report))
    return md
