"""PNG plots of ``prodvi report`` (matplotlib, Agg backend), drawn from ``report.json``'s numbers.

Per section (family x suite), in ``OUT/plots/``:

* ``<family>_<suite>_curves.png`` — a panel per task: mean over seeds vs env steps with its 95%
  bootstrap band, one line per variant, and the paper's cells of that task and variant as
  diamonds with their CIs (:mod:`sb3_prodvi.paper_results`);
* ``<family>_<suite>_aggregate_iqm.png`` — IQM over runs x tasks vs the fraction of the planned steps,
  with its 95% stratified bootstrap band;
* ``<family>_<suite>_intervals.png`` — mean and IQM with 95% CIs per variant, a row per budget
  (titled with its env step, e.g. ``0.25M``);
* ``<family>_<suite>_paired.png`` — where a variant and its base share seeds: a row per task and
  pair, a column per paired difference (at the budget, of the final-window means, of the AUC) and
  one for P(improvement); in each panel a line per budget, each seed's difference a dot, the mean
  a tick and its 95% CI a bar; G (half the paper's gap) a red cross where the paper has the cell.

Only drawing happens here; the statistics are computed by :mod:`sb3_prodvi.experiments.report.build` /
:mod:`sb3_prodvi.experiments.report.aggregate`.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from sb3_prodvi._extras import require
from sb3_prodvi.hyperparams import PROTOCOL

__all__ = ["plot_curves", "plot_intervals", "plot_paired", "plot_report"]

_TITLE = {"td3": "TD3", "sac": "SAC", "gym": "Gym", "dmc": "DMC", "other": "other"}


def _pyplot():
    matplotlib = require("matplotlib", "plots", "prodvi report plots")
    matplotlib.use("Agg")
    return require("matplotlib.pyplot", "plots", "prodvi report plots")


def _colors(variants: list[str]) -> dict[str, Any]:
    plt = _pyplot()
    cmap = plt.get_cmap("tab10")
    return {v: cmap(i % 10) for i, v in enumerate(variants)}


def _draw(ax, curves: dict[str, Any], colors: dict[str, Any]) -> None:
    for v, c in curves.items():
        for run in c.get("runs", []):  # thin: one seed each
            ax.plot(run["x"], run["y"], color=colors[v], lw=0.6, alpha=0.35)
        ax.plot(c["x"], c["point"], color=colors[v], lw=1.6)
        ax.fill_between(c["x"], c["lo"], c["hi"], color=colors[v], alpha=0.2, lw=0)
    ax.grid(alpha=0.3)


def _legend(fig, variants: list[str], colors: dict[str, Any], partial: set[str], seeds: bool = False) -> None:
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color=colors[v], lw=2) for v in variants]
    labels = [v + (" (partial)" if v in partial else "") for v in variants]
    if seeds:
        handles.append(Line2D([], [], color="grey", lw=0.6, alpha=0.6))
        labels.append("one seed each")
    fig.legend(handles, labels, loc="lower center", ncol=min(len(handles), 4), frameon=False)


def plot_curves(
    path: Path,
    title: str,
    panels: dict[str, dict[str, Any]],
    variants: list[str],
    xlabel: str,
    ylabel: str,
    points: dict[str, dict[str, list[dict[str, float]]]] | None = None,
) -> Path:
    """One panel per key of ``panels`` (``{panel: {variant: {"x", "point", "lo", "hi", "partial"}}}``);
    a partial variant's curve stops at its partial runs' last evaluation; each seed's own curve
    (``"runs"``: ``[{"seed", "x", "y"}]``, when given) is drawn thin, to its own last evaluation.
    ``points``: the paper's cells per panel and variant (``{"x", "point", "lo", "hi"}``), drawn as
    diamonds with CI bars in the variant's colour."""
    plt = _pyplot()
    n = max(len(panels), 1)
    cols = min(n, 4)
    rows = math.ceil(n / cols)
    seeds = any(c.get("runs") for curves in panels.values() for c in curves.values())
    legend_rows = math.ceil((len(variants) + seeds) / 4)
    fig, axes = plt.subplots(rows, cols, figsize=(max(4.2 * cols, 7.0), 3.2 * rows + 0.5 + 0.3 * legend_rows), squeeze=False)
    colors = _colors(variants)
    for ax, (name, curves) in zip(axes.flat, panels.items(), strict=False):  # the grid may have spare axes
        _draw(ax, curves, colors)
        for v, pts in (points or {}).get(name, {}).items():
            if v in colors:
                ax.errorbar(
                    [p["x"] for p in pts],
                    [p["point"] for p in pts],
                    fmt="D",
                    ms=5,
                    capsize=3,
                    color=colors[v],
                    yerr=[[p["point"] - p["lo"] for p in pts], [p["hi"] - p["point"] for p in pts]],
                )
        ax.set_title(name, fontsize=10)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
    for ax in list(axes.flat)[len(panels) :]:
        ax.axis("off")
    partial = {v for curves in panels.values() for v, c in curves.items() if c.get("partial")}
    _legend(fig, [v for v in variants if any(v in c for c in panels.values())], colors, partial, seeds)
    fig.suptitle(title)
    fig.tight_layout(rect=(0, (0.06 + 0.04 * legend_rows) / rows, 1, 1))
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_intervals(path: Path, title: str, tables: list[dict[str, Any]], variants: list[str], xlabel: str) -> Path:
    """Mean and IQM with 95% CIs: a row of two panels per budget, a bar per variant (rliable's
    interval-plot layout, drawn without seaborn); the point estimate is a black tick, † marks a
    number that uses the last evaluation of a run that never got to the budget (``--include-short``)."""
    plt = _pyplot()
    tables = [t for t in tables if t["aggregate"]]
    shown = [v for v in variants if any(v in t["aggregate"] for t in tables)]
    colors = _colors(variants)
    fig, axes = plt.subplots(
        len(tables), 2, figsize=(9.0, (0.45 * len(shown) + 0.9) * len(tables) + 0.6), sharey=True, sharex="col", squeeze=False
    )
    for row, table in zip(axes, tables, strict=True):
        agg = table["aggregate"]
        for ax, metric in zip(row, ("mean", "iqm"), strict=True):
            for i, v in enumerate(shown):
                if v not in agg:
                    continue
                e = agg[v][metric]
                ax.barh(i, e["hi"] - e["lo"], left=e["lo"], height=0.6, color=colors[v], alpha=0.75)
                ax.plot([e["point"]], [i], marker="|", markersize=14, mew=2, color="black")
                if agg[v]["short"]:
                    ax.annotate(" †", (e["hi"], i), va="center")
            ax.set_title(f"{'IQM' if metric == 'iqm' else 'Mean'} at {table['label']}", fontsize=10)
            ax.grid(axis="x", alpha=0.3)
            ax.use_sticky_edges = False  # bars would pin the x limits to their edges
            ax.margins(x=0.08)
        row[0].set_yticks(range(len(shown)), shown)
    axes[0, 0].invert_yaxis()
    for ax in axes[-1]:
        ax.set_xlabel(xlabel)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


_PAIRED_COLUMNS = (
    ("at_budget", "Δ at the budget"),
    ("window_mean", "Δ final-window mean"),
    ("auc", "Δ AUC"),
    ("p_improvement", "P(variant > base)"),
)


def _paired_panel(ax, rows: list[tuple[str, dict[str, Any]]], key: str) -> None:
    """One column of :func:`plot_paired`: a line per budget (label, entry)."""
    for i, (_, e) in enumerate(rows):
        stat = e.get(key)
        if not stat:
            continue
        est = stat if key == "p_improvement" else stat["diff_mean"]
        ax.plot([est["lo"], est["hi"]], [i, i], color="tab:blue", lw=5, alpha=0.45, solid_capstyle="butt")
        ax.plot([est["point"]], [i], marker="|", markersize=14, mew=2, color="black")
        if key != "p_improvement":
            ax.plot(stat["diff"], [i] * len(stat["diff"]), "o", ms=4, color="tab:orange", alpha=0.8)
        if key == "window_mean" and e.get("paper"):
            ax.plot([e["paper"]["G"]], [i], marker="x", ms=8, mew=2, color="tab:red")
    ax.axvline(0.5 if key == "p_improvement" else 0.0, color="grey", lw=1, ls="--")
    if key == "p_improvement":
        ax.set_xlim(-0.05, 1.05)
    ax.grid(axis="x", alpha=0.3)


def plot_paired(path: Path, title: str, tables: list[dict[str, Any]]) -> Path:
    """The paired statistics of a section's budgets (see the module docstring): raw returns."""
    plt = _pyplot()
    pairs: dict[tuple[str, str, str], list[tuple[str, dict[str, Any]]]] = {}
    for t in tables:
        for e in t.get("paired") or []:
            pairs.setdefault((e["task"], e["variant"], e["base"]), []).append((t["label"], e))
    fig, axes = plt.subplots(
        len(pairs),
        len(_PAIRED_COLUMNS),
        squeeze=False,
        sharey="row",
        figsize=(15.0, sum(0.45 * len(r) + 1.2 for r in pairs.values()) + 0.6),
    )
    for row, ((task, variant, base), rows) in zip(axes, pairs.items(), strict=True):
        for ax, (key, name) in zip(row, _PAIRED_COLUMNS, strict=True):
            _paired_panel(ax, rows, key)
            ax.set_title(f"{task}: {name}", fontsize=9)
        row[0].set_yticks(range(len(rows)), [label for label, _ in rows])
        row[0].set_ylabel(f"{variant} - {base}", fontsize=8)
        row[0].invert_yaxis()
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_report(report: dict[str, Any], out: Path) -> list[Path]:
    """All PNGs of a report (see the module docstring), replacing the PNGs in ``out/plots``; returns their paths."""
    folder = Path(out) / "plots"
    folder.mkdir(parents=True, exist_ok=True)
    for stale in folder.glob("*.png"):  # a previous report's plots (other budgets, sections)
        stale.unlink()
    written = []
    for sec in report["sections"]:
        name = f"{sec['family']}_{sec['suite']}"
        head = f"{_TITLE[sec['family']]} · {_TITLE[sec['suite']]}"
        ylabel = sec["score"]
        curves = sec.get("curves") or {}
        if curves.get("per_task"):
            paper = curves.get("paper") or None
            written.append(
                plot_curves(
                    folder / f"{name}_curves.png",
                    f"{head}: mean over seeds, {PROTOCOL.confidence:.0%} bootstrap CI"
                    + ("; ◆ the paper (5 seeds, 95% CI)" if paper else ""),
                    curves["per_task"],
                    sec["variants"],
                    "env steps",
                    ylabel,
                    points=paper,
                )
            )
        if curves.get("aggregate_iqm"):
            written.append(
                plot_curves(
                    folder / f"{name}_aggregate_iqm.png",
                    f"{head}: IQM over runs x tasks, {PROTOCOL.confidence:.0%} CI",
                    {f"{len(sec['tasks'])} tasks": curves["aggregate_iqm"]},
                    sec["variants"],
                    "fraction of the planned steps",
                    f"IQM {ylabel}",
                )
            )
        if any(t["aggregate"] for t in sec["budgets"]):
            written.append(
                plot_intervals(
                    folder / f"{name}_intervals.png",
                    f"{head}: 95% stratified bootstrap CIs",
                    sec["budgets"],
                    sec["variants"],
                    ylabel,
                )
            )
        if any(t.get("paired") for t in sec["budgets"]):
            written.append(
                plot_paired(
                    folder / f"{name}_paired.png",
                    f"{head}: paired differences (variant - base, same seed; raw return): "
                    "• a seed, | the mean, bar its 95% bootstrap CI; x G, half the paper's gap",
                    sec["budgets"],
                )
            )
    return written
