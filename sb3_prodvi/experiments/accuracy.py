"""``prodvi study accuracy``: how far a prior's one-step prediction is from the real environment.

The paper's prior-accuracy study (SPEC §4): each prior against the true next observation on
random-action transitions of the real env, next to the *copy baseline* (``next_obs = obs``),
which says how much one step changes the observation at all. Per transition (mean over dims):

* ``mse``  — mean squared error in the env's raw units;
* ``mape`` — mean absolute percentage error, ``|pred - true| / max(|true|, 1e-3)`` (the floor
  keeps dims that sit at 0, e.g. contact forces, from dividing by zero);
* ``std_mse`` — squared error in units of the real next observation's per-dim std over the
  sample (dims with zero std left out): comparable across envs and dims.

Each is summarised over transitions by mean, std and IQM (25% trimmed mean). Transitions come
from ``make_env(env_id, normalize=False)`` (float32 observations, DMC flattening and action
repeat, exactly what the agent sees), uniform random actions, resets as episodes end; the
prior runs in the sandbox on the real observations in the env's units.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from scipy import stats

__all__ = ["AccuracyRow", "collect_random_transitions", "prediction_errors", "prior_accuracy", "format_table"]

_MAPE_FLOOR = 1e-3


def collect_random_transitions(env_id: str, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``n`` (obs, action, next_obs) of uniform random actions; ``next_obs`` is the true terminal
    observation where an episode ended (not the reset one)."""
    from sb3_prodvi.envs import make_env

    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    env = make_env(env_id, n_envs=1, seed=seed, normalize=False)
    env.action_space.seed(seed)
    obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]
    obs, act, nxt = np.empty((n, obs_dim)), np.empty((n, act_dim)), np.empty((n, obs_dim))
    o = env.reset()
    try:
        for i in range(n):
            a = env.action_space.sample()[None]
            o2, _, done, infos = env.step(a)
            obs[i], act[i] = o[0], a[0]
            nxt[i] = infos[0]["terminal_observation"] if done[0] else o2[0]
            o = o2
    finally:
        env.close()
    return obs, act, nxt


def prediction_errors(pred: np.ndarray, true: np.ndarray, true_std: np.ndarray) -> dict[str, np.ndarray]:
    """Per-transition ``mse``, ``mape`` and ``std_mse`` (see the module docstring)."""
    err = pred - true
    varying = true_std > 0
    return {
        "mse": np.mean(err**2, axis=1),
        "mape": np.mean(np.abs(err) / np.maximum(np.abs(true), _MAPE_FLOOR), axis=1),
        "std_mse": np.mean((err[:, varying] / true_std[varying]) ** 2, axis=1),
    }


def _summary(x: np.ndarray) -> tuple[float, float, float]:
    return float(np.mean(x)), float(np.std(x)), float(stats.trim_mean(x, 0.25))


@dataclass
class AccuracyRow:
    """One prior (or the copy baseline) on one env: each metric as (mean, std, IQM) over transitions."""

    env_id: str
    name: str  # "prior #k" or "copy baseline"
    n: int
    n_failed: int
    mse: tuple[float, float, float]
    mape: tuple[float, float, float]
    std_mse: tuple[float, float, float]

    def summary(self) -> dict[str, Any]:
        return asdict(self)


def _rows(env_id: str, name: str, pred: np.ndarray, ok: np.ndarray, nxt: np.ndarray, std: np.ndarray) -> AccuracyRow:
    errs = prediction_errors(pred[ok], nxt[ok], std)
    return AccuracyRow(env_id, name, int(ok.sum()), int((~ok).sum()),
                       *(_summary(errs[k]) for k in ("mse", "mape", "std_mse")))


def prior_accuracy(env_id: str, ks: tuple[int, ...] = (1, 2, 3), n: int = 100_000, seed: int = 0,
                   root: str | None = None, data: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
                   ) -> list[AccuracyRow]:
    """The copy baseline and each stored prior ``#k`` of ``env_id`` on the same ``n`` transitions.

    A DMC task id uses its domain's priors. ``data`` (obs, act, next_obs) replaces the collection.
    Failed rows of a prior (NaN, exceptions) are counted and left out of its metrics.
    """
    from sb3_prodvi.prior.store import load_prior
    from sb3_prodvi.sandbox import PriorSandbox

    obs, act, nxt = data if data is not None else collect_random_transitions(env_id, n, seed)
    std = nxt.std(axis=0)
    rows = [_rows(env_id, "copy baseline", obs, np.ones(len(obs), bool), nxt, std)]
    for k in ks:
        prior = load_prior(env_id, k=k, root=root)
        with PriorSandbox(prior.source, prior.obs_dim, prior.act_dim, action_low=prior.action_low,
                          action_high=prior.action_high) as sandbox:
            res = sandbox.evaluate(obs, act, check=False)
        rows.append(_rows(env_id, f"prior #{k}", res.next_obs, res.ok & np.all(np.isfinite(res.next_obs), axis=1),
                          nxt, std))
    return rows


def format_table(rows: list[AccuracyRow]) -> str:
    """Markdown: per env and prior, std-unit MSE, raw MSE and MAPE (mean / std / IQM over
    transitions), failures."""
    metrics = ("MSE (std units)", "MSE (raw)", "MAPE")
    head = " | ".join(f"{m} mean | std | IQM" for m in metrics)
    lines = [f"| env | predictor | n | failed | {head} |", "|---|---|---|---|" + "---|" * 3 * len(metrics)]
    for r in rows:
        cells = " | ".join(f"{v:.4g}" for metric in (r.std_mse, r.mse, r.mape) for v in metric)
        lines.append(f"| {r.env_id} | {r.name} | {r.n} | {r.n_failed} | {cells} |")
    return "\n".join(lines)
