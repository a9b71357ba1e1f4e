"""DMControl wrapper overhead: env steps/s of ``make_env`` vs raw dm_control with action repeat 2.

Measured side by side in one run, on the same pre-drawn random actions:

* **stack**: ``make_env("dm_control/dog-run-v0")`` — shimmy + action repeat 2 + dict
  flattening + ``Monitor`` + ``DummyVecEnv`` + ``NormMethodVecEnv`` (training, so statistics
  are updated at every episode end);
* **raw**: ``dm_control.suite.load("dog", "run")`` with two ``env.step`` per agent step and a
  ``reset()`` at the end of each episode.

The two alternate every ``CHUNK`` agent steps so that load from other processes hits both
alike. The reported ratio is stack steps/s ÷ raw steps/s over all rounds, in CPU time of this
process (the primary measure on a shared machine; wall clock is printed too), target >= 0.9;
the per-round median is printed too. Results are written to the ``## bench_dmc`` section of ``benchmarks/RESULTS.md``.

Usage: ``python benchmarks/bench_dmc.py [--task dog-run] [--rounds 6] [--steps 500]``
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from datetime import datetime, timezone

import numpy as np
from _bench_utils import RESULTS, write_section  # benchmarks/ is the script dir

from sb3_prodvi.envs import make_env
from sb3_prodvi.hyperparams import DMC

TARGET = 0.9
CHUNK = 50  # agent steps per alternation between raw and stack
SECTION = "## bench_dmc"


def _clocks() -> np.ndarray:
    return np.array([time.perf_counter(), time.process_time()])


def time_raw(env, actions: np.ndarray, repeat: int) -> np.ndarray:
    """(wall, CPU) seconds for ``len(actions)`` agent steps of raw dm_control (``repeat`` frames each)."""
    start = _clocks()
    for action in actions:
        for _ in range(repeat):
            timestep = env.step(action)
            if timestep.last():
                break
        if timestep.last():
            env.reset()
    return _clocks() - start


def time_stack(venv, actions: np.ndarray) -> np.ndarray:
    """(wall, CPU) seconds for ``len(actions)`` agent steps through the full ``make_env`` stack."""
    start = _clocks()
    for action in actions:
        venv.step(action[None])
    return _clocks() - start


def run(task: str, rounds: int, steps: int, seed: int = 0) -> dict:
    from dm_control import suite

    domain, task_name = task.split("-", 1)
    env_id = f"dm_control/{task}-v0"
    raw = suite.load(domain, task_name, task_kwargs={"random": seed})
    raw.reset()
    venv = make_env(env_id, seed=seed)
    venv.reset()
    spec = raw.action_spec()
    rng = np.random.default_rng(seed)
    # Warm-up (JIT-free, but first steps touch caches and allocate).
    warm = rng.uniform(spec.minimum, spec.maximum, size=(20, *spec.shape)).astype(np.float32)
    time_raw(raw, warm, DMC.action_repeat)
    time_stack(venv, warm)

    raw_times, stack_times = [], []  # per round: (wall, CPU) seconds
    for _ in range(rounds):
        actions = rng.uniform(spec.minimum, spec.maximum, size=(steps, *spec.shape)).astype(np.float32)
        # Alternate in chunks of CHUNK agent steps, so both see the same machine load.
        raw_t, stack_t = np.zeros(2), np.zeros(2)
        for chunk in np.array_split(actions, max(1, steps // CHUNK)):
            raw_t += time_raw(raw, chunk, DMC.action_repeat)
            stack_t += time_stack(venv, chunk)
        raw_times.append(raw_t)
        stack_times.append(stack_t)
    venv.close()
    total = rounds * steps
    raw_sum, stack_sum = np.sum(raw_times, axis=0), np.sum(stack_times, axis=0)
    return {
        "env_id": env_id,
        "rounds": rounds,
        "steps": steps,
        "raw_sps_wall": total / raw_sum[0],
        "stack_sps_wall": total / stack_sum[0],
        "raw_sps_cpu": total / raw_sum[1],
        "stack_sps_cpu": total / stack_sum[1],
        "ratio_wall": raw_sum[0] / stack_sum[0],
        "ratio": raw_sum[1] / stack_sum[1],
        "median_round_ratio": statistics.median(r[1] / s[1] for r, s in zip(raw_times, stack_times, strict=True)),
        "load": os.getloadavg()[0],
    }


def format_report(res: dict) -> str:
    met = "MET" if res["ratio"] >= TARGET else "NOT MET"
    return "\n".join(
        [
            f"`python benchmarks/bench_dmc.py --task {res['env_id'].split('/')[1][:-3]} --rounds {res['rounds']} "
            f"--steps {res['steps']}`",
            "",
            f"Task {res['env_id']}, action repeat {DMC.action_repeat}, {res['rounds']} rounds x "
            f"{res['steps']} agent steps per method, alternating every {CHUNK} steps "
            f"({datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC, {platform.machine()}, "
            f"Python {platform.python_version()}, 1-min load average {res['load']:.1f}).",
            "",
            "| measurement | agent steps/s (CPU time) | agent steps/s (wall clock) |",
            "|---|---|---|",
            f"| raw dm_control (2 x env.step per agent step) | {res['raw_sps_cpu']:.1f} | {res['raw_sps_wall']:.1f} |",
            f"| make_env stack (shimmy + repeat + flatten + Monitor + NormMethod) | {res['stack_sps_cpu']:.1f} "
            f"| {res['stack_sps_wall']:.1f} |",
            "",
            f"Ratio stack / raw (CPU time): **{res['ratio']:.3f}** (median over rounds "
            f"{res['median_round_ratio']:.3f}; wall clock {res['ratio_wall']:.3f}); target >= {TARGET}: **{met}**.",
            "CPU time of this process is the primary measure: the machine is shared, and wall-clock",
            "rates move with other processes' load.",
        ]
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="dog-run", help="DMC domain-task, e.g. dog-run, humanoid-walk")
    parser.add_argument("--rounds", type=int, default=6)
    parser.add_argument("--steps", type=int, default=500, help="agent steps per round and method")
    parser.add_argument("--no-write", action="store_true", help="do not update benchmarks/RESULTS.md")
    args = parser.parse_args()
    report = format_report(run(args.task, args.rounds, args.steps))
    print(report)
    if not args.no_write:
        write_section(SECTION, report)
        print(f"\nwritten to {RESULTS}")


if __name__ == "__main__":
    main()
