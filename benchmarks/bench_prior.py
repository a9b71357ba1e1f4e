"""Prior execution throughput: per-sample vs batched, and sandboxed vs in-process (issue 3.8).

Measured side by side in one run on the shipped Hopper prior (``load_prior("Hopper-v5")``;
a built-in vectorised Hopper-like program stands in if no prior is shipped, and the output
says so). Each measurement is repeated and the best repetition kept, with the in-process and
sandboxed runs interleaved, because the machine is shared and noisy.

Targets: batched >= 1M samples/s, batched >= 50x per-sample, sandboxed / in-process >= 0.8
(batched). The in-process baseline runs the program in this process, which is acceptable only
because the shipped prior is reviewed code and passes the static gate first.

Usage: python benchmarks/bench_prior.py [--rows 1048576] [--sample-rows 4000] [--repeats 5]
       [--no-write]    (otherwise the output replaces ``## bench_prior`` in RESULTS.md)

``--memory`` instead measures distillation memory (issue 7, item 6): for each env and N, a
fresh child process builds the synthetic data of the shipped prior through the sandbox and
pretrains the paper-width encoder+decoder on it (``--memory-epochs``, default 1), while this
process samples the RSS of the child and all its descendants (the sandbox workers) from /proc
every 50 ms. The peak of the tree's summed RSS is reported (shared pages, e.g. the workers'
shared memory, count once per process: an upper bound), with PSS beside it. The output replaces
``## bench_prior memory`` in RESULTS.md.

    python benchmarks/bench_prior.py --memory [--memory-envs Humanoid-v5,dm_control/dog-run-v0]
           [--memory-n 100000,300000,1000000] [--memory-epochs 1]
"""

from __future__ import annotations

import argparse
import io
import json
import os
import platform
import subprocess
import sys
import threading
import time
from contextlib import redirect_stdout

import numpy as np
from _bench_utils import RESULTS, write_section  # benchmarks/ is the script dir

from sb3_prodvi.hyperparams import NETWORK, PRODVI
from sb3_prodvi.sandbox import PriorSandbox, static_check

SECTION = "## bench_prior"
MEMORY_SECTION = "## bench_prior memory"

FALLBACK_HOPPER_LIKE = """
import numpy as np

DT, GEAR = 0.008, 200.0
INERTIA = np.array([8.0, 2.5, 1.5])

def do_simulation(observation, action):
    o = np.asarray(observation, dtype=np.float64)
    a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
    nxt = o.copy()
    qacc = GEAR * a / INERTIA - o[..., 8:11] - 9.81 * np.sin(o[..., 2:5])
    nxt[..., 8:11] = np.clip(o[..., 8:11] + DT * qacc, -10, 10)
    nxt[..., 2:5] = o[..., 2:5] + DT * nxt[..., 8:11]
    nxt[..., 5] = np.clip(o[..., 5] + DT * np.cos(o[..., 1]) * a.sum(axis=-1), -10, 10)
    nxt[..., 6] = np.clip(o[..., 6] - DT * 9.81, -10, 10)
    nxt[..., 0] = o[..., 0] + DT * nxt[..., 6]
    nxt[..., 1] = o[..., 1] + DT * o[..., 7]
    return nxt
"""


def load_program() -> tuple[str, str, int, int, np.ndarray, np.ndarray]:
    """(label, source, obs_dim, act_dim, action_low, action_high) of the program to measure."""
    try:
        from sb3_prodvi.prior.store import load_prior

        p = load_prior("Hopper-v5")
        return f"shipped prior {p.path}", p.source, p.obs_dim, p.act_dim, p.action_low, p.action_high
    except (ImportError, FileNotFoundError, ValueError) as exc:
        label = f"FALLBACK Hopper-like program in bench_prior.py (no shipped prior: {exc})"
        return label, FALLBACK_HOPPER_LIKE, 11, 3, -np.ones(3), np.ones(3)


def best_rate(n_rows: int, run, repeats: int) -> float:
    """Highest rows/s over ``repeats`` calls of ``run()``."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        run()
        best = min(best, time.perf_counter() - t0)
    return n_rows / best


def _tune_malloc_like_the_worker() -> bool:
    """Give this process the worker's malloc settings (M_MMAP_THRESHOLD, M_TRIM_THRESHOLD)."""
    try:
        import ctypes

        libc = ctypes.CDLL(None)
        return bool(libc.mallopt(-3, 32 << 20)) and bool(libc.mallopt(-1, 128 << 20))
    except (OSError, AttributeError):
        return False


def measure(rows: int, sample_rows: int, repeats: int) -> str:
    label, source, od, ad, low, high = load_program()
    gate = static_check(source)
    if not gate.ok:
        raise SystemExit(f"{label} fails the static gate; not running it in-process:\n{gate.format()}")
    namespace: dict = {"__name__": "prior"}
    exec(compile(source, "<prior>", "exec"), namespace)  # baseline only; reviewed program
    fn = namespace["do_simulation"]
    kw = dict(action_low=low, action_high=high)
    with PriorSandbox(source, od, ad, **kw) as pool, PriorSandbox(source, od, ad, n_workers=1, **kw) as single:
        obs, act = pool.random_inputs(rows, seed=0)
        chunk = pool.capacity

        # both sides deliver the outputs into one preallocated (N, obs_dim) array, as a
        # dataset builder would
        dest = np.empty((rows, od))

        def in_process_batched():
            for s in range(0, rows, chunk):
                dest[s : s + chunk] = fn(obs[s : s + chunk], act[s : s + chunk])

        def in_process_per_sample():
            for i in range(sample_rows):
                fn(obs[i], act[i])

        for sb in (pool, single):
            sb.evaluate(obs, act)  # warm-up: starts the pool, settles the allocators
        best = dict.fromkeys(("inproc", "inproc_tuned", "single", "pool"), 0.0)
        for phase in ("inproc", "inproc_tuned"):
            if phase == "inproc_tuned":
                tuned = _tune_malloc_like_the_worker()
            for _ in range(repeats):  # interleaved, best of each
                best[phase] = max(best[phase], best_rate(rows, in_process_batched, 1))
                best["single"] = max(best["single"], best_rate(rows, lambda: single.evaluate(obs, act, out=dest), 1))
                best["pool"] = max(best["pool"], best_rate(rows, lambda: pool.evaluate(obs, act, out=dest), 1))
        inproc_s = best_rate(sample_rows, in_process_per_sample, max(1, repeats // 2))
        sandbox_s = best_rate(
            sample_rows, lambda: pool.evaluate(obs[:sample_rows], act[:sample_rows], mode="sample"), max(1, repeats // 2)
        )
        n_pool = len(pool.worker_pids)
        batched, protections = pool.batched, pool.protections

    inproc_b = max(best["inproc"], best["inproc_tuned"])  # the stricter baseline
    speedup = best["single"] / sandbox_s
    ratio_single, ratio_pool = best["single"] / inproc_b, best["pool"] / inproc_b
    active = [
        k
        for k in ("uid_dropped", "network_namespace", "landlock_filesystem", "rlimit_nproc_zero", "restricted_builtins")
        if protections.get(k)
    ]

    def mark(ok: bool) -> str:
        return "met" if ok else "NOT met"

    def row(mode: str, inproc: str, sandboxed: float, ratio: str) -> None:
        print(f"| {mode:<22} | {inproc:>16} | {sandboxed:>12,.0f} | {ratio:>10} |")

    out = io.StringIO()
    with redirect_stdout(out):
        print(f"program: {label}")
        print(
            f"machine: {platform.machine()}, {os.cpu_count()} CPUs shared with other jobs, "
            f"load avg {os.getloadavg()[0]:.1f}; python {platform.python_version()}, "
            f"numpy {np.__version__}"
        )
        print(f"batch detection: batched={batched}; chunk {chunk} rows; active isolation: {', '.join(active)}")
        print(f"rows: batched {rows}, per-sample {sample_rows}; best of {repeats} (in-process and sandboxed runs interleaved)")
        print()
        print(f"| {'mode':<22} | {'in-process':>16} | {'sandboxed':>12} | {'ratio':>10} |")
        print(f"|{'-' * 24}|{'-' * 18}|{'-' * 14}|{'-' * 12}|")
        row(f"per-sample, {n_pool} workers", f"{inproc_s:,.0f}", sandbox_s, f"{sandbox_s / inproc_s:.2f}")
        row("batched, 1 worker", f"{inproc_b:,.0f}", best["single"], f"{ratio_single:.2f}")
        row(f"batched, {n_pool} workers", f"{inproc_b:,.0f}", best["pool"], f"{ratio_pool:.2f}")
        print("(samples/s; ratio = sandboxed / in-process; in-process is single-threaded)")
        print(
            f"in-process batched: {best['inproc']:,.0f} with the default allocator, "
            f"{best['inproc_tuned']:,.0f} with the worker's malloc settings"
            f"{'' if tuned else ' (mallopt unavailable)'}; the better one is the baseline"
        )
        print()
        print(f"- batched sandboxed, 1 worker: {best['single']:,.0f} samples/s >= 1M: {mark(best['single'] >= 1e6)}")
        print(
            f"- batched / per-sample (sandboxed, 1 worker vs {n_pool}-worker pool): "
            f"{speedup:.0f}x >= 50x: {mark(speedup >= 50)}"
        )
        print(f"- sandboxed / in-process (batched, 1 worker): {ratio_single:.2f} >= 0.8: {mark(ratio_single >= 0.8)}")
    return out.getvalue()


# --- distillation memory (--memory) --------------------------------------------------------------

_PAGE = os.sysconf("SC_PAGE_SIZE")


def _children() -> dict[int, list[int]]:
    """ppid -> child pids of every process visible in /proc."""
    tree: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as fh:
                    ppid = int(fh.read().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            tree.setdefault(ppid, []).append(int(entry))
    return tree


def tree_memory(root: int, pss: bool = False) -> tuple[int, int]:
    """(number of processes, summed RSS or PSS bytes) of ``root`` and all its descendants."""
    tree, todo, total, count = _children(), [root], 0, 0
    while todo:
        pid = todo.pop()
        todo.extend(tree.get(pid, []))
        try:
            if pss:
                with open(f"/proc/{pid}/smaps_rollup") as fh:
                    total += next(int(line.split()[1]) * 1024 for line in fh if line.startswith("Pss:"))
            else:
                with open(f"/proc/{pid}/statm") as fh:
                    total += int(fh.read().split()[1]) * _PAGE
            count += 1
        except (OSError, StopIteration, ValueError):
            pass  # the process ended between the listing and the read
    return count, total


class TreeSampler(threading.Thread):
    """Samples :func:`tree_memory` of ``pid`` every ``interval`` s; keeps the peaks."""

    def __init__(self, pid: int, interval: float = 0.05) -> None:
        super().__init__(daemon=True)
        self.pid, self.interval, self.done = pid, interval, threading.Event()
        self.peak_rss = self.peak_pss = self.max_processes = 0

    def run(self) -> None:
        while not self.done.is_set():
            n, rss = tree_memory(self.pid)
            _, pss = tree_memory(self.pid, pss=True)
            self.peak_rss, self.peak_pss = max(self.peak_rss, rss), max(self.peak_pss, pss)
            self.max_processes = max(self.max_processes, n)
            self.done.wait(self.interval)


def memory_child(env_id: str, n: int, epochs: int, width: int, batch_size: int) -> None:
    """(In the child) distil the shipped prior of ``env_id`` on ``n`` rows; print a json line."""
    from sb3_prodvi.prior.store import load_prior

    prior = load_prior(env_id)
    started = time.perf_counter()
    try:  # the layout before issue 7, to measure "before" on an old checkout (PYTHONPATH=old tree)
        from sb3_prodvi.prior.distill import pretrain_state_action_modules

        _, _, report = pretrain_state_action_modules(
            prior, width, width, n_synthetic=n, epochs=epochs, batch_size=batch_size, progress=False
        )
    except ImportError:
        from sb3_prodvi.distill import DistillConfig, pretrain_state_action_modules

        config = DistillConfig(n_synthetic=n, epochs=epochs, batch_size=batch_size)
        _, _, report = pretrain_state_action_modules(prior, width, width, config, progress=False)
    print(
        json.dumps(
            {
                "obs_dim": prior.obs_dim,
                "act_dim": prior.act_dim,
                "n_used": report.n_used,
                "in_memory": report.in_memory,
                "seconds": time.perf_counter() - started,
                "final_loss": report.final_loss,
                "samples_per_s": report.samples_per_second,
            }
        )
    )


def measure_memory(env_ids: list[str], ns: list[int], epochs: int, width: int, batch_size: int) -> str:
    """One child per (env, N); the peak RSS / PSS of its process tree, as a markdown table."""
    load_before = os.getloadavg()
    lines = [
        "| env | obs, act | N | targets kept in RAM | peak RSS, tree | peak PSS, tree | processes | seconds "
        "| pretraining samples/s |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for env_id in env_ids:
        for n in ns:
            proc = subprocess.Popen(
                [sys.executable, __file__, "--memory-child", env_id, str(n), str(epochs), str(width), str(batch_size)],
                stdout=subprocess.PIPE,
                text=True,
            )
            sampler = TreeSampler(proc.pid)
            sampler.start()
            out, _ = proc.communicate()
            sampler.done.set()
            sampler.join()
            if proc.returncode:
                raise SystemExit(f"memory child for {env_id} N={n} failed ({proc.returncode})")
            info = json.loads(out.strip().splitlines()[-1])
            gib = 1 << 30
            lines.append(
                f"| {env_id} | {info['obs_dim']}, {info['act_dim']} | {n:,} | "
                f"{'yes' if info['in_memory'] else 'no (regenerated per epoch)'} | "
                f"{sampler.peak_rss / gib:.2f} GiB | {sampler.peak_pss / gib:.2f} GiB | "
                f"{sampler.max_processes} | {info['seconds']:.0f} | {info.get('samples_per_s', 0):,.0f} |"
            )
            print(lines[-1], flush=True)
    load_after = os.getloadavg()
    head = (
        f"machine: {platform.machine()}, {os.cpu_count()} CPUs shared with other jobs; load average "
        f"(1, 5, 15 min) {load_before[0]:.1f}, {load_before[1]:.1f}, {load_before[2]:.1f} at start, "
        f"{load_after[0]:.1f}, {load_after[1]:.1f}, {load_after[2]:.1f} at end; python "
        f"{platform.python_version()}, numpy {np.__version__}\n"
        f"distillation of the shipped prior #1, encoder+decoder widths {width} (paper: {NETWORK.hidden_dim}), "
        f"{epochs} epoch(s) at batch {batch_size} (paper: {PRODVI.batch_size}); "
        f"RSS/PSS of the child and its sandbox workers summed, sampled every 50 ms\n\n"
    )
    return head + "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rows", type=int, default=1 << 20)
    ap.add_argument("--sample-rows", type=int, default=4_000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--no-write", action="store_true")
    ap.add_argument("--memory", action="store_true", help="measure distillation memory instead")
    ap.add_argument("--memory-envs", default="Humanoid-v5,dm_control/dog-run-v0")
    ap.add_argument("--memory-n", default="100000,300000,1000000")
    ap.add_argument("--memory-epochs", type=int, default=1)
    ap.add_argument(
        "--memory-width",
        type=int,
        default=NETWORK.hidden_dim,
        help="encoder/decoder widths (memory barely depends on them; time does)",
    )
    ap.add_argument(
        "--memory-batch",
        type=int,
        default=PRODVI.batch_size,
        help="pretraining batch size (memory barely depends on it; the number of steps does)",
    )
    ap.add_argument("--memory-child", nargs=5, metavar=("ENV", "N", "EPOCHS", "WIDTH", "BATCH"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.memory_child:
        memory_child(args.memory_child[0], *(int(x) for x in args.memory_child[1:]))
        return 0
    stamp = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    if args.memory:
        ns = [int(x) for x in args.memory_n.split(",")]
        text = measure_memory(args.memory_envs.split(","), ns, args.memory_epochs, args.memory_width, args.memory_batch)
        sys.stdout.write("\n" + text)
        section = MEMORY_SECTION
        command = (
            f"python benchmarks/bench_prior.py --memory --memory-width {args.memory_width} --memory-batch {args.memory_batch}"
        )
    else:
        text = measure(args.rows, args.sample_rows, args.repeats)
        section, command = SECTION, "python benchmarks/bench_prior.py"
        sys.stdout.write(text)
    if not args.no_write:
        write_section(
            section,
            f"`{command}` ({stamp})\n\n```\n{text}```"
            if not args.memory
            else f"`{command} --memory-n {args.memory_n}` ({stamp})\n\n{text}",
        )
        print(f"(written to {RESULTS})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
