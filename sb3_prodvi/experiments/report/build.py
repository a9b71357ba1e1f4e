"""``prodvi report DIR``: the paper's tables and plots, recomputed from the raw run logs.

The run folders under ``DIR`` (any depth) are read by :mod:`sb3_prodvi.experiments.report.runs` (``config.json``,
``evaluations.jsonl``, ``result.json`` once finished; duplicates of a run count once). They
split into sections by algorithm family (TD3: ``prodvi_td3``/``deep_td3``; SAC:
``prodvi_sac``/``deep_sac``) and suite: ``gym`` (the paper's five ``-v5`` MuJoCo tasks, scored
Deep-TD3- or Deep-SAC-normalised by the family), ``dmc`` (``dm_control/...``, raw returns) and
``other`` (raw returns).

Per section and budget (:mod:`sb3_prodvi.experiments.report.budgets`: by default the paper's 0.25M / 0.5M / 1M env steps
where the section's runs are planned to reach them, else fractions of each run's planned
steps), a run scores its evaluation at the largest step <= the budget. A run that never got to
the budget (a partial run whose last evaluation is before it, or a run planned for fewer steps)
is left out of it, and the section's notes say which runs and how far they got; with
``include_short`` it counts with its last evaluation instead, and the tables flag (†) every
number that does. Each variant gets the mean and IQM over runs x tasks with 95% stratified
bootstrap CIs, and each task the mean over seeds with a 95% bootstrap CI (:mod:`sb3_prodvi.experiments.report.aggregate`).
When a variant's tasks have different numbers of scored runs, every task uses the common
minimum (lowest seeds first) and the section's notes say so. Where a section has a variant and
its base on the same seeds (``backbone+prodvi`` and ``backbone``), each budget also gets the paired
statistics of :mod:`sb3_prodvi.experiments.report.paired` (``window``: the final-window mean's
evaluations). Writes ``report.md``,
``report.json`` and PNGs (:mod:`sb3_prodvi.experiments.report.plots`).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sb3_prodvi.experiments.report import aggregate, paired
from sb3_prodvi.experiments.report.budgets import budget_label, budget_step, parse_budgets, section_budgets
from sb3_prodvi.experiments.report.markdown import format_markdown
from sb3_prodvi.experiments.report.runs import Run, derive_variant, load_run, load_runs
from sb3_prodvi.hyperparams import PROTOCOL

__all__ = [
    "VARIANT_ORDER",
    "Run",
    "build_report",
    "derive_variant",
    "load_run",
    "load_runs",
    "revision_summary",
    "version_summary",
    "write_report",
]

SUITES = ("gym", "dmc", "other")
#: Table row order; other variants follow in name order, then ``deep``.
VARIANT_ORDER = ("noaux", "noaux+prodvi", "backbone", "backbone+prodvi")
_CURVE_POINTS = 60  # at most this many points per learning curve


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


def _short_note(run: Run, include_short: bool) -> str:
    return f"`{run.path}` ({run.progress()}) never got there: " + (
        "its last evaluation stands in (†)" if include_short else "left out"
    )


def _budget_table(
    groups: dict[str, dict[str, list[Run]]], budget: float, planned: list[int], reps: int, seed: int, include_short: bool
) -> tuple[dict[str, Any], list[str]]:
    """Aggregate and per-task estimates of one section at one budget, and notes."""
    notes: list[str] = []
    per_task: dict[str, dict[str, Any]] = {}
    agg: dict[str, Any] = {}
    section_tasks = {task for tasks in groups.values() for task in tasks}
    for variant, tasks in groups.items():
        scored: dict[str, list[tuple[Run, int, float, bool]]] = {}
        for task, runs in tasks.items():
            hits = [(r, *h) for r in runs if (h := r.at_budget(budget_step(budget, r.steps))) is not None]
            if len(hits) < len(runs):
                notes.append(
                    f"{variant} on {task}: {len(runs) - len(hits)} run(s) have no evaluation at or before this budget"
                )
            notes += [_short_note(h[0], include_short) for h in hits if h[3]]
            hits = [h for h in hits if include_short or not h[3]]
            if not hits:
                continue
            scored[task] = hits
            est = aggregate.interval_estimates({"x": np.array([[h[2]] for h in hits])}, ("mean",), reps, seed)["x"]
            per_task.setdefault(task, {})[variant] = {
                "mean": est["mean"].as_dict(),
                "n": len(hits),
                "seeds": [h[0].seed for h in hits],
                "scores": [h[2] for h in hits],
                "steps": [h[1] for h in hits],
                "short": any(h[3] for h in hits),
                **_beside_paper(hits, task, variant, budget, reps, seed),
            }
        if not scored:
            continue
        missing = sorted(section_tasks - set(scored))
        if missing:  # an aggregate over fewer tasks is not comparable with the other variants'
            notes.append(f"{variant}: no run scored on {', '.join(missing)} at this budget: no aggregate")
            continue
        counts = {t: len(h) for t, h in scored.items()}
        n = min(counts.values())
        if len(set(counts.values())) > 1:
            notes.append(
                f"{variant}: tasks have {', '.join(f'{t} {c}' for t, c in counts.items())} runs; "
                f"the aggregate uses the common minimum, the {n} lowest seeds of each task"
            )
        used = {t: h[:n] for t, h in scored.items()}
        matrix = np.array([[h[2] for h in used[t]] for t in used]).T  # (runs, tasks)
        est = aggregate.interval_estimates({"x": matrix}, aggregate.METRICS, reps, seed)["x"]
        agg[variant] = {
            **{m: e.as_dict() for m, e in est.items()},
            "tasks": list(used),
            "runs_per_task": n,
            "seeds": {t: [h[0].seed for h in hs] for t, hs in used.items()},
            "short": any(h[3] for hs in used.values() for h in hs),
        }
    table = {
        "budget": budget,
        "absolute": budget > 1,
        "label": budget_label(budget, planned),
        "aggregate": agg,
        "per_task": per_task,
    }
    return table, notes


def _score_at(run: Run, step: int) -> float:
    """The score of ``run``'s evaluation at or before ``step`` (one of its evaluation steps)."""
    hit = aggregate.score_at_budget(run.eval_steps, run.scores, step)
    if hit is None:
        raise ValueError(f"{run.path}: no evaluation at or before step {step}")
    return hit[1]


def _beside_paper(
    hits: list[tuple[Run, int, float, bool]], task: str, variant: str, budget: float, reps: int, seed: int
) -> dict[str, Any]:
    """``{"paper": ..., "raw": ..., "overlap": ...}`` where the paper has this (task, variant, budget):
    the paper's raw-return cell, ours in the same units (mean raw return over seeds, 95% bootstrap
    CI), and whether the two intervals overlap. Empty elsewhere (fractional budgets included)."""
    from sb3_prodvi.paper_results import PAPER_SOURCE, paper_cell

    hits = [h for h in hits if not h[3]]  # a run that never got to the budget is no match for the paper's cell
    cell = paper_cell(hits[0][0].family, task, variant, budget) if budget > 1 and hits else None
    if cell is None:
        return {}
    raw = np.array([[_score_at(r, step)] for r, step, _, _ in hits])
    ours = aggregate.interval_estimates({"x": raw}, ("mean",), reps, seed)["x"]["mean"]
    return {
        "paper": {"mean": cell.mean, "lo": cell.lo, "hi": cell.hi, "table": cell.table, "source": PAPER_SOURCE},
        "raw": ours.as_dict(),
        "n_compared": len(hits),
        "overlap": bool(ours.lo <= cell.hi and cell.lo <= ours.hi),
    }


def _paper_points(groups: dict[str, dict[str, list[Run]]], planned: list[int]) -> dict[str, Any]:
    """The paper's cells for the per-task curve panels, in the section's units: ``{task: {variant:
    [{"x", "point", "lo", "hi"}]}}`` at the paper's budgets up to the longest planned run, and
    at its first budget (0.25M) always, so a shorter sweep shows where the paper is next."""
    from sb3_prodvi.paper_results import PAPER_BUDGETS, paper_cell
    from sb3_prodvi.scores import normalized_score

    out: dict[str, Any] = {}
    for variant, tasks in groups.items():
        for task, runs in tasks.items():
            family, suite = runs[0].family, runs[0].suite
            points = []
            for b in PAPER_BUDGETS:
                cell = paper_cell(family, task, variant, b)
                if cell is None or (b > max(planned) and b != PAPER_BUDGETS[0]):
                    continue
                vals = [cell.mean, cell.lo, cell.hi]
                if suite == "gym":
                    vals = [float(normalized_score(task, x, reference=f"deep_{family}")) for x in vals]
                points.append({"x": b, "point": vals[0], "lo": vals[1], "hi": vals[2]})
            if points:
                out.setdefault(task, {})[variant] = points
    return out


def _common_runs(tasks: dict[str, list[Run]]) -> dict[str, list[Run]]:
    n = min(len(rs) for rs in tasks.values())
    return {t: rs[:n] for t, rs in tasks.items()}


def _grid(values: np.ndarray) -> np.ndarray:
    values = np.unique(values)
    if len(values) <= _CURVE_POINTS:
        return values
    return values[np.linspace(0, len(values) - 1, _CURVE_POINTS).astype(int)]


def _run_curve(run: Run, grid_steps: np.ndarray) -> np.ndarray:
    """The run's score at each grid step (NaN before its first evaluation and after it got, :attr:`Run.reached`)."""
    y = aggregate.scores_on_grid(run.eval_steps, run.normalized(), grid_steps)
    y[grid_steps > run.reached] = np.nan
    return y


def _curve(stack: np.ndarray, x: np.ndarray, metric: str, reps: int, seed: int) -> dict[str, list[float]] | None:
    """Bootstrap band over the grid points where every run has a score; ``stack``: (runs, tasks, points)."""
    keep = np.all(np.isfinite(stack), axis=(0, 1))
    if not keep.any():
        return None
    point, lo, hi = aggregate.curve_estimates(stack[..., keep], metric, reps, seed)
    return {"x": x[keep].tolist(), "point": point.tolist(), "lo": lo.tolist(), "hi": hi.tolist()}


def _curves(groups: dict[str, dict[str, list[Run]]], reps: int, seed: int) -> dict[str, Any]:
    """Per-task learning curves (mean over seeds, env steps, and each seed's own under ``"runs"``) and
    the aggregate IQM curve (fractions)."""
    per_task: dict[str, dict[str, Any]] = {}
    agg: dict[str, Any] = {}
    all_runs = [r for tasks in groups.values() for rs in tasks.values() for r in rs]
    fractions = _grid(np.concatenate([r.eval_steps / r.steps for r in all_runs]))
    section_tasks = {r.env_id for r in all_runs}
    for variant, tasks in groups.items():
        for task, runs in tasks.items():
            grid = _grid(np.concatenate([r.eval_steps for r in all_runs if r.env_id == task]))
            stack = np.stack([_run_curve(r, grid) for r in runs])[:, None, :]
            curve = _curve(stack, grid, "mean", reps, seed)
            if curve:
                # each seed's own curve too: the mean stops at the shortest run, a seed goes on to its own end
                seeds = [{"seed": r.seed, "x": r.eval_steps.tolist(), "y": r.normalized().tolist()} for r in runs]
                per_task.setdefault(task, {})[variant] = {**curve, "partial": any(not r.finished for r in runs), "runs": seeds}
        if set(tasks) != section_tasks:
            continue  # as in the tables: an aggregate over fewer tasks is not comparable
        common = _common_runs(tasks)
        stack = np.stack([[_run_curve(r, fractions * r.steps) for r in rs] for rs in common.values()], axis=1)
        curve = _curve(stack, fractions, "iqm", reps, seed)
        if curve:
            agg[variant] = {**curve, "partial": any(not r.finished for rs in common.values() for r in rs)}
    return {"per_task": per_task, "aggregate_iqm": agg}


def build_report(
    runs: list[Run],
    budgets: Sequence[float] | None = None,
    reps: int = PROTOCOL.bootstrap_reps,
    seed: int = 0,
    curves: bool = True,
    include_short: bool = False,
    window: int = PROTOCOL.final_window,
) -> dict[str, Any]:
    """Everything ``report.json`` holds: the runs, and per (family, suite) section the budget
    rule that applied, the budget tables (aggregate and per task) and the learning curves.

    :param budgets: fractions (<= 1) of each run's planned steps and/or env-step counts (> 1),
        see :mod:`sb3_prodvi.experiments.report.budgets`; None: the paper's 0.25M / 0.5M / 1M where the section's runs are
        planned to reach them, else fractions 0.25 / 0.5 / 1.
    :param include_short: score a run at a budget it never got to with its last evaluation (†)
        instead of leaving it out.
    :param window: evaluations in the final-window mean of the paired statistics.
    """
    requested = None if budgets is None else parse_budgets(budgets)
    sections = []
    for family in ("td3", "sac"):
        for suite in SUITES:
            chosen = [r for r in runs if r.family == family and r.suite == suite]
            if not chosen:
                continue
            groups = _group(chosen)
            planned = sorted({r.steps for r in chosen})
            chosen_budgets, rule = section_budgets(requested, planned)
            tables: list[dict[str, Any]] = []
            at: dict[str, list[str]] = {}  # note -> the budgets it holds for
            for b in chosen_budgets:
                table, table_notes = _budget_table(groups, b, planned, reps, seed, include_short)
                table["paired"], paired_notes = paired.paired_table(groups, b, window, reps, seed)
                table_notes += paired_notes
                tables.append(table)
                for n in table_notes:
                    at.setdefault(n, []).append(table["label"])
            notes = [f"budget{'s' if len(bs) > 1 else ''} {', '.join(bs)}: {n}" for n, bs in at.items()]
            sections.append(
                {
                    "family": family,
                    "suite": suite,
                    "score": score_label(family, suite),
                    "variants": list(groups),
                    "tasks": sorted({r.env_id for r in chosen}),
                    "steps": planned,
                    "budget_rule": rule,
                    "budgets": tables,
                    "notes": notes,
                    "curves": {**_curves(groups, reps, seed), "paper": _paper_points(groups, planned)} if curves else None,
                }
            )
    return {
        "budgets": None if requested is None else list(requested),
        "include_short": include_short,
        "window": window,
        "reps": reps,
        "seed": seed,
        "confidence": PROTOCOL.confidence,
        "method": "stratified percentile bootstrap over runs within each task (rliable)",
        "runs": [
            {
                "path": r.path,
                "env_id": r.env_id,
                "algo": r.algo,
                "variant": r.variant,
                "seed": r.seed,
                "steps": r.steps,
                "finished": r.finished,
                "last_step": r.last_step,
                "revisions": list(r.revisions),
                "versions": [dict(v) for v in r.versions],
            }
            for r in runs
        ],
        "revisions": revision_summary(runs),
        "versions": version_summary(runs),
        "sections": sections,
    }


def revision_summary(runs: list[Run]) -> dict[str, Any]:
    """``{"counts": {revision: runs that ran under it}, "mixed": bool}``: mixed when the runs ran
    under more than one revision, under uncommitted changes (``+dirty``) or an unknown one."""
    counts: dict[str, int] = {}
    for r in runs:
        for rev in r.revisions or ("unknown",):
            counts[rev] = counts.get(rev, 0) + 1
    mixed = len(counts) > 1 or any(rev.endswith("+dirty") or rev == "unknown" for rev in counts)
    return {"counts": dict(sorted(counts.items())), "mixed": mixed}


def version_summary(runs: list[Run]) -> dict[str, Any]:
    """``{"sets": [{"versions": {package: version}, "runs": n}], "mixed": bool}`` over the
    :data:`sb3_prodvi.experiments.run.log.NUMERIC_PACKAGES` versions the runs ran with (a resumed run counts under each set it
    ran with; runs without a ``run.json`` are not counted): mixed when there is more than one set."""
    counts: dict[tuple, int] = {}
    for r in runs:
        for v in r.versions:
            if v:  # a record without versions holds nothing, as the sweep's check reads it
                counts[v] = counts.get(v, 0) + 1
    return {"sets": [{"versions": dict(v), "runs": n} for v, n in counts.items()], "mixed": len(counts) > 1}


def write_report(
    root: str | Path,
    out: str | Path | None = None,
    budgets: Sequence[float] | None = None,
    reps: int = PROTOCOL.bootstrap_reps,
    seed: int = 0,
    plots: bool = True,
    include_short: bool = False,
    window: int = PROTOCOL.final_window,
) -> Path:
    """Load the runs under ``root``, write ``report.md``, ``report.json`` and the PNGs to ``out``
    (default ``root/report``); returns the path of ``report.md``. ``budgets``, ``include_short``, ``window``:
    see :func:`build_report`.

    :raises FileNotFoundError: no run with an evaluation under ``root``.
    :raises ValueError: a malformed run folder (naming the file), or bad ``budgets``.
    """
    root = Path(root)
    out = Path(out) if out is not None else root / "report"
    runs, load_notes = load_runs(root)
    if not runs:
        raise FileNotFoundError(f"no run folder (config.json + evaluations.jsonl) under {root}")
    report = build_report(runs, budgets, reps, seed, curves=plots, include_short=include_short, window=window)
    report["source"], report["notes"] = str(root), load_notes
    out.mkdir(parents=True, exist_ok=True)
    images: list[str] = []
    if plots:
        from sb3_prodvi.experiments.report.plots import plot_report

        images = [str(p.relative_to(out)) for p in plot_report(report, out)]
    report["plots"] = images
    (out / "report.json").write_text(json.dumps(report, indent=2))
    md = out / "report.md"
    md.write_text(format_markdown(report))
    return md
