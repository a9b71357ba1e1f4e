"""The test suite's wall clock with one pytest process (``-n 0``) vs a pytest-xdist worker per CPU.

``pyproject.toml``'s addopts run the suite with ``-n logical --dist loadgroup`` (a file in one worker, the
files that start Ray together in one, ``tests/conftest.py``). This runs the same test files both ways in
one run, the order flipped each round, and prints the wall clock, the CPU seconds of pytest and its
children, and their ratio (the cores kept busy on average).

    python benchmarks/bench_suite_workers.py                  # a mixed subset of the suite, 2 rounds
    python benchmarks/bench_suite_workers.py --all --rounds 1 # the whole suite (about 35 min on 2 cores)

The CPU seconds are ``getrusage(RUSAGE_CHILDREN)``: the processes waited for (pytest, its workers and the
subprocesses they reap); Ray's daemons are not all among them.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, os.path.dirname(__file__))
from _bench_utils import publish

REPO = Path(__file__).resolve().parents[1]
# one of each kind the suite holds: trainings in subprocesses killed at checkpoints, Ray sweeps, the docs
# build and its examples, exact resumes, the sandbox's hostile programs, the buffer, TD3, distillation, the zoo
SUBSET = (
    "tests/test_checkpoint_faults.py",
    "tests/test_sweep_ray.py",
    "tests/test_docs.py",
    "tests/test_resume_exact.py",
    "tests/test_sandbox_hostile.py",
    "tests/test_lap.py",
    "tests/test_td3.py",
    "tests/test_distill.py",
    "tests/test_zoo.py",
)


def run_pytest(workers: str, files: list[str]) -> tuple[float, float, str]:
    """(wall s, CPU s of the children, pytest's last line) of one ``python -m pytest -q -n <workers>``."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-n", workers, *files], cwd=REPO, capture_output=True, text=True
    )
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    last = proc.stdout.strip().splitlines()[-1] if proc.stdout.strip() else proc.stderr[-300:]
    if proc.returncode != 0:
        raise SystemExit(f"pytest -n {workers} failed ({proc.returncode}): {last}")
    return wall, cpu, last


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--all", action="store_true", help="the whole suite, not the subset")
    parser.add_argument("--rounds", type=int, default=2, help="rounds of both sides, the order flipped each round")
    parser.add_argument("--workers", default="logical", help="the parallel side's -n (default: a worker per CPU)")
    args = parser.parse_args()
    if args.workers in ("0", "1"):
        parser.error("--workers: the parallel side needs 2 or more workers (or auto/logical)")
    files = [] if args.all else list(SUBSET)
    load0 = os.getloadavg()
    sides = {"0": [], args.workers: []}
    for i in range(args.rounds):
        for workers in ("0", args.workers) if i % 2 == 0 else (args.workers, "0"):
            wall, cpu, last = run_pytest(workers, files)
            sides[workers].append((wall, cpu))
            print(f"round {i + 1}, -n {workers}: {wall:.0f} s wall, {cpu:.0f} s CPU ({last})", flush=True)
    serial, parallel = (min(sides[w], key=lambda r: r[0]) for w in ("0", args.workers))
    lines = [
        "| pytest | wall | CPU (pytest and children) | cores busy on average |",
        "|---|---|---|---|",
        f"| `-n 0` | {serial[0]:.0f} s | {serial[1]:.0f} s | {serial[1] / serial[0]:.2f} |",
        f"| `-n {args.workers}` | {parallel[0]:.0f} s | {parallel[1]:.0f} s | {parallel[1] / parallel[0]:.2f} |",
        "",
        f"Wall clock `-n 0` / `-n {args.workers}`: **{serial[0] / parallel[0]:.2f}** "
        f"(the faster of {args.rounds} round(s) each).",
    ]
    publish(
        "## bench_suite_workers",
        [
            f"The same test files ({'the whole suite' if args.all else ', '.join(Path(f).stem for f in SUBSET)}) run by "
            f"one pytest process and by pytest-xdist workers, in one run, the order flipped each round.",
            "",
            *lines,
        ],
        load0,
    )


if __name__ == "__main__":
    main()
