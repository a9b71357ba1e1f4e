"""PNG plots of ``prodvi report`` (matplotlib, Agg backend), drawn from ``report.json``'s numbers.

Per section (family x suite), in ``OUT/plots/``:

* ``<family>_<suite>_curves.png`` — a panel per task: mean over seeds vs env steps with its 95%
  bootstrap band, one line per variant;
* ``<family>_<suite>_aggregate_iqm.png`` — IQM over runs x tasks vs the fraction of the budget,
  with its 95% stratified bootstrap band;
* ``<family>_<suite>_intervals_<budget>.png`` — mean and IQM with 95% CIs per variant at a budget.

Only drawing happens here; the statistics are computed by :mod:`.report` / :mod:`.aggregate`.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from sb3_prodvi._extras import require

__all__ = ["plot_report", "plot_curves", "plot_intervals"]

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
        label = v + (" (partial)" if c.get("partial") else "")
        ax.plot(c["x"], c["point"], color=colors[v], label=label, lw=1.6)
        ax.fill_between(c["x"], c["lo"], c["hi"], color=colors[v], alpha=0.2, lw=0)
    ax.grid(alpha=0.3)


def plot_curves(path: Path, title: str, panels: dict[str, dict[str, Any]], variants: list[str],
                xlabel: str, ylabel: str) -> Path:
    """One panel per key of ``panels`` (``{panel: {variant: {"x", "point", "lo", "hi"}}}``)."""
    plt = _pyplot()
    n = max(len(panels), 1)
    cols = min(n, 4)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows + 0.6), squeeze=False)
    colors = _colors(variants)
    for ax, (name, curves) in zip(axes.flat, panels.items()):
        _draw(ax, curves, colors)
        ax.set_title(name, fontsize=10)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
    for ax in list(axes.flat)[len(panels):]:
        ax.axis("off")
    handles, labels = {}, {}
    for ax in axes.flat:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(lab, h)
            labels[lab] = lab
    fig.legend(list(handles.values()), list(labels), loc="lower center", ncol=min(len(handles), 5), frameon=False)
    fig.suptitle(title)
    fig.tight_layout(rect=(0, 0.08 if rows == 1 else 0.05, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_intervals(path: Path, title: str, aggregate: dict[str, Any], variants: list[str], xlabel: str) -> Path:
    """Mean and IQM with CIs, a row per variant (rliable's interval-plot layout, without seaborn)."""
    plt = _pyplot()
    shown = [v for v in variants if v in aggregate]
    colors = _colors(variants)
    fig, axes = plt.subplots(1, 2, figsize=(8.5, 0.55 * len(shown) + 1.4), sharey=True)
    for ax, metric in zip(axes, ("mean", "iqm")):
        for i, v in enumerate(shown):
            e = aggregate[v][metric]
            ax.barh(i, e["hi"] - e["lo"], left=e["lo"], height=0.6, color=colors[v], alpha=0.75)
            ax.vlines(e["point"], i - 0.3, i + 0.3, color="black", lw=1.5)
        ax.set_title("IQM" if metric == "iqm" else "Mean")
        ax.set_xlabel(xlabel)
        ax.grid(axis="x", alpha=0.3)
    axes[0].set_yticks(range(len(shown)), [v + (" †" if aggregate[v]["partial"] else "") for v in shown])
    axes[0].invert_yaxis()
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_report(report: dict[str, Any], out: Path) -> list[Path]:
    """All PNGs of a report (see the module docstring); returns their paths."""
    folder = Path(out) / "plots"
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for sec in report["sections"]:
        name = f"{sec['family']}_{sec['suite']}"
        head = f"{_TITLE[sec['family']]} · {_TITLE[sec['suite']]}"
        ylabel = sec["score"]
        curves = sec.get("curves") or {}
        if curves.get("per_task"):
            written.append(plot_curves(folder / f"{name}_curves.png", f"{head}: mean over seeds, 95% bootstrap CI",
                                       curves["per_task"], sec["variants"], "env steps", ylabel))
        if curves.get("aggregate_iqm"):
            written.append(plot_curves(folder / f"{name}_aggregate_iqm.png",
                                       f"{head}: IQM over runs × tasks, 95% stratified bootstrap CI",
                                       {f"{len(sec['tasks'])} tasks": curves["aggregate_iqm"]}, sec["variants"],
                                       "fraction of the budget", f"IQM {ylabel}"))
        for table in sec["budgets"]:
            if table["aggregate"]:
                b = table["budget"]
                written.append(plot_intervals(folder / f"{name}_intervals_{b:g}.png",
                                              f"{head} at {b:g} of the budget (95% CIs)", table["aggregate"],
                                              sec["variants"], ylabel))
    return written
