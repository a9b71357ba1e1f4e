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
* **Networks**: the distilled pair comes from
  :func:`~sb3_prodvi.experiments.studies.probe_predictor.distilled_modules`, which shares the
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

The parts: the settings (:mod:`~sb3_prodvi.experiments.studies.probe_config`), the replay data
(:mod:`~sb3_prodvi.experiments.studies.probe_data`), the two arms and their training
(:mod:`~sb3_prodvi.experiments.studies.probe_predictor`); here, the study over seeds and its table.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from typing import Any, cast

import numpy as np
from gymnasium import spaces

from sb3_prodvi.experiments.studies.probe_config import ProbeConfig
from sb3_prodvi.experiments.studies.probe_data import collect_replay, load_replay, normalise_transitions, replay_transitions
from sb3_prodvi.experiments.studies.probe_predictor import distilled_modules, probe_networks, train_predictor
from sb3_prodvi.hyperparams import PROTOCOL, STUDY

__all__ = ["ProbeResult", "bootstrap_ci", "format_table", "probe_study"]


def bootstrap_ci(
    x: np.ndarray, reps: int = STUDY.probe_bootstrap_reps, confidence: float = PROTOCOL.confidence, seed: int = 0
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
    config: ProbeConfig = ProbeConfig(),  # noqa: B008 - a frozen dataclass, never mutated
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
    :param agent_train_freq: env steps per Deep-TD3 gradient update (see
        :func:`~sb3_prodvi.experiments.studies.probe_data.collect_replay`).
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
