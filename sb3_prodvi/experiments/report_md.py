"""``report.md``: the numbers of :func:`sb3_prodvi.experiments.report.build_report` as markdown tables.

Per section (family x suite), in the paper's shape: an aggregate table per metric (rows:
variants, columns: budgets, cells ``point [lo, hi]``), then a per-task table per budget (rows:
tasks, columns: variants, cells ``mean [lo, hi] (n)``). † marks a number that uses a partial
run's last evaluation in place of one at the budget.
"""

from __future__ import annotations

from typing import Any

__all__ = ["format_markdown"]

_FAMILY = {"td3": "TD3", "sac": "SAC"}
_SUITE = {"gym": "Gym (MuJoCo -v5)", "dmc": "DMC", "other": "other envs"}
_METRIC = {"mean": "Mean", "iqm": "IQM"}


def _steps(n: float) -> str:
    for div, unit in ((1_000_000, "M"), (1_000, "k")):
        if n >= div:
            return f"{n / div:g}{unit}"
    return f"{n:g}"


def _cell(est: dict[str, float], fmt: str, partial: bool) -> str:
    return f"{est['point']:{fmt}} [{est['lo']:{fmt}}, {est['hi']:{fmt}}]" + (" †" if partial else "")


def _row(cells: list[str]) -> str:
    return "| " + " | ".join(cells) + " |"


def _budget_header(b: float, steps: list[int]) -> str:
    pct = f"{b:.0%}" if round(b * 100) == b * 100 else f"{b:g}"
    return pct + (f" ({_steps(b * steps[0])})" if len(steps) == 1 else " of each run's steps")


def _section(sec: dict[str, Any]) -> list[str]:
    fmt = ".3f" if sec["suite"] == "gym" else ".1f"
    title = f"{_FAMILY[sec['family']]} · {_SUITE[sec['suite']]} — {sec['score']}"
    lines = [f"## {title}", "", f"Tasks: {', '.join(f'`{t}`' for t in sec['tasks'])}; "
             f"run budgets: {', '.join(_steps(s) for s in sec['steps'])} steps.", ""]
    budgets = sec["budgets"]
    heads = [_budget_header(t["budget"], sec["steps"]) for t in budgets]
    for metric in ("mean", "iqm"):
        lines += [f"**{_METRIC[metric]}** over runs × tasks, 95% stratified bootstrap CI", "",
                  _row(["variant", *heads, "tasks × runs"]), _row(["---"] * (len(heads) + 2))]
        for v in sec["variants"]:
            cells, shape = [], "–"
            for t in budgets:
                a = t["aggregate"].get(v)
                cells.append(_cell(a[metric], fmt, a["partial"]) if a else "–")
                if a:
                    shape = f"{len(a['tasks'])} × {a['runs_per_task']}"
            lines.append(_row([v, *cells, shape]))
        lines.append("")
    for t, head in zip(budgets, heads):
        lines += [f"**Per task at {head}**: mean over seeds, 95% bootstrap CI (number of seeds)", "",
                  _row(["task", *sec["variants"]]), _row(["---"] * (len(sec["variants"]) + 1))]
        for task in sec["tasks"]:
            row = t["per_task"].get(task, {})
            lines.append(_row([f"`{task}`", *(f"{_cell(row[v]['mean'], fmt, row[v]['partial'])} ({row[v]['n']})"
                                              if v in row else "–" for v in sec["variants"])]))
        lines.append("")
    if sec["notes"]:
        lines += ["Notes:", "", *(f"- {n}" for n in sec["notes"]), ""]
    return lines


def format_markdown(report: dict[str, Any]) -> str:
    """The whole ``report.md``."""
    runs = report["runs"]
    partial = [r for r in runs if not r["finished"]]
    lines = [
        "# ProDVI report", "",
        f"Recomputed by `prodvi report` from {len(runs)} runs ({len(partial)} partial) under `{report['source']}`.",
        "",
        f"- Score of a run at a budget (a fraction of its `steps`): its evaluation at the largest step ≤ the budget, "
        f"mean over that evaluation's episodes. Gym tasks: Deep-TD3-normalised (TD3 tables) or Deep-SAC-normalised "
        f"(SAC tables), `(x - random) / (deep - random)`; DMC and other envs: raw returns.",
        f"- {report['confidence']:.0%} CIs: {report['method']}, {report['reps']} replications, seed {report['seed']}. "
        f"Mean and IQM (25% trimmed mean) over all runs × tasks of a variant.",
        "- When a variant's tasks have different numbers of runs, the aggregate uses the common minimum "
        "(lowest seeds); the section notes say where.",
        "- †: includes a partial run (no `result.json`) that stopped before that budget; its last evaluation is used.",
        "",
    ]
    for sec in report["sections"]:
        lines += _section(sec)
    if partial:
        lines += ["## Partial runs", "", _row(["run", "env", "variant", "seed", "last evaluation", "steps"]),
                  _row(["---"] * 6)]
        lines += [_row([f"`{r['path']}`", f"`{r['env_id']}`", r["variant"], str(r["seed"]), str(r["last_step"]),
                        str(r["steps"])]) for r in partial]
        lines.append("")
    if report.get("notes"):
        lines += ["## Left out", "", *(f"- {n}" for n in report["notes"]), ""]
    if report.get("plots"):
        lines += ["## Plots", "", *(f"- [{p}]({p})" for p in report["plots"]), ""]
    return "\n".join(lines)
