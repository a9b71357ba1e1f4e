"""The probe's data (:mod:`~sb3_prodvi.experiments.studies.probe`, "Data"): a Deep-TD3 agent's replay
buffer, collected or loaded, as ``(obs, action, next_obs)`` rows, and their normalisation."""

from __future__ import annotations

from typing import Any

import numpy as np

from sb3_prodvi.hyperparams import NORM, PROTOCOL

_STD_FLOOR = 1e-8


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
