"""``report.md``: the numbers of :func:`sb3_prodvi.experiments.report.build.build_report` as markdown tables.

Per section (family x suite), in the paper's shape: the budget rule that applied, an aggregate
table (rows: each budget's env step with its mean, IQM and tasks x runs; columns: variants;
cells ``point [lo, hi]``), then a per-task table per budget (rows: tasks, columns: variants,
cells ``mean [lo, hi] (n)``), and where a variant and its base share seeds their paired statistics
(:func:`_paired`). † marks a number that uses the last evaluation of a run that never got to the
budget (``--include-short`` only).
"""

from __future__ import annotations

from typing import Any

from sb3_prodvi.experiments.report.budgets import format_steps
from sb3_prodvi.experiments.report.paired import PLAN

__all__ = ["format_markdown"]

_FAMILY = {"td3": "TD3", "sac": "SAC"}
_SUITE = {"gym": "Gym (MuJoCo -v5)", "dmc": "DMC", "other": "other envs"}
_METRIC = {"mean": "Mean", "iqm": "IQM"}


def _cell(est: dict[str, float], fmt: str, short: bool) -> str:
    return f"{est['point']:{fmt}} [{est['lo']:{fmt}}, {est['hi']:{fmt}}]" + (" †" if short else "")


def _row(cells: list[str]) -> str:
    return "| " + " | ".join(cells) + " |"


def _aggregate_table(sec: dict[str, Any], fmt: str) -> list[str]:
    """Rows: per budget, the mean, the IQM and the tasks x runs behind them; columns: variants."""
    lines = [
        "**Mean and IQM** over runs x tasks, 95% stratified bootstrap CI",
        "",
        _row(["env steps", "metric", *sec["variants"]]),
        _row(["---"] * (len(sec["variants"]) + 2)),
    ]
    for t in sec["budgets"]:
        aggs = [t["aggregate"].get(v) for v in sec["variants"]]
        for i, metric in enumerate(("mean", "iqm")):
            lines.append(
                _row(
                    [
                        t["label"] if i == 0 else "",
                        _METRIC[metric],
                        *(_cell(a[metric], fmt, a["short"]) if a else "-" for a in aggs),
                    ]
                )
            )
        lines.append(_row(["", "tasks x runs", *(f"{len(a['tasks'])} x {a['runs_per_task']}" if a else "-" for a in aggs)]))
    return [*lines, ""]


def _beside_paper(sec: dict[str, Any], t: dict[str, Any]) -> list[str]:
    """Ours beside the paper where the paper has the (task, variant, budget): raw returns."""
    pairs = [(task, v, cell) for task in sec["tasks"] for v, cell in t["per_task"].get(task, {}).items() if "paper" in cell]
    if not pairs:
        return []
    lines = [
        f"**Beside the paper at {t['label']}**: raw episode return, mean over seeds with 95% bootstrap CI "
        f"(the paper: 5 seeds, {pairs[0][2]['paper']['source']})",
        "",
        _row(["task", "variant", "ours", "seeds", "paper", "intervals overlap"]),
        _row(["---"] * 6),
    ]
    for task, v, cell in pairs:
        p = cell["paper"]
        lines.append(
            _row(
                [
                    f"`{task}`",
                    v,
                    _cell(cell["raw"], ".0f", False),
                    str(cell["n_compared"]),
                    f"{p['mean']:.0f} [{p['lo']:.0f}, {p['hi']:.0f}]",
                    "yes" if cell["overlap"] else "**no**",
                ]
            )
        )
    if any(cell["n_compared"] < 2 for _, _, cell in pairs):
        lines += [
            "",
            "One seed has no interval: its bootstrap CI is its own score, so 'overlap' there says "
            "whether that one run lies inside the paper's interval.",
        ]
    return [*lines, ""]


def _paired(t: dict[str, Any]) -> list[str]:
    """Per variant and base: each one's means, then the paired differences, P(improvement) and, where
    the paper has both cells, the verdict of the PLAN's rule."""
    entries = t.get("paired") or []
    if not entries:
        return []
    e0 = entries[0]
    span = (e0["window_mean"] or {}).get("span")
    span_text = (
        f" ({format_steps(span[0])}-{format_steps(span[1])})"
        if span and all((e["window_mean"] or {}).get("span") == span for e in entries)
        else ""
    )
    lines = [
        f"**Paired at {t['label']}**: raw episode return, mean over the paired seeds with 95% bootstrap CI; "
        f"window: the last {e0['window']} evaluations{span_text}",
        "",
        _row(["task", "variant", "seeds", "at the budget", "final-window mean", "AUC"]),
        _row(["---"] * 6),
    ]
    for e in entries:
        for side, name in (("base", e["base"]), ("variant", e["variant"])):
            w = e["window_mean"]
            lines.append(
                _row(
                    [
                        f"`{e['task']}`",
                        name,
                        str(e["n_pairs"]),
                        _cell(e["at_budget"][f"{side}_mean"], ".0f", False),
                        _cell(w[f"{side}_mean"], ".0f", False) if w else "-",
                        _cell(e["auc"][f"{side}_mean"], ".0f", False),
                    ]
                )
            )
    lines += [
        "",
        _row(
            [
                "task",
                "variant - base",
                "pairs",
                "Δ at the budget",
                "Δ final-window mean",
                "Δ AUC",
                "P(variant > base), window means",
            ]
        ),
        _row(["---"] * 7),
    ]
    for e in entries:
        w = e["window_mean"]
        lines.append(
            _row(
                [
                    f"`{e['task']}`",
                    f"{e['variant']} - {e['base']}",
                    str(e["n_pairs"]),
                    _cell(e["at_budget"]["diff_mean"], "+.0f", False),
                    _cell(w["diff_mean"], "+.0f", False) if w else "-",
                    _cell(e["auc"]["diff_mean"], "+.0f", False),
                    _cell(e["p_improvement"], ".2f", False) if w else "-",
                ]
            )
        )
    lines.append("")
    verdicts = [e for e in entries if e["verdict"]]
    if verdicts:
        lines += [
            f"Verdict by the decision rule declared in `{PLAN}` ('What will count as what'; G = half the paper's "
            "gap at this task and budget; declared before the Walker2d-v5 0.25M runs, so applied to any other "
            "cell after the fact). P(improvement) and the AUC do not change it:",
            "",
        ]
        lines += [
            f"- `{e['task']}`, {e['variant']} vs {e['base']} (paper {e['paper']['variant']:.0f} vs "
            f"{e['paper']['base']:.0f}, gap {e['paper']['gap']:.0f}): **{e['verdict']['outcome']}**: "
            f"{e['verdict']['why']}."
            for e in verdicts
        ]
        lines.append("")
    return lines


def _section(sec: dict[str, Any]) -> list[str]:
    fmt = ".3f" if sec["suite"] == "gym" else ".1f"
    title = f"{_FAMILY[sec['family']]} · {_SUITE[sec['suite']]} — {sec['score']}"
    lines = [
        f"## {title}",
        "",
        f"Tasks: {', '.join(f'`{t}`' for t in sec['tasks'])}; "
        f"planned steps per run: {', '.join(format_steps(s) for s in sec['steps'])}.",
        "",
        f"Budgets: {sec['budget_rule']}.",
        "",
    ]
    if sec["budgets"]:
        lines += _aggregate_table(sec, fmt)
    for t in sec["budgets"]:
        lines += [
            f"**Per task at {t['label']}**: mean over seeds, 95% bootstrap CI (number of seeds)",
            "",
            _row(["task", *sec["variants"]]),
            _row(["---"] * (len(sec["variants"]) + 1)),
        ]
        for task in sec["tasks"]:
            row = t["per_task"].get(task, {})
            lines.append(
                _row(
                    [
                        f"`{task}`",
                        *(
                            f"{_cell(row[v]['mean'], fmt, row[v]['short'])} ({row[v]['n']})" if v in row else "-"
                            for v in sec["variants"]
                        ),
                    ]
                )
            )
        lines.append("")
        lines += _beside_paper(sec, t)
        lines += _paired(t)
    if sec["notes"]:
        lines += ["Notes:", "", *(f"- {n}" for n in sec["notes"]), ""]
    return lines


def format_markdown(report: dict[str, Any]) -> str:
    """The whole ``report.md``."""
    runs = report["runs"]
    partial = [r for r in runs if not r["finished"]]
    short = (
        "counts there with its last evaluation, marked † (`--include-short`)"
        if report.get("include_short")
        else "is left out of it (`--include-short` would count its last evaluation, marked †)"
    )
    lines = [
        "# ProDVI report",
        "",
        f"Recomputed by `prodvi report` from {len(runs)} runs ({len(partial)} partial) under `{report['source']}`.",
        "",
        "- Budgets: the paper's 0.25M / 0.5M / 1M env steps, each where a section's runs are planned to reach it, "
        "else fractions of each run's planned steps (`--budgets` sets them); each section says which applied.",
        "- Score of a run at a budget: its evaluation at the largest step ≤ the budget, "
        "mean over that evaluation's episodes. Gym tasks: Deep-TD3-normalised (TD3 tables) or Deep-SAC-normalised "
        "(SAC tables), `(x - random) / (deep - random)`; DMC and other envs: raw returns.",
        f"- {report['confidence']:.0%} CIs: {report['method']}, {report['reps']} replications, seed {report['seed']}. "
        f"Mean and IQM (25% trimmed mean) over all runs x tasks of a variant.",
        "- When a variant's tasks have different numbers of runs, the aggregate uses the common minimum "
        "(lowest seeds); a variant with no scored run on some task of its section has no aggregate at that "
        "budget (-); the section notes say where.",
        "- A run that never got to a budget (a partial run, without a `result.json` for its planned steps, whose "
        f"last evaluation is before it, or a run planned for fewer steps) {short}; the section notes name it.",
        f"- Paired statistics (where a variant `X+prodvi…` and `X` ran the same seeds), in raw episode return, as "
        f"declared in `{PLAN}`: per seed the score at the budget, the final-window mean (the last "
        f"{report.get('window', 10)} evaluations at or before the budget, `--window`) and the AUC (the mean of every "
        "evaluation up to the budget); Δ: variant - base on the same seed, the mean over pairs with a "
        "percentile bootstrap CI resampling pairs; P(improvement): rliable's probability of improvement on the "
        "final-window means with its bootstrap CI. Only runs that got to the budget pair.",
        "",
    ]
    revs = report.get("revisions")
    if revs:
        what = (
            f"**Mixed revisions**: these runs ran under {len(revs['counts'])} code revisions or with uncommitted "
            "changes, so they are not one experiment of one code."
            if revs["mixed"]
            else "All runs ran under one committed code revision."
        )
        lines += [
            "## Code revisions",
            "",
            what,
            "",
            _row(["revision", "runs (a resumed run counts under each revision it ran)"]),
            _row(["---"] * 2),
            *(_row([f"`{rev}`", str(n)]) for rev, n in revs["counts"].items()),
            "",
        ]
    lines += _versions(report.get("versions"))
    for sec in report["sections"]:
        lines += _section(sec)
    if partial:
        lines += [
            "## Partial runs",
            "",
            _row(["run", "env", "variant", "seed", "last evaluation", "steps"]),
            _row(["---"] * 6),
        ]
        lines += [
            _row([f"`{r['path']}`", f"`{r['env_id']}`", r["variant"], str(r["seed"]), str(r["last_step"]), str(r["steps"])])
            for r in partial
        ]
        lines.append("")
    if report.get("notes"):
        lines += ["## Left out", "", *(f"- {n}" for n in report["notes"]), ""]
    if report.get("plots"):
        lines += ["## Plots", "", *(f"- [{p}]({p})" for p in report["plots"]), ""]
    return "\n".join(lines)


def _versions(summary: dict | None) -> list[str]:
    """The package versions section: one column per version set the runs ran with."""
    if not summary or not summary["sets"]:
        return []
    sets = summary["sets"]
    what = (
        f"**Mixed package versions**: these runs ran with {len(sets)} sets of versions of the packages that change "
        "the numbers, so they are not one experiment of one software stack."
        if summary["mixed"]
        else "All runs ran with one set of versions of the packages that change the numbers."
    )
    names = sorted({name for s in sets for name in s["versions"]})
    header = ["package", *(f"set {i + 1} ({s['runs']} run{'s' * (s['runs'] != 1)})" for i, s in enumerate(sets))]
    return [
        "## Package versions",
        "",
        what,
        "",
        _row(header),
        _row(["---"] * len(header)),
        *(_row([f"`{n}`", *(s["versions"].get(n, "-") for s in sets)]) for n in names),
        "",
    ]
