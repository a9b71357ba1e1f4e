"""``prodvi study accuracy``: how far a prior's one-step prediction is from the real environment.

The paper's prior-accuracy study (docs/method.rst, 'Experiments'): each prior against the true next observation on
random-action transitions of the real env, next to two baselines that need no prior:

* the *copy baseline* (``next_obs = obs``): how much one step changes the observation at all;
* the *linear baseline*: ``next_obs ~ [obs, action, 1] @ W``, ``W`` the least-squares fit
  (``numpy.linalg.lstsq``) on as many *other* random-action transitions of the same env, collected
  with the seed :func:`fit_seed` (other episodes, so the fit set and the evaluation set share no
  transition). A prior that loses to it has learnt less than a linear regression on real data.

Per transition (mean over dims):

* ``mse``  — mean squared error in the env's raw units;
* ``mape`` — mean absolute percentage error, ``|pred - true| / max(|true|, 1e-3)`` (the floor
  keeps dims that sit at 0, e.g. contact forces, from dividing by zero);
* ``std_mse`` — squared error in units of the real next observation's per-dim std over the
  sample (dims with zero std left out): comparable across envs and dims.

Each is summarised over transitions by mean, std and IQM (25% trimmed mean). Transitions come
from ``make_env(env_id, normalize=False)`` (float32 observations, DMC flattening and action
repeat, exactly what the agent sees), uniform random actions, resets as episodes end; the
prior runs in the sandbox on the real observations in the env's units.

Reproducibility: for a seed the study is bit-for-bit the same from run to run and process to
process, on the same versions and CPU. It is not across MuJoCo versions: 4.0.1 and 4.1.0 give the
same float32 observations on short episodes (random Hopper, Walker2d, Humanoid fall within tens of
steps) but not on long ones (HalfCheetah, Ant, DMC run to the time limit and the difference grows).
Nor, in the last digits, across CPUs and thread counts: numpy's SIMD kernels (sin, cos, tanh, ...)
round differently per instruction set, and OpenBLAS's least squares with the number of BLAS
threads (the linear fit; ``OPENBLAS_NUM_THREADS``). So each row records a sha256 of its
transitions, and :func:`study_outputs` writes the versions, CPU features and BLAS thread settings
beside the numbers.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import asdict, dataclass
from typing import Any, cast

import numpy as np
from scipy import stats

from sb3_prodvi.hyperparams import STUDY

__all__ = [
    "AccuracyRow",
    "collect_random_transitions",
    "fit_linear",
    "fit_seed",
    "format_table",
    "linear_predict",
    "prediction_errors",
    "prior_accuracy",
    "study_outputs",
    "transitions_sha256",
]

_MAPE_FLOOR = 1e-3
_FIT_SEED_OFFSET = 1_000_003  # far from the seeds one would pass for evaluation sets
_THREAD_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def collect_random_transitions(env_id: str, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``n`` (obs, action, next_obs) of uniform random actions; ``next_obs`` is the true terminal
    observation where an episode ended (not the reset one)."""
    from sb3_prodvi.envs import make_env

    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    env = make_env(env_id, n_envs=1, seed=seed, normalize=False)
    env.action_space.seed(seed)
    (obs_dim,), (act_dim,) = env.observation_space.shape or (), env.action_space.shape or ()  # flat Boxes (make_env)
    obs, act, nxt = np.empty((n, obs_dim)), np.empty((n, act_dim)), np.empty((n, obs_dim))
    o = cast(np.ndarray, env.reset())
    try:
        for i in range(n):
            a = env.action_space.sample()[None]
            o2, _, done, infos = env.step(a)
            o2 = cast(np.ndarray, o2)
            obs[i], act[i] = o[0], a[0]
            nxt[i] = infos[0]["terminal_observation"] if done[0] else o2[0]
            o = o2
    finally:
        env.close()
    return obs, act, nxt


def fit_seed(seed: int) -> int:
    """The seed of the linear baseline's fitting transitions for evaluation seed ``seed``."""
    return seed + _FIT_SEED_OFFSET


def transitions_sha256(obs: np.ndarray, act: np.ndarray, nxt: np.ndarray) -> str:
    """sha256 over the shapes and float64 bytes of (obs, act, next_obs): equal iff the data is."""
    h = hashlib.sha256()
    for x in (obs, act, nxt):
        x = np.ascontiguousarray(x, dtype=np.float64)
        h.update(repr(x.shape).encode())
        h.update(x.tobytes())
    return h.hexdigest()


def _design(obs: np.ndarray, act: np.ndarray) -> np.ndarray:
    return np.concatenate([obs, act, np.ones((len(obs), 1))], axis=1)


def fit_linear(obs: np.ndarray, act: np.ndarray, nxt: np.ndarray) -> np.ndarray:
    """``W`` (obs_dim + act_dim + 1, obs_dim) minimising ``|[obs, act, 1] @ W - nxt|^2``
    (``numpy.linalg.lstsq``; the minimum-norm solution when under-determined)."""
    w, *_ = np.linalg.lstsq(_design(obs, act), nxt, rcond=None)
    return w


def linear_predict(w: np.ndarray, obs: np.ndarray, act: np.ndarray) -> np.ndarray:
    """The linear baseline's next observations: ``[obs, act, 1] @ w``."""
    return _design(obs, act) @ w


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
    """One prior (or baseline) on one env: each metric as (mean, std, IQM) over transitions;
    ``data_sha256``: :func:`transitions_sha256` of the evaluation transitions, ``fit_sha256`` of
    the linear baseline's fitting ones."""

    env_id: str
    name: str  # "prior #k", "copy baseline" or "linear baseline"
    n: int
    n_failed: int
    mse: tuple[float, float, float]
    mape: tuple[float, float, float]
    std_mse: tuple[float, float, float]
    data_sha256: str = ""
    fit_sha256: str = ""

    def summary(self) -> dict[str, Any]:
        return asdict(self)


def _rows(env_id: str, name: str, pred: np.ndarray, ok: np.ndarray, nxt: np.ndarray, std: np.ndarray) -> AccuracyRow:
    errs = prediction_errors(pred[ok], nxt[ok], std)
    mse, mape, std_mse = (_summary(errs[k]) for k in ("mse", "mape", "std_mse"))
    return AccuracyRow(env_id, name, int(ok.sum()), int((~ok).sum()), mse, mape, std_mse)


Transitions = tuple[np.ndarray, np.ndarray, np.ndarray]


def prior_accuracy(
    env_id: str,
    ks: tuple[int, ...] = (1, 2, 3),
    n: int = STUDY.accuracy_n,
    seed: int = 0,
    root: str | None = None,
    data: Transitions | None = None,
    fit_data: Transitions | None = None,
) -> list[AccuracyRow]:
    """The copy baseline, the linear baseline and each stored prior ``#k`` of ``env_id`` on the
    same ``n`` transitions (seed ``seed``).

    A DMC task id uses its domain's priors. ``data`` (obs, act, next_obs) replaces the collection;
    ``fit_data`` replaces the linear baseline's ``n`` fitting transitions of seed
    :func:`fit_seed` (with ``data`` and no ``fit_data`` there is no linear row). Failed rows of a
    prior (NaN, exceptions) are counted and left out of its metrics.
    """
    from sb3_prodvi.prior.store import load_prior
    from sb3_prodvi.sandbox import PriorSandbox

    if fit_data is None and data is None:
        fit_data = collect_random_transitions(env_id, n, fit_seed(seed))
    obs, act, nxt = data if data is not None else collect_random_transitions(env_id, n, seed)
    std = nxt.std(axis=0)
    everywhere = np.ones(len(obs), bool)
    rows = [_rows(env_id, "copy baseline", obs, everywhere, nxt, std)]
    if fit_data is not None:
        pred = linear_predict(fit_linear(*fit_data), obs, act)
        rows.append(_rows(env_id, "linear baseline", pred, everywhere, nxt, std))
        rows[-1].fit_sha256 = transitions_sha256(*fit_data)
    for k in ks:
        prior = load_prior(env_id, k=k, root=root)
        with PriorSandbox(
            prior.source, prior.obs_dim, prior.act_dim, action_low=prior.action_low, action_high=prior.action_high
        ) as sandbox:
            res = sandbox.evaluate(obs, act, check=False)
        rows.append(_rows(env_id, f"prior #{k}", res.next_obs, res.ok & np.all(np.isfinite(res.next_obs), axis=1), nxt, std))
    digest = transitions_sha256(obs, act, nxt)
    for r in rows:
        r.data_sha256 = digest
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


def format_headline(rows: list[AccuracyRow]) -> str:
    """Markdown: one line per env, the std-unit MSE mean of each predictor side by side, and how
    many of the env's priors have a larger one than the linear baseline."""
    envs = list(dict.fromkeys(r.env_id for r in rows))
    names = list(dict.fromkeys(r.name for r in rows))
    lines = [f"| env | {' | '.join(names)} | priors worse than linear |", "|---|" + "---|" * (len(names) + 1)]
    for env in envs:
        mine = {r.name: r.std_mse[0] for r in rows if r.env_id == env}
        linear = mine.get("linear baseline")
        priors = [v for k, v in mine.items() if k.startswith("prior #")]
        worse = "" if linear is None else f"{sum(v > linear for v in priors)} of {len(priors)}"
        cells = " | ".join(f"{mine[k]:.4g}" if k in mine else "" for k in names)
        lines.append(f"| {env} | {cells} | {worse} |")
    return "\n".join(lines)


def _provenance() -> dict[str, Any]:
    """Versions, revision and machine (as in a run's ``run.json``) plus numpy's SIMD kernels."""
    from sb3_prodvi.experiments.run.log import run_metadata

    info = run_metadata()
    info.pop("started", None)  # a rerun's .json then differs only where the code or machine does
    try:  # which instruction sets numpy dispatches to on this CPU (they round differently)
        from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__

        info["machine"]["numpy_simd"] = [f for f in __cpu_dispatch__ if __cpu_features__.get(f)]
    except ImportError:
        pass
    info["machine"]["blas_threads_env"] = {k: os.environ[k] for k in _THREAD_VARS if k in os.environ}
    return info


def study_outputs(rows: list[AccuracyRow], n: int, seed: int, command: str) -> tuple[str, dict[str, Any]]:
    """The study's ``.md`` text and ``.json`` object: the command, versions and machine, each
    env's transition digests, the side-by-side table and the full one."""
    info = _provenance()
    v = info["versions"]
    digests = {r.env_id: r.data_sha256 for r in rows}
    fits = {r.env_id: r.fit_sha256 for r in rows if r.fit_sha256}
    md = (
        f"Prior accuracy on {n} random-action transitions per env (seed {seed}; the linear baseline is "
        f"fitted on {n} others, seed {fit_seed(seed)}); see sb3_prodvi/experiments/studies/accuracy.py.\n\n"
        f"Made by `{command}` at {info['git_revision']}, python {info['python']}, "
        + ", ".join(f"{k} {v[k]}" for k in ("mujoco", "dm-control", "gymnasium", "numpy") if k in v)
        + f", numpy SIMD {'+'.join(info['machine'].get('numpy_simd', [])) or 'baseline'}. Same versions and "
        "CPU, same seed: the same digits; the transitions' sha256 (first 12 hex) tells whether a rerun saw "
        "the same data: " + ", ".join(f"{e} {d[:12]}" for e, d in digests.items()) + ".\n\n"
        "Std-unit MSE (mean over transitions) side by side:\n\n"
        f"{format_headline(rows)}\n\nAll metrics:\n\n{format_table(rows)}\n"
    )
    data = {
        "command": command,
        "n": n,
        "seed": seed,
        "fit_seed": fit_seed(seed),
        **info,
        "transitions_sha256": digests,
        "fit_transitions_sha256": fits,
        "rows": [r.summary() for r in rows],
    }
    return md, data
