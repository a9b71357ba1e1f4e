"""The measurements of ``bench_backbone.py``: a ProDVITD3/ProDVISAC pre-filled on Hopper-v5, its
updates against a bare loop, its env steps against SB3, the FLOPs and matmul share of an update, and
LAP on a full buffer. Each returns rates (``_bench_utils.Rates``); the script turns them into rows."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch as th
from _bare_loops import ACT_DIM, OBS_DIM, BareLoop
from _bench_utils import Rates, alternate, timed
from gymnasium import spaces

from sb3_prodvi.common.buffers import LAPReplayBuffer
from sb3_prodvi.envs import make_env
from sb3_prodvi.hyperparams import LAP

ENV_ID = "Hopper-v5"


@dataclass(frozen=True)
class BenchConfig:
    """Sizes of one benchmark mode (units are per round and per side)."""

    name: str
    hidden: int
    batch: int
    rounds: int
    td3_updates: int
    sac_updates: int
    env_steps: int
    learning_starts: int
    warmup: int
    lap_buffer: int
    lap_calls: int


def prefilled_model(cls: type, cfg: BenchConfig, seed: int, compile: bool = False):
    """A ProDVITD3/ProDVISAC on Hopper-v5 whose LAP buffer holds ``learning_starts`` real transitions."""
    model = cls(
        "MlpPolicy",
        make_env(ENV_ID, seed=seed),
        learning_starts=cfg.learning_starts,
        batch_size=cfg.batch,
        policy_kwargs=dict(hidden_dim=cfg.hidden, z_dim=cfg.hidden),
        seed=seed,
        device="cpu",
        compile=compile,
    )
    model.learn(cfg.learning_starts + 1)  # random steps, then one update: buffer, NormMethod stats, logger
    return model


def updates_vs_bare(model, bare: BareLoop, cfg: BenchConfig, per_round: int) -> tuple[Rates, Rates]:
    """Alternating rounds of ``model.train(n)`` and ``bare.run(n)``; updates per second of each."""

    def ours(n: int) -> None:
        model.train(gradient_steps=n, batch_size=cfg.batch)

    ours(cfg.warmup)
    bare.run(cfg.warmup)
    return alternate(cfg.rounds, per_round, ours, bare.run)


def flops_per_update(model, batch: int) -> float:
    """FLOPs of one gradient update (mean over 2, so TD3's delayed actor step counts half)."""
    from torch.utils.flop_counter import FlopCounterMode

    counter = FlopCounterMode(display=False)
    with counter:
        model.train(gradient_steps=2, batch_size=batch)
    return counter.get_total_flops() / 2


def matmul_share(model, batch: int, updates: int = 10) -> float:
    """Fraction of the eager update's op time (torch.profiler, self CPU) spent in matmuls."""
    from torch.profiler import ProfilerActivity, profile

    with profile(activities=[ProfilerActivity.CPU]) as prof:
        model.train(gradient_steps=updates, batch_size=batch)
    events = prof.key_averages()
    total = sum(e.self_cpu_time_total for e in events)
    return sum(e.self_cpu_time_total for e in events if e.key in ("aten::mm", "aten::addmm", "aten::bmm")) / total


def env_steps_vs_sb3(cfg: BenchConfig, seed: int, sac: bool = False) -> tuple[Rates, Rates, float, float]:
    """ProDVITD3 vs SB3 TD3 (net_arch [w, w, w], default buffer): env steps/s, one update per step.

    Also returns each side's FLOPs per update: their ratio bounds what the step rates can reach.
    """
    from stable_baselines3 import SAC, TD3

    from sb3_prodvi import ProDVISAC, ProDVITD3

    ours_cls, sb3_cls = (ProDVISAC, SAC) if sac else (ProDVITD3, TD3)
    ours = ours_cls(
        "MlpPolicy",
        make_env(ENV_ID, seed=seed),
        learning_starts=cfg.learning_starts,
        batch_size=cfg.batch,
        policy_kwargs=dict(hidden_dim=cfg.hidden, z_dim=cfg.hidden),
        seed=seed,
        device="cpu",
    )
    sb3 = sb3_cls(
        "MlpPolicy",
        make_env(ENV_ID, seed=seed, normalize=False),
        learning_starts=cfg.learning_starts,
        batch_size=cfg.batch,
        policy_kwargs=dict(net_arch=[cfg.hidden] * 3),
        seed=seed,
        device="cpu",
    )
    for model in (ours, sb3):
        model.learn(cfg.learning_starts + cfg.warmup)  # random start steps + a few updates, untimed
    flops = flops_per_update(ours, cfg.batch), flops_per_update(sb3, cfg.batch)

    def steps(model):
        return lambda n: model.learn(n, reset_num_timesteps=False)

    return (*alternate(cfg.rounds, cfg.env_steps, steps(ours), steps(sb3)), *flops)


def full_lap_buffer(size: int, seed: int) -> LAPReplayBuffer:
    """A full LAPReplayBuffer of Hopper-sized random transitions, written array-wise."""
    obs_space = spaces.Box(-np.inf, np.inf, (OBS_DIM,), np.float64)  # Hopper-v5's observation dtype
    act_space = spaces.Box(-1.0, 1.0, (ACT_DIM,), np.float32)
    buf = LAPReplayBuffer(size, obs_space, act_space, device="cpu")
    rng = np.random.default_rng(seed)
    buf.observations[:] = rng.standard_normal(buf.observations.shape)
    buf.next_observations[:] = rng.standard_normal(buf.next_observations.shape)
    buf.actions[:] = rng.uniform(-1, 1, buf.actions.shape)
    buf.rewards[:] = rng.standard_normal(buf.rewards.shape)
    buf.dones[:] = rng.random(buf.dones.shape) < 0.01
    buf.full, buf.pos = True, 0
    priorities = rng.uniform(LAP.min_priority, 5.0, size) ** LAP.priority_exponent  # what LAP priorities look like
    buf.tree.set(np.arange(size), priorities)
    buf.max_priority = float(priorities.max())
    return buf


def lap_seconds_per_call(cfg: BenchConfig, norm_env, seed: int) -> Rates:
    """Rates of ``sample(batch, env)`` + ``update_priorities_from_td`` on a full buffer (calls/s)."""
    buf = full_lap_buffer(cfg.lap_buffer, seed)
    td_abs = th.rand(cfg.batch) * 4  # |TD| as the critic step hands it over (a torch tensor)

    def lap_calls(n: int) -> None:
        for _ in range(n):
            buf.sample(cfg.batch, env=norm_env)
            buf.update_priorities_from_td(td_abs)

    lap_calls(cfg.warmup)
    rates = Rates()
    for _ in range(cfg.rounds):
        wall, cpu = timed(lambda: lap_calls(cfg.lap_calls))
        rates.wall.append(cfg.lap_calls / wall)
        rates.cpu.append(cfg.lap_calls / max(cpu, 1e-9))
    return rates
