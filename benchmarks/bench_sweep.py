"""Ray overhead: the same trials run by ``prodvi sweep`` (Ray local) and directly, side by side.

Two trials at a time on the machine's 2 cores, both ways, alternating which goes first:
* direct: two ``run_training`` processes started together (``multiprocessing``, spawn);
* Ray: ``run_sweep`` with ``cpus_per_trial=1`` on a local Ray instance started beforehand (its
  start-up is timed and reported apart: a sweep pays it once, not per trial).
Throughput = trials per wall-clock second; the ratio Ray / direct is the target (>= 0.9).

    python benchmarks/bench_sweep.py [--steps 3000] [--rounds 2]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import shutil
import statistics
import sys
import tempfile
import time
from dataclasses import replace

sys.path.insert(0, os.path.dirname(__file__))
from _bench_utils import publish


def _direct_trial(cfg) -> None:
    import torch

    from sb3_prodvi.experiments.run.train import run_training

    torch.set_num_threads(1)
    run_training(cfg, progress_bar=False)


def _specs(root: str, steps: int):
    from sb3_prodvi.experiments.sweep.driver import plan

    return plan(
        root,
        tasks="Hopper-v5",
        algo="td3",
        variants="backbone",
        seeds="1,2",
        steps=steps,
        learning_starts=steps // 4,
        hidden_dim=128,
        eval_freq=steps,
        eval_episodes=2,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--rounds", type=int, default=2)
    args = parser.parse_args()
    import ray

    from sb3_prodvi.experiments.sweep.driver import run_sweep

    load0 = os.getloadavg()
    t = time.perf_counter()
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    ray_start = time.perf_counter() - t
    direct, via_ray = [], []
    ctx = mp.get_context("spawn")
    for i in range(args.rounds):
        for side in ("direct", "ray") if i % 2 == 0 else ("ray", "direct"):
            root = tempfile.mkdtemp(prefix=f"bench_sweep_{side}_")
            specs = _specs(root, args.steps)
            t = time.perf_counter()
            if side == "direct":
                procs = [ctx.Process(target=_direct_trial, args=(replace(s.config),)) for s in specs]
                for p in procs:
                    p.start()
                for p in procs:
                    p.join()
                    assert p.exitcode == 0
                direct.append(len(specs) / (time.perf_counter() - t))
            else:
                counts = run_sweep(specs, progress=False)
                assert counts["done"] == len(specs)
                via_ray.append(len(specs) / (time.perf_counter() - t))
            shutil.rmtree(root)
            print(side, f"{len(specs) / (time.perf_counter() - t):.4f} trials/s", flush=True)
    ray.shutdown()
    r, d = statistics.median(via_ray), statistics.median(direct)
    publish(
        "## bench_sweep",
        [
            f"Two ProDVITD3 trials at a time (Hopper-v5, {args.steps} steps, width 128, 1 torch thread each), "
            f"{args.rounds} alternating rounds; median throughput in trials per wall-clock second.",
            "",
            "| measurement | Ray (prodvi sweep) | direct (2 processes) | ratio | target | met |",
            "|---|---|---|---|---|---|",
            f"| trials/s at 2 parallel trials | {r:.4f} | {d:.4f} | {r / d:.3f} | >= 0.9 "
            f"| {'yes' if r / d >= 0.9 else 'NO'} |",
            "",
            f"Ray local start-up (paid once per sweep, not in the ratio): {ray_start:.1f} s. Per round: Ray "
            f"{', '.join(f'{x:.4f}' for x in via_ray)}; direct {', '.join(f'{x:.4f}' for x in direct)}.",
        ],
        load0,
    )


if __name__ == "__main__":
    main()
