"""Backbone throughput: ProDVITD3 / ProDVISAC against bare PyTorch loops and SB3's TD3.

Ratios, each measured side by side in one run (alternating rounds, medians; see
``_bench_utils``), on Hopper-v5-sized problems (obs 11, action 3):

1. ProDVITD3 gradient updates/s ÷ a bare, CleanRL-style PyTorch TD3 loop on the *same* modules
   (``StateActionEncoder``, 2 x ``ValueHead``, ``ObservationDecoder``, a 3-Linear tanh actor,
   AdamW) and the same math (target noise + twin min, Huber on both heads + aux MSE,
   per-component grad clip, policy delay 2, hard target copy every 250), sampling by
   ``torch.randint`` from preallocated tensors. Ours is ``model.train()`` on a pre-filled
   buffer, so it also pays for LAP sampling, priority updates and NormMethod normalisation at
   sample time. Target >= 0.85.
2. The same for ProDVISAC ÷ a bare SAC loop (squashed Gaussian, entropy tuning, hard sync).
   Target >= 0.85.
3. ProDVITD3 env steps/s ÷ SB3 ``TD3`` (``net_arch=[w, w, w]``) on Hopper-v5, one update per
   step after a short random start. ProDVITD3 does more per update (decoder + aux loss,
   spectral norm, LAP, NormMethod); that is the comparison issue 2 asks for. Target >= 0.8.
4. LAP ``sample`` + ``update_priorities`` on a full 1M-transition buffer ÷ one bare full-width
   update from (1). Target <= 0.05.
5.-8. (issue 10) ProDVITD3 / ProDVISAC updates/s, eager and ``compile=True``, ÷ today's eager
   loop (the update before the speed work); 1 vs 2 torch threads. Targets >= 1.15 and >= 1.4.
9. ProDVISAC env steps/s ÷ SB3 ``SAC`` [w]x3. Target >= 0.8.
10.-11. Pretraining samples/s (``distill.training._train``) ÷ a bare loop of the same math
   (>= 0.9) and ÷ today's loop (> 1); 1 vs 2 threads.

Rates are per CPU second of this process with one torch thread by default (robust on a
shared machine); wall-clock ratios are reported alongside. The targets apply to the full mode.

Usage::

    python benchmarks/bench_backbone.py            # full: widths 450, batch 256 (~25 min with compiling)
    python benchmarks/bench_backbone.py --quick    # smoke check (< 2 min), does not touch RESULTS.md

The full mode writes the ``## bench_backbone`` section of ``benchmarks/RESULTS.md``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from functools import partial
from pathlib import Path

import torch as th

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _backbone_measures import (
    ENV_ID,
    BenchConfig,
    env_steps_vs_sb3,
    flops_per_update,
    lap_seconds_per_call,
    matmul_share,
    prefilled_model,
    updates_vs_bare,
)
from _bare_loops import ACT_DIM, OBS_DIM, BareSAC, BareTD3
from _bench_speed import PretrainSides, alternate_many, log, matmul_peak, with_threads
from _bench_utils import Row, format_table, machine_description, ratio_row, spread, write_section

SECTION = "## bench_backbone"

MODES = {
    "full": BenchConfig(
        "full",
        hidden=450,
        batch=256,
        rounds=7,
        td3_updates=40,
        sac_updates=30,
        env_steps=80,
        learning_starts=1000,
        warmup=10,
        lap_buffer=1_000_000,
        lap_calls=200,
    ),
    "quick": BenchConfig(
        "quick",
        hidden=64,
        batch=256,
        rounds=3,
        td3_updates=60,
        sac_updates=60,
        env_steps=60,
        learning_starts=500,
        warmup=10,
        lap_buffer=100_000,
        lap_calls=100,
    ),
}


def speed_rows(cfg: BenchConfig, seed: int, rows: dict, details: dict) -> None:
    """Issue 10: eager and compile=True ÷ today's loop, SAC env steps, pretraining, threads, FLOP/s."""
    from sb3_prodvi import ProDVISAC, ProDVITD3

    peak = matmul_peak(cfg.rounds)
    for i, (cls, today_cls, units) in enumerate(
        ((ProDVITD3, BareTD3, cfg.td3_updates), (ProDVISAC, BareSAC, cfg.sac_updates))
    ):
        name = cls.__name__
        log(f"({5 + i}) {name} eager / compile=True / today's loop")
        th.manual_seed(seed)
        eager, compiled = prefilled_model(cls, cfg, seed), prefilled_model(cls, cfg, seed, compile=True)
        today = today_cls(cfg.hidden, cfg.batch, today=True)
        started = time.perf_counter()
        compiled.train(gradient_steps=cfg.warmup, batch_size=cfg.batch)  # compiles (cold)
        cold = time.perf_counter() - started
        sides = {
            "eager": partial(eager.train, batch_size=cfg.batch),
            "compiled": partial(compiled.train, batch_size=cfg.batch),
            "today": today.run,
        }
        for side in sides.values():
            side(cfg.warmup)
        r = alternate_many(cfg.rounds, units, sides)
        rows[5 + 2 * i] = ratio_row(
            f"{name} updates/s (eager) ÷ today's eager loop", "upd/s", r["eager"], r["today"], ">= 1.15"
        )
        rows[6 + 2 * i] = ratio_row(
            f"{name} updates/s (compile=True) ÷ today's eager loop", "upd/s", r["compiled"], r["today"], ">= 1.4"
        )
        flops = flops_per_update(eager, cfg.batch)
        share = matmul_share(eager, cfg.batch)
        ceiling = r["eager"].median_cpu / share / r["today"].median_cpu
        details[5 + 2 * i] = (
            f"{name} eager {spread(r['eager'])}; compiled {spread(r['compiled'])} (cold compile "
            f"{cold:.0f} s); today's loop {spread(r['today'])}. {flops / 1e9:.2f} GFLOP/update: "
            f"eager {flops * r['eager'].median_cpu / 1e9:.1f}, compiled "
            f"{flops * r['compiled'].median_cpu / 1e9:.1f}, today {flops * r['today'].median_cpu / 1e9:.1f} "
            f"GFLOP/s vs a 450x450 matmul's {peak.median_cpu / 1e9:.1f} GFLOP/s (same run, CPU time). "
            f"Matmul share of the eager update {share:.0%}: with every other op free, "
            f"÷ today's loop could reach at most {ceiling:.2f}"
        )
        log(f"({6 + 2 * i}) {name} updates/s with 1 vs 2 torch threads")
        # short: on a loaded 2-core machine a second thread can be many times slower
        t = alternate_many(3, max(4, units // 4), {"1": with_threads(1, sides["eager"]), "2": with_threads(2, sides["eager"])})
        details[6 + 2 * i] = f"{name} update threads: 1 thread {spread(t['1'])}; 2 threads {spread(t['2'])} (updates/s)"
        del eager, compiled, sides, t

    log("(9) ProDVISAC vs SB3 SAC env steps")
    ours, ref, ours_flops, ref_flops = env_steps_vs_sb3(cfg, seed, sac=True)
    rows[9] = ratio_row(f"ProDVISAC env steps/s ÷ SB3 SAC [{cfg.hidden}]x3 ({ENV_ID})", "steps/s", ours, ref, ">= 0.8")
    details[9] = (
        f"ProDVISAC {spread(ours)}; SB3 SAC {spread(ref)} (env steps/s); FLOPs per update {ours_flops / 1e9:.2f} G "
        f"vs {ref_flops / 1e9:.2f} G: at equal efficiency the ratio would be {ref_flops / ours_flops:.2f}"
    )

    log("(10) pretraining samples/s: ours / bare / today's; then 1 vs 2 threads")
    pre = PretrainSides(OBS_DIM, ACT_DIM, cfg.hidden)
    sides = {"ours": pre.ours, "bare": pre.bare_loop, "today": pre.today_loop}
    for side in sides.values():
        side(cfg.batch * cfg.warmup)
    r = alternate_many(cfg.rounds, cfg.batch * cfg.td3_updates, sides)
    rows[10] = ratio_row("pretraining samples/s ÷ bare loop", "samples/s", r["ours"], r["bare"], ">= 0.9")
    rows[11] = ratio_row("pretraining samples/s ÷ today's loop", "samples/s", r["ours"], r["today"], ">= 1.0")
    t = alternate_many(
        3, cfg.batch * max(4, cfg.td3_updates // 4), {"1": with_threads(1, pre.ours), "2": with_threads(2, pre.ours)}
    )
    details[10] = f"pretraining ours {spread(r['ours'])}; bare {spread(r['bare'])}; today {spread(r['today'])} (samples/s)"
    details[11] = f"pretraining threads: 1 thread {spread(t['1'])}; 2 threads {spread(t['2'])} (samples/s)"


def run(cfg: BenchConfig, seed: int = 0) -> tuple[list[Row], list[str]]:
    """All four measurements (in the order 1, 4, 2, 3: (4) reuses (1)); rows and detail lines."""
    from sb3_prodvi import ProDVISAC, ProDVITD3

    rows: dict[int, Row] = {}
    details: dict[int, str] = {}
    log(f"(1) ProDVITD3.train vs bare TD3 loop ({cfg.rounds} rounds x {cfg.td3_updates} updates)")
    th.manual_seed(seed)
    td3_model = prefilled_model(ProDVITD3, cfg, seed)
    ours, ref = updates_vs_bare(td3_model, BareTD3(cfg.hidden, cfg.batch), cfg, cfg.td3_updates)
    rows[1] = ratio_row("ProDVITD3 updates/s ÷ bare PyTorch TD3", "upd/s", ours, ref, ">= 0.85")
    details[1] = f"ProDVITD3 {spread(ours)}; bare TD3 {spread(ref)} (updates/s)"

    log("(4) LAP sample + priority update on a full buffer")
    lap = lap_seconds_per_call(cfg, td3_model.get_vec_normalize_env(), seed)
    lap_s, update_s = 1.0 / lap.median_cpu, 1.0 / ref.median_cpu
    rows[4] = Row(
        f"LAP sample+update ({cfg.lap_buffer:,} full) ÷ one bare update",
        f"{lap_s * 1e3:.3f} ms",
        f"{update_s * 1e3:.2f} ms",
        lap_s / update_s,
        "<= 0.05",
        wall_ratio=ref.median_wall / lap.median_wall,
    )
    details[4] = (
        f"LAP sample(batch {cfg.batch}, NormMethod) + update_priorities_from_td: {spread(lap)} (calls/s); "
        f"÷ ProDVITD3's own update: {lap_s * ours.median_cpu:.4f}"
    )
    del td3_model

    log(f"(2) ProDVISAC.train vs bare SAC loop ({cfg.rounds} rounds x {cfg.sac_updates} updates)")
    th.manual_seed(seed)
    ours, ref = updates_vs_bare(prefilled_model(ProDVISAC, cfg, seed), BareSAC(cfg.hidden, cfg.batch), cfg, cfg.sac_updates)
    rows[2] = ratio_row("ProDVISAC updates/s ÷ bare PyTorch SAC", "upd/s", ours, ref, ">= 0.85")
    details[2] = f"ProDVISAC {spread(ours)}; bare SAC {spread(ref)} (updates/s)"

    log(f"(3) ProDVITD3 vs SB3 TD3 env steps ({cfg.rounds} rounds x {cfg.env_steps} steps, 1 update/step)")
    ours, ref, ours_flops, ref_flops = env_steps_vs_sb3(cfg, seed)
    rows[3] = ratio_row(f"ProDVITD3 env steps/s ÷ SB3 TD3 [{cfg.hidden}]x3 ({ENV_ID})", "steps/s", ours, ref, ">= 0.8")
    details[3] = (
        f"ProDVITD3 {spread(ours)}; SB3 TD3 {spread(ref)} (env steps/s). FLOPs per update (torch "
        f"FlopCounterMode): ProDVITD3 {ours_flops / 1e9:.2f} G, SB3 TD3 {ref_flops / 1e9:.2f} G: "
        f"at equal efficiency the ratio would be {ref_flops / ours_flops:.2f}"
    )
    speed_rows(cfg, seed, rows, details)
    order = sorted(rows)
    return [rows[i] for i in order], [f"{i}. {details[i]}" for i in order]


NOTES = """\
* Rates are medians over alternating rounds, per CPU second of this process (one torch thread;
  wall-clock ratios alongside). Targets apply to the full mode.
* (1)/(2): ours is `model.train(gradient_steps=n, batch_size=256)` on a LAP buffer pre-filled with
  real Hopper-v5 transitions, so it includes LAP sampling, priority updates and NormMethod
  normalisation at sample time; the bare loop samples preallocated tensors with `torch.randint`.
  Both sides back-propagate the actor loss into the actor parameters only (as ProDVITD3/SAC do).
* (3): both run `learn()` with one update per env step after a short random start; SB3 TD3 uses its
  default buffer and a plain Monitor + DummyVecEnv. ProDVITD3 does more work per update (decoder +
  aux loss, spectral norm, LAP, NormMethod, hard target copies): the fair comparison issue 2 asks for.
  Why the target is out of reach at equal math: the encoder-critic runs 7 width-450 layers per
  pass (encoder 2, heads 2 x 2, decoder 1) against 4 in SB3's twin [450]x3 MLPs, and the actor
  objective goes through the encoder and both heads: 3.71 vs 2.52 GFLOP per update (the bound in
  the details). torch.profiler on the eager update (paper widths, one thread, 2026-12-15): matmuls
  ~29 ms of ~47 ms op time per update, i.e. at ~127 GFLOP/s, the machine's matmul rate; then ELU
  forward + backward ~2.7 ms, fused AdamW on 1.6M parameters ~1.8 ms, the power iterations' mv
  ~1.4 ms. Framework overhead is not the cause: see (1), and LAP + NormMethod in (4).
* (4): the denominator is the bare update of (1) (the stricter choice; ProDVITD3's own in the details).
* (5)-(8), issue 10: "today's eager loop" is the bare loop of (1)/(2) as the update was before the speed
  work: torch's spectral-norm parametrisation at every forward (`module.net`), the per-tensor AdamW
  loop, and a critic recording a graph in the actor objective. Ours now: SN layers fold 1/sigma
  into the matmul with a closed-form backward (power iterations unchanged: one per train-mode
  forward, i.e. in the critic step *and* the actor objective, as before), fused AdamW, critic
  weights frozen in the actor objective. `compile=True`: `torch.compile` of the update's steps (the
  target, the value loss, the actor objective) as whole graphs, random draws kept eager (cold
  compile time in the details). The bare loops of (1)/(2) now use the new math too.
  "matmul share": torch.profiler self time of aten::mm/addmm over all ops in the eager update;
  eager rate ÷ that share is the rate with every other op free, a loose ceiling for any compile
  (the profiler's per-op overhead inflates the other ops; ELU's exp and AdamW's passes remain).
  Same numerics: `tests/test_update_numerics.py` (100 updates vs a frozen copy of the old update).
* Threads (details 6 and 8, 11): the same eager update / pretraining loop alternating 1 and 2
  torch threads; with 2 threads CPU time also counts the second thread, so compare the wall rates.
* FLOP/s: FLOPs of one update (torch FlopCounterMode) x updates per CPU second, beside a 450x450
  float32 matmul timed in the same run."""


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="small widths, few rounds: a smoke check (< 2 min)")
    parser.add_argument("--threads", type=int, default=1, help="torch threads for every side (default 1)")
    parser.add_argument("--rounds", type=int, default=None, help="override the number of alternating rounds")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--write",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="update benchmarks/RESULTS.md (default: full mode only)",
    )
    args = parser.parse_args(argv)
    cfg = MODES["quick" if args.quick else "full"]
    if args.rounds is not None:
        cfg = BenchConfig(**{**cfg.__dict__, "rounds": args.rounds})
    th.set_num_threads(args.threads)  # the same for every side
    load_before, start = os.getloadavg(), time.perf_counter()
    rows, details = run(cfg, args.seed)
    minutes = (time.perf_counter() - start) / 60
    machine = machine_description(args.threads, load_before, os.getloadavg())
    body = "\n".join(
        [
            f"`python benchmarks/bench_backbone.py{' --quick' if args.quick else ''}` — mode **{cfg.name}** "
            f"(widths {cfg.hidden}, batch {cfg.batch}, {cfg.rounds} rounds), {minutes:.1f} min.",
            f"Machine: {machine}.",
            "",
            format_table(rows),
            "",
            "Per-round spread:",
            *(f"* {d}" for d in details),
            "",
            NOTES,
        ]
    )
    print("\n" + body)
    if args.write if args.write is not None else not args.quick:
        write_section(SECTION, body)
        print(f"\nwritten to {Path(__file__).with_name('RESULTS.md')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
