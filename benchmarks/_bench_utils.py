"""Timing and reporting helpers shared by the benchmark scripts.

The machine the benchmarks run on is shared (2 cores, other processes come and go), so:

* every measurement is a pair (ours, reference) timed in **alternating rounds** — the order
  flips each round — and the reported rate is the median over rounds;
* each timing records both wall-clock and CPU time of this process. With one torch thread
  (the benchmarks' default) CPU time is what the work costs and barely moves with other
  processes' load, so it is the primary measure; wall clock is reported next to it.
"""

from __future__ import annotations

import os
import platform
import re
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import datetime, timezone
from functools import partial
from pathlib import Path

RESULTS = Path(__file__).with_name("RESULTS.md")


@dataclass
class Rates:
    """Per-round rates (units per second) of one side of a measurement."""

    cpu: list[float] = field(default_factory=list)
    wall: list[float] = field(default_factory=list)

    @property
    def median_cpu(self) -> float:
        return statistics.median(self.cpu)

    @property
    def median_wall(self) -> float:
        return statistics.median(self.wall)


def timed(fn: Callable[[], object]) -> tuple[float, float]:
    """(wall, CPU) seconds spent in ``fn()``."""
    wall, cpu = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - wall, time.process_time() - cpu


def alternate(
    rounds: int, units_per_round: int, ours: Callable[[int], object], reference: Callable[[int], object]
) -> tuple[Rates, Rates]:
    """Time ``ours(n)`` and ``reference(n)`` in ``rounds`` alternating rounds of ``n`` units each.

    Round ``i`` runs ours first when ``i`` is even and the reference first when it is odd, so a
    slow phase of the machine hits both sides alike. Returns the per-round rates of each side.
    """
    rates = {"ours": Rates(), "reference": Rates()}
    sides = {"ours": ours, "reference": reference}
    for i in range(rounds):
        order = ("ours", "reference") if i % 2 == 0 else ("reference", "ours")
        for name in order:
            wall, cpu = timed(partial(sides[name], units_per_round))
            rates[name].wall.append(units_per_round / wall)
            rates[name].cpu.append(units_per_round / max(cpu, 1e-9))
    return rates["ours"], rates["reference"]


@dataclass
class Row:
    """One line of the results table."""

    measurement: str
    ours: str
    reference: str
    ratio: float
    target: str  # ">= 0.85" or "<= 0.05"
    wall_ratio: float | None = None

    @property
    def met(self) -> bool:
        op, value = self.target.split()
        return self.ratio >= float(value) if op == ">=" else self.ratio <= float(value)


def ratio_row(name: str, unit: str, ours: Rates, ref: Rates, target: str) -> Row:
    """A row comparing two sides by their median CPU-time rates (wall-clock ratio alongside)."""
    return Row(
        name,
        f"{ours.median_cpu:.2f} {unit}",
        f"{ref.median_cpu:.2f} {unit}",
        ours.median_cpu / ref.median_cpu,
        target,
        wall_ratio=ours.median_wall / ref.median_wall,
    )


def spread(rates: Rates) -> str:
    """Range of the per-round CPU rates and the wall-clock median, for the detail lines."""
    return f"CPU {min(rates.cpu):.2f}-{max(rates.cpu):.2f}, wall median {rates.median_wall:.2f}"


def format_table(rows: list[Row]) -> str:
    """A markdown table: measurement, ours, reference, ratio, target, met."""
    lines = [
        "| measurement | ours | reference | ratio (CPU) | ratio (wall) | target | met |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        wall = "" if r.wall_ratio is None else f"{r.wall_ratio:.3f}"
        lines.append(
            f"| {r.measurement} | {r.ours} | {r.reference} | {r.ratio:.3f} | {wall} | {r.target} | "
            f"{'yes' if r.met else 'NO'} |"
        )
    return "\n".join(lines)


def machine_description(threads: int, load_before: tuple[float, ...], load_after: tuple[float, ...]) -> str:
    """One line naming the machine, library versions, torch threads and the load (``os.getloadavg()``)."""
    import stable_baselines3
    import torch

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return (
        f"{datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC; {os.cpu_count()} cores ({cpu}); "
        f"Python {platform.python_version()}, torch {torch.__version__}, SB3 {stable_baselines3.__version__}; "
        f"torch threads {threads}; load average (1 min) {load_before[0]:.1f} at start, {load_after[0]:.1f} at end, "
        f"5-min {load_after[1]:.1f} at end (machine shared with other engineers' processes)"
    )


def write_section(section: str, body: str, path: Path = RESULTS) -> None:
    """Replace (or append) only the ``section`` (e.g. ``"## bench_backbone"``) of RESULTS.md."""
    text = path.read_text() if path.exists() else "# Benchmark results\n"
    block = f"{section}\n\n{body.rstrip()}\n"
    pattern = re.compile(rf"^{re.escape(section)}\n.*?(?=^## |\Z)", re.S | re.M)
    if pattern.search(text):
        text = pattern.sub(lambda _: block + "\n", text, count=1).rstrip() + "\n"
    else:
        text = text.rstrip() + "\n\n" + block
    tmp = path.with_suffix(".md.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)  # other benchmarks write their own sections: never leave a half file


def publish(section: str, lines: list[str], load_before: tuple[float, ...], threads: int = 1) -> str:
    """``lines`` and the machine's line (:func:`machine_description`) as ``section`` of RESULTS.md, printed too."""
    body = "\n".join([*lines, "", machine_description(threads, load_before, os.getloadavg())])
    write_section(section, body)
    print(body)
    return body
