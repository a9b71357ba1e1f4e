"""``prodvi study probe``: does the distilled encoder+decoder learn real dynamics faster than scratch?

The paper's probe (Section "How LLM-Generated Dynamics Priors Improve RL" and the appendix
"Additional Details of Experiments"; docs/method.rst, 'Experiments'): a dynamics predictor ``d(f(õ, a)) ≈ õ'`` trained on
the replay data of a Deep-TD3 agent, once from the distilled state-action encoder + decoder with
the **last decoder layer reset**, once from a **fresh init of the same network** (scratch).
Choices, where the paper is silent:

* **Data**: one Deep-TD3 agent (``make_env(env, normalize=False)``, ``replay_steps`` env steps,
  seeded by ``agent_seed``) serves every probe seed, or a saved SB3 replay buffer. Inputs and
  targets are normalised with one mean/std, computed over every stored observation of the
  buffer (``std`` below 1e-8 counts as 1), and clipped to ±``clip`` (NormMethod's, 10); actions
  stay as SB3 stores them ([-1, 1]). A random ``holdout_fraction`` of the transitions is held out.
* **Networks**: the distilled pair comes from :func:`distilled_modules`, which shares the
  pretraining cache of :func:`~sb3_prodvi.distill.pretrain.pretrain_from_prior` (same key), seeded
  by the probe seed. The scratch pair is a fresh init under a seed derived from the probe seed
  (never the distillation's own init); the reset last layer of the distilled decoder is a copy of
  the scratch decoder's last layer, so the two arms differ only by the distilled layers.
* **Training**: AdamW with the paper's probe lr / wd / batch (``PRODVI``), MSE, no grad clipping;
  both arms see the same minibatch sequence (sampled with replacement from the training split).
* **Reported loss** at each checkpoint (0 = before training): ``train``, the paper's metric, the
  mean MSE over 10 fixed minibatches of the training split; ``heldout``, the MSE on the held-out
  split (up to 20k rows). Per metric and checkpoint: the mean over seeds with a 95% percentile
  bootstrap CI over seeds, and the same for the paired difference prior - scratch.
"""

from __future__ import annotations

import copy
import time
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any, cast

import numpy as np
import torch as th
import torch.nn.functional as F
from gymnasium import spaces
from torch import nn

from sb3_prodvi.hyperparams import NETWORK, NORM, PRODVI, PROTOCOL, STUDY

if TYPE_CHECKING:
    from sb3_prodvi.common.networks import ObservationDecoder, StateActionEncoder

__all__ = [
    "ProbeConfig",
    "ProbeResult",
    "bootstrap_ci",
    "collect_replay",
    "distilled_modules",
    "format_table",
    "normalise_transitions",
    "probe_networks",
    "probe_study",
    "replay_transitions",
    "train_predictor",
]

_STD_FLOOR = 1e-8


@dataclass(frozen=True)
class ProbeConfig:
    """The settings of one probe study (defaults: the paper's, except the budgets).

    :param updates: gradient updates per arm (paper: 0.25M and 0.5M).
    :param checkpoints: update counts where losses are recorded (``updates`` is always added).
    :param n_synthetic: synthetic transitions of the distillation.
    :param distill_epochs: its epochs. :param hidden_dim, z_dim: the network widths.
    :param eval_batches: minibatches of the ``train`` metric. :param holdout_fraction: held-out share.
    """

    updates: int = STUDY.probe_updates
    checkpoints: tuple[int, ...] = ()
    n_synthetic: int = STUDY.probe_n_synthetic
    distill_epochs: int = PRODVI.epochs
    hidden_dim: int = NETWORK.hidden_dim
    z_dim: int = NETWORK.z_dim
    batch_size: int = PRODVI.batch_size
    learning_rate: float = PRODVI.learning_rate
    weight_decay: float = PRODVI.weight_decay
    obs_clip: float = NORM.clip_obs  # inputs and targets, and the distillation's synthetic data
    eval_batches: int = 10
    holdout_fraction: float = 0.1

    def points(self) -> list[int]:
        """Sorted checkpoints, with 0 and ``updates``, none beyond ``updates``."""
        return sorted({0, int(self.updates), *(int(c) for c in self.checkpoints if 0 <= c <= self.updates)})


# --- data --------------------------------------------------------------------------------------


def replay_transitions(buffer: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(obs, action, next_obs)`` float32 rows of every stored transition of an SB3 ReplayBuffer.

    Actions as stored (SB3 keeps them scaled to [-1, 1]); ``next_obs`` is the terminal observation
    where an episode ended (SB3 stores that). Needs ``optimize_memory_usage=False``.
    """
    if getattr(buffer, "optimize_memory_usage", False):
        raise ValueError("the probe needs a replay buffer with optimize_memory_usage=False")
    n = buffer.buffer_size if buffer.full else buffer.pos
    if n < 2:
        raise ValueError(f"the replay buffer holds {n} transitions; the probe needs at least 2")

    def rows(x: np.ndarray) -> np.ndarray:
        return np.asarray(x[:n], dtype=np.float32).reshape(n * buffer.n_envs, -1)

    return rows(buffer.observations), rows(buffer.actions), rows(buffer.next_observations)


def normalise_transitions(
    obs: np.ndarray, act: np.ndarray, next_obs: np.ndarray, clip: float = NORM.clip_obs
) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, list[float]]]:
    """``clip((x - mean) / std, ±clip)`` for inputs and targets, mean and std over all of ``obs``
    (the buffer's observations); ``std < 1e-8`` is taken as 1. Returns ``(õ, a, õ', {"mean", "std"})``, float32."""
    mean = obs.mean(axis=0, dtype=np.float64)
    std = obs.std(axis=0, dtype=np.float64)
    std = np.where(std < _STD_FLOOR, 1.0, std)

    def norm(x: np.ndarray) -> np.ndarray:
        return np.clip((x - mean) / std, -clip, clip).astype(np.float32)

    return norm(obs), np.asarray(act, np.float32), norm(next_obs), {"mean": mean.tolist(), "std": std.tolist()}


def collect_replay(
    env_id: str,
    steps: int,
    seed: int = PROTOCOL.seeds[0],
    learning_starts: int | None = None,
    save_path: str | None = None,
    progress: bool = False,
    train_freq: int = 1,
) -> Any:
    """Train a Deep-TD3 agent on ``make_env(env_id, normalize=False)`` for ``steps`` env steps
    and return its replay buffer (saved as an SB3 pickle at ``save_path`` if given).

    ``learning_starts`` defaults to a quarter of ``steps`` (the paper's 25k of 1M would leave a
    short run without a single update); ``train_freq`` > 1 makes one gradient update every
    ``train_freq`` env steps (SB3's ``train_freq``; 1 is standard TD3), for a cheaper agent."""
    from sb3_prodvi.deep import DeepTD3
    from sb3_prodvi.envs import make_env

    env = make_env(env_id, seed=seed, normalize=False)
    starts = max(1, steps // 4) if learning_starts is None else learning_starts
    model = DeepTD3(
        "MlpPolicy", env, learning_starts=starts, buffer_size=max(steps, 2), seed=seed, device="cpu", train_freq=train_freq
    )
    try:
        model.learn(steps, progress_bar=progress)
        if save_path:
            model.save_replay_buffer(save_path)
        return model.replay_buffer
    finally:
        env.close()


def load_replay(path: str) -> Any:
    """A replay buffer saved with SB3's ``save_replay_buffer``."""
    from stable_baselines3.common.save_util import load_from_pkl

    return load_from_pkl(path)


# --- networks ----------------------------------------------------------------------------------


def distilled_modules(
    prior: Any,
    action_bounds: tuple[np.ndarray, np.ndarray],
    config: ProbeConfig,
    seed: int,
    cache_dir: str | None = None,
    use_cache: bool = True,
    progress: bool = False,
) -> tuple[StateActionEncoder, ObservationDecoder, dict[str, Any]]:
    """The pre-shrink encoder + decoder distilled from ``prior`` by
    :func:`~sb3_prodvi.distill.pretrain.pretrained_modules`, the cache-or-train step of
    ``pretrain_from_prior`` (a model of these widths on an env with ``action_bounds`` shares the
    entry). Returns ``(encoder, decoder, report dict)``; ``report["cache_hit"]`` says whether it was loaded."""
    from sb3_prodvi.distill.config import DistillConfig
    from sb3_prodvi.distill.pretrain import pretrained_modules

    distill = DistillConfig(n_synthetic=config.n_synthetic, epochs=config.distill_epochs, seed=seed, obs_clip=config.obs_clip)
    encoder, decoder, report = pretrained_modules(
        prior,
        config.hidden_dim,
        config.z_dim,
        distill,
        encoder_action_bounds=action_bounds,
        cache_dir=cache_dir,
        use_cache=use_cache,
        progress=progress,
    )
    return encoder, decoder, asdict(report)


class Predictor(nn.Module):
    """``decoder(encoder(õ, a))``: the dynamics predictor of the probe."""

    def __init__(self, encoder: nn.Module, decoder: nn.Module):
        super().__init__()
        self.encoder, self.decoder = encoder, decoder

    def forward(self, obs: th.Tensor, act: th.Tensor) -> th.Tensor:
        return self.decoder(self.encoder(obs, act))


def _scratch_seed(seed: int) -> int:
    return int(np.random.SeedSequence([seed, 2]).generate_state(1)[0])


def _linear(layer: nn.Module) -> nn.Linear:
    """``layer``, which must be an ``nn.Linear`` (first and last layers of the encoder and decoder)."""
    if not isinstance(layer, nn.Linear):
        raise TypeError(f"expected an nn.Linear first/last layer, got {type(layer).__name__}")
    return layer


def probe_networks(encoder: StateActionEncoder, decoder: ObservationDecoder, seed: int) -> tuple[Predictor, Predictor]:
    """``(prior arm, scratch arm)`` from a distilled pair; the inputs are not modified.

    Scratch: a fresh init of the same architecture (seed derived from ``seed``). Prior arm: copies
    of the distilled encoder and decoder whose last decoder layer is the scratch one's."""
    from sb3_prodvi.distill.pretrain import fresh_modules

    first, dec_first, dec_last = _linear(encoder.net[0]), _linear(decoder.net[0]), _linear(decoder.net[-1])
    obs_act, obs_dim = first.in_features, dec_last.out_features
    hidden, z = dec_first.out_features, dec_first.in_features
    s_enc, s_dec = fresh_modules(obs_dim, obs_act - obs_dim, hidden, z, _scratch_seed(seed))
    p_enc, p_dec = copy.deepcopy(encoder).cpu(), copy.deepcopy(decoder).cpu()
    p_dec.net[-1].load_state_dict(s_dec.net[-1].state_dict())
    return Predictor(p_enc, p_dec), Predictor(s_enc, s_dec)


# --- training ----------------------------------------------------------------------------------


def _mse(net: Predictor, o: th.Tensor, a: th.Tensor, t: th.Tensor, rows: list[th.Tensor]) -> float:
    net.eval()
    with th.no_grad():
        total = sum(F.mse_loss(net(o[r], a[r]), t[r], reduction="sum").item() for r in rows)
    net.train()
    return total / (sum(len(r) for r in rows) * t.shape[1])


def train_predictor(
    net: Predictor, train: tuple[np.ndarray, ...], heldout: tuple[np.ndarray, ...], config: ProbeConfig, seed: int
) -> dict[str, list[float]]:
    """AdamW on the MSE for ``config.updates`` minibatches (drawn by ``seed``: the same sequence for
    every net given the same seed); ``{"train": [...], "heldout": [...]}`` at ``config.points()``."""
    o, a, t = (th.as_tensor(x) for x in train)
    ho, ha, ht = (th.as_tensor(x) for x in heldout)
    n, bs = len(o), config.batch_size
    eval_rng = np.random.default_rng(np.random.SeedSequence([seed, 4]))
    eval_rows = [th.as_tensor(eval_rng.integers(0, n, bs)) for _ in range(config.eval_batches)]
    held_rows = [th.arange(s, min(s + 4096, len(ho))) for s in range(0, min(len(ho), STUDY.probe_heldout_rows), 4096)]
    rng = np.random.default_rng(np.random.SeedSequence([seed, 3]))
    optimizer = th.optim.AdamW(net.parameters(), lr=config.learning_rate, weight_decay=config.weight_decay)
    curve: dict[str, list[float]] = {"train": [], "heldout": []}
    done = 0
    net.train()
    for point in config.points():
        for _ in range(point - done):
            rows = th.as_tensor(rng.integers(0, n, bs))
            loss = F.mse_loss(net(o[rows], a[rows]), t[rows])
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
        done = point
        curve["train"].append(_mse(net, o, a, t, eval_rows))
        curve["heldout"].append(_mse(net, ho, ha, ht, held_rows))
    return curve


def bootstrap_ci(
    x: np.ndarray, reps: int = STUDY.probe_bootstrap_reps, confidence: float = 0.95, seed: int = 0
) -> tuple[float, float, float]:
    """``(mean, lo, hi)``: the mean of ``x`` and its percentile bootstrap CI (resampling entries)."""
    x = np.asarray(x, np.float64)
    rng = np.random.default_rng(seed)
    means = x[rng.integers(0, len(x), (reps, len(x)))].mean(axis=1)
    tail = (1 - confidence) / 2 * 100
    return float(x.mean()), float(np.percentile(means, tail)), float(np.percentile(means, 100 - tail))


# --- the study ---------------------------------------------------------------------------------


@dataclass
class ProbeResult:
    """Per-seed curves and their aggregates; :meth:`summary` is the json."""

    env_id: str
    k: int
    seeds: list[int]
    points: list[int]
    config: dict[str, Any]
    data: dict[str, Any]
    runs: list[dict[str, Any]] = field(default_factory=list)  # seed, distill report, curves per arm
    aggregate: dict[str, Any] = field(default_factory=dict)

    def summary(self) -> dict[str, Any]:
        """Everything as json-able values."""
        return asdict(self)


def _aggregate(runs: list[dict[str, Any]], points: list[int]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for metric in ("train", "heldout"):
        prior = np.array([r["prior"][metric] for r in runs])  # (seeds, points)
        scratch = np.array([r["scratch"][metric] for r in runs])
        out[metric] = [
            {
                "updates": p,
                "prior": bootstrap_ci(prior[:, i]),
                "scratch": bootstrap_ci(scratch[:, i]),
                "prior_minus_scratch": bootstrap_ci(prior[:, i] - scratch[:, i]),
                "prior_lower_in": int(np.sum(prior[:, i] < scratch[:, i])),
            }
            for i, p in enumerate(points)
        ]
    return out


def probe_study(
    env_id: str,
    k: int = 1,
    seeds: tuple[int, ...] = PROTOCOL.seeds,
    config: ProbeConfig = ProbeConfig(),
    replay_steps: int = STUDY.probe_replay_steps,
    learning_starts: int | None = None,
    replay_path: str | None = None,
    save_replay: str | None = None,
    agent_seed: int | None = None,
    agent_train_freq: int = 1,
    prior_root: str | None = None,
    cache_dir: str | None = None,
    use_cache: bool = True,
    progress: bool = False,
    log=lambda line: print(line, flush=True),
) -> ProbeResult:
    """Run the probe on ``env_id`` with stored prior ``#k`` for each seed (see the module docstring).

    :param replay_path: load this SB3 replay-buffer pickle instead of training a Deep-TD3 agent.
    :param agent_seed: the Deep-TD3 agent's seed (default: the first probe seed).
    :param agent_train_freq: env steps per Deep-TD3 gradient update (see :func:`collect_replay`).
    :param log: called with progress lines (``None``: silent).
    """
    from sb3_prodvi.envs import make_env
    from sb3_prodvi.prior.store import load_prior

    log = log or (lambda *_: None)
    if not seeds:
        raise ValueError("the probe needs at least one seed")
    prior = load_prior(env_id, k=k, root=prior_root)
    probe_env = make_env(env_id, normalize=False)
    action_space = cast(spaces.Box, probe_env.action_space)  # make_env refuses any other action space
    bounds = (action_space.low, action_space.high)
    probe_env.close()
    started = time.perf_counter()
    agent_seed = seeds[0] if agent_seed is None else agent_seed
    if replay_path:
        source: dict[str, Any] = {"replay_path": str(replay_path)}
        buffer = load_replay(replay_path)
    else:
        log(f"[probe] Deep-TD3 on {env_id}: {replay_steps} steps (seed {agent_seed})")
        buffer = collect_replay(env_id, replay_steps, agent_seed, learning_starts, save_replay, progress, agent_train_freq)
        source = {
            "replay_steps": replay_steps,
            "agent_seed": agent_seed,
            "learning_starts": learning_starts,
            "agent_train_freq": agent_train_freq,
            "saved_to": save_replay,
        }
    obs, act, nxt, stats = normalise_transitions(*replay_transitions(buffer), clip=config.obs_clip)
    if obs.shape[1] != prior.obs_dim or act.shape[1] != prior.act_dim:
        raise ValueError(
            f"replay dims (obs {obs.shape[1]}, act {act.shape[1]}) differ from prior #{k} of {env_id} "
            f"(obs {prior.obs_dim}, act {prior.act_dim})"
        )
    split = np.random.default_rng(np.random.SeedSequence([agent_seed, 5])).permutation(len(obs))
    n_held = max(1, round(config.holdout_fraction * len(obs)))
    held, train = split[:n_held], split[n_held:]
    data = {
        **source,
        "n_transitions": len(obs),
        "n_train": len(train),
        "n_heldout": n_held,
        "replay_seconds": time.perf_counter() - started,
        "obs_mean": stats["mean"],
        "obs_std": stats["std"],
        "clipped_fraction": float(np.mean(np.abs(np.concatenate([obs, nxt])) >= config.obs_clip)),
    }
    result = ProbeResult(env_id, k, list(seeds), config.points(), asdict(config), data)
    train_data, held_data = (obs[train], act[train], nxt[train]), (obs[held], act[held], nxt[held])
    for seed in seeds:
        t0 = time.perf_counter()
        encoder, decoder, report = distilled_modules(prior, bounds, config, seed, cache_dir, use_cache, progress)
        t1 = time.perf_counter()
        prior_net, scratch_net = probe_networks(encoder, decoder, seed)
        run: dict[str, Any] = {
            "seed": seed,
            "distill": {
                k_: report.get(k_) for k_ in ("n_used", "n_failed", "final_loss", "cache_hit", "cache_path", "seconds")
            },
            "distill_seconds": t1 - t0,
        }
        for name, net in (("prior", prior_net), ("scratch", scratch_net)):
            run[name] = train_predictor(net, train_data, held_data, config, seed)
        run["probe_seconds"] = time.perf_counter() - t1
        log(
            f"[probe] seed {seed}: prior {run['prior']['train'][-1]:.4g}, scratch {run['scratch']['train'][-1]:.4g} "
            f"(train MSE after {config.updates} updates; distil {t1 - t0:.0f}s, probe {run['probe_seconds']:.0f}s)"
        )
        result.runs.append(run)
    result.aggregate = _aggregate(result.runs, result.points)
    result.data["total_seconds"] = time.perf_counter() - started
    return result


def _ci(est) -> str:
    return f"{est[0]:.3g} [{est[1]:.3g}, {est[2]:.3g}]"


def format_table(result: ProbeResult) -> str:
    """Markdown: per metric and checkpoint, mean [95% CI] over seeds of both arms and of the
    paired difference, then the per-seed losses after the last update."""
    lines = [
        f"### {result.env_id}, prior #{result.k}, seeds {', '.join(map(str, result.seeds))}",
        "",
        "| loss | updates | from scratch | dynamics prior | prior - scratch | prior lower in |",
        "|---|---|---|---|---|---|",
    ]
    names = {"train": "train (10 minibatches)", "heldout": "held-out split"}
    for metric, rows in result.aggregate.items():
        for r in rows:
            lines.append(
                f"| {names[metric]} | {r['updates']} | {_ci(r['scratch'])} | {_ci(r['prior'])} | "
                f"{_ci(r['prior_minus_scratch'])} | {r['prior_lower_in']}/{len(result.seeds)} |"
            )
    lines += [
        "",
        f"Per seed after {result.points[-1]} updates (train / held-out MSE):",
        "",
        "| seed | from scratch | dynamics prior | distillation loss | cache hit |",
        "|---|---|---|---|---|",
    ]
    for run in result.runs:
        s, p = run["scratch"], run["prior"]
        lines.append(
            f"| {run['seed']} | {s['train'][-1]:.4g} / {s['heldout'][-1]:.4g} | "
            f"{p['train'][-1]:.4g} / {p['heldout'][-1]:.4g} | {run['distill']['final_loss']:.4g} | "
            f"{run['distill']['cache_hit']} |"
        )
    return "\n".join(lines)
