"""LAP prioritised replay (Fujimoto et al., 2020) as a subclass of SB3's ``ReplayBuffer``.

Priority of a transition = ``max(|delta_1|, |delta_2|)`` clamped at ``min_priority`` then
``^priority_exponent`` (:func:`lap_priority`; the paper's alpha of LAP); new transitions get the
running maximum priority, which is never reset (as in MR.Q); sampling is proportional to
priority. A sum tree makes sampling and priority updates O(batch * log(capacity)) so a 1M buffer
costs no more than a small one.

With ``n_envs > 1`` every (position, env) slot is its own leaf: leaf = pos * n_envs + env.
The tree is a plain numpy array attribute, so priorities survive ``save_replay_buffer`` /
``load_replay_buffer`` (SB3 pickles the buffer object). A buffer not yet full pickles only its filled
rows and priority leaves, and pads them back with zeros on load: a checkpoint of a 1M buffer holds
what was collected, not the capacity (``benchmarks/bench_checkpoint_size.py``). Observations are stored as float32
whatever the space's float dtype (:func:`float32_space`; MuJoCo's float64 only doubles memory).

Both buffers here sample from their own ``rng`` (a numpy ``Generator``: the model's ``replay``
stream, :mod:`sb3_prodvi.common.streams`) instead of numpy's process-wide generator; a buffer used
on its own (``rng`` None) falls back to the global one, as SB3's do.
"""

from __future__ import annotations

from typing import Any, cast

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.type_aliases import ReplayBufferSamples
from stable_baselines3.common.vec_env import VecNormalize

from sb3_prodvi.common.spaces import float32_space
from sb3_prodvi.hyperparams import LAP, refuse_renamed_keywords


def lap_priority(td_abs: th.Tensor, priority_exponent: float, min_priority: float) -> th.Tensor:
    """LAP priority ``max(|td|, min_priority) ** priority_exponent`` from per-sample absolute TD
    errors (already max-reduced over the twin heads)."""
    return td_abs.clamp(min=min_priority).pow(priority_exponent)


class SumTree:
    """Binary sum tree over ``capacity`` leaves, vectorised over batches of indices."""

    def __init__(self, capacity: int):
        self.capacity = capacity
        self.depth = int(np.ceil(np.log2(max(capacity, 2))))
        self.n_leaves = 1 << self.depth
        self.nodes = np.zeros(2 * self.n_leaves, dtype=np.float64)  # nodes[1] is the root

    @property
    def total(self) -> float:
        return float(self.nodes[1])

    def set(self, leaves: np.ndarray, values: np.ndarray) -> None:
        # duplicates in `leaves` keep the last value; parents are recomputed from children
        node = np.asarray(leaves, dtype=np.int64) + self.n_leaves
        self.nodes[node] = values
        for _ in range(self.depth):
            node = np.unique(node >> 1)
            self.nodes[node] = self.nodes[2 * node] + self.nodes[2 * node + 1]

    def get(self, leaves: np.ndarray) -> np.ndarray:
        return self.nodes[np.asarray(leaves, dtype=np.int64) + self.n_leaves]

    def __getstate__(self) -> dict[str, Any]:
        # the leaves up to the last non-zero one: the inner nodes are their sums, rebuilt on load
        leaves = self.nodes[self.n_leaves :]
        used = int(np.flatnonzero(leaves).max()) + 1 if leaves.any() else 0
        return {"capacity": self.capacity, "leaves": leaves[:used].copy()}

    def __setstate__(self, state: dict[str, Any]) -> None:
        if "nodes" in state:  # pickled whole by an older version
            self.__dict__.update(state)
            return
        SumTree.__init__(self, state["capacity"])
        # set() sums each parent from its children, as it did for every update: the same bits as before the save
        self.set(np.arange(len(state["leaves"])), state["leaves"])

    def find(self, mass: np.ndarray) -> np.ndarray:
        """Leaf indices whose cumulative-priority interval contains each ``mass`` in [0, total)."""
        node = np.ones(len(mass), dtype=np.int64)
        mass = mass.astype(np.float64, copy=True)
        for _ in range(self.depth):
            left = 2 * node
            left_mass = self.nodes[left]
            go_right = mass >= left_mass
            mass -= np.where(go_right, left_mass, 0.0)
            node = left + go_right
        return node - self.n_leaves


#: SB3's per-row arrays of a ``ReplayBuffer``, shape (buffer_size, n_envs, ...)
_ROW_ARRAYS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")


class UniformReplayBuffer(ReplayBuffer):
    """SB3's ``ReplayBuffer`` (uniform sampling, ``optimize_memory_usage`` too) drawing its
    batches from ``rng``, the owning model's ``replay`` stream (global numpy while ``None``)."""

    rng: np.random.Generator | None = None  # set by the model (RandomStreamsMixin); pickled with the buffer

    def sample(self, batch_size: int, env: VecNormalize | None = None) -> ReplayBufferSamples:
        if self.optimize_memory_usage and self.full:  # never the slot at pos (its next obs is overwritten)
            batch_inds = (self._integers(1, self.buffer_size, batch_size) + self.pos) % self.buffer_size
        else:
            batch_inds = self._integers(0, self.buffer_size if self.full else self.pos, batch_size)
        return self._get_samples_at(batch_inds, self._integers(0, self.n_envs, batch_size), env)

    def __getstate__(self) -> dict[str, Any]:
        # a buffer not yet full pickles its filled rows only (a 1M Walker2d buffer is ~190 MB whole,
        # saved at every checkpoint); __setstate__ pads them back with the zeros they were allocated as
        state = self.__dict__.copy()
        if not self.full:
            rows = min(self.pos + int(self.optimize_memory_usage), self.buffer_size)
            for name in _ROW_ARRAYS:
                if isinstance(state.get(name), np.ndarray):
                    state[name] = state[name][:rows]
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        for name in _ROW_ARRAYS:  # shorter than the capacity: pickled by __getstate__ before the buffer filled
            kept = state.get(name)
            if isinstance(kept, np.ndarray) and len(kept) < state["buffer_size"]:
                whole = np.zeros((state["buffer_size"], *kept.shape[1:]), dtype=kept.dtype)
                whole[: len(kept)] = kept
                state[name] = whole
        self.__dict__.update(state)

    def _integers(self, low: int, high: int, size: int) -> np.ndarray:
        return np.random.randint(low, high, size=size) if self.rng is None else self.rng.integers(low, high, size=size)

    def _get_samples_at(self, batch_inds: np.ndarray, env_inds: np.ndarray, env: VecNormalize | None) -> ReplayBufferSamples:
        next_obs = (
            self.observations[(batch_inds + 1) % self.buffer_size, env_inds, :]
            if self.optimize_memory_usage
            else self.next_observations[batch_inds, env_inds, :]
        )
        data = (  # Box observations only (validate_env_spaces): _normalize_obs returns arrays
            cast(np.ndarray, self._normalize_obs(self.observations[batch_inds, env_inds, :], env)),
            self.actions[batch_inds, env_inds, :],
            cast(np.ndarray, self._normalize_obs(next_obs, env)),
            (self.dones[batch_inds, env_inds] * (1 - self.timeouts[batch_inds, env_inds])).reshape(-1, 1),
            self._normalize_reward(self.rewards[batch_inds, env_inds].reshape(-1, 1), env),
        )
        return ReplayBufferSamples(*tuple(map(self.to_torch, data)))


class LAPReplayBuffer(UniformReplayBuffer):
    """Replay buffer with LAP prioritised sampling.

    Call :meth:`update_priorities` after each value update with the priorities of the last
    sampled batch (see :func:`lap_priority`). Otherwise a drop-in ``ReplayBuffer``.

    :param priority_exponent: the exponent of :func:`lap_priority` (``LAP.priority_exponent``, the
        paper's alpha 0.4); only used by :meth:`update_priorities_from_td`.
    :param min_priority: lower clamp on ``|TD|`` (``LAP.min_priority``, paper: 1).

    A buffer pickled before issue 16 carries ``alpha``: it loads with that value as its exponent.
    """

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        device: th.device | str = "auto",
        n_envs: int = 1,
        optimize_memory_usage: bool = False,
        handle_timeout_termination: bool = True,
        priority_exponent: float = LAP.priority_exponent,
        min_priority: float = LAP.min_priority,
        **renamed: Any,
    ):
        refuse_renamed_keywords("LAPReplayBuffer", renamed, {"alpha": "is now 'priority_exponent'"})
        if priority_exponent < 0 or min_priority <= 0:
            raise ValueError(f"need priority_exponent >= 0 and min_priority > 0, got {priority_exponent}, {min_priority}")
        if optimize_memory_usage:
            raise ValueError("LAPReplayBuffer does not support optimize_memory_usage=True")
        super().__init__(
            buffer_size,
            float32_space(observation_space),
            action_space,
            device=device,
            n_envs=n_envs,
            optimize_memory_usage=False,
            handle_timeout_termination=handle_timeout_termination,
        )
        self.priority_exponent = float(priority_exponent)
        self.min_priority = min_priority
        self.tree = SumTree(self.buffer_size * self.n_envs)
        self.max_priority = 1.0
        self.last_sampled_leaves: np.ndarray | None = None

    def add(
        self,
        obs: np.ndarray,
        next_obs: np.ndarray,
        action: np.ndarray,
        reward: np.ndarray,
        done: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        leaves = self.pos * self.n_envs + np.arange(self.n_envs)
        self.tree.set(leaves, np.full(self.n_envs, self.max_priority))
        super().add(obs, next_obs, action, reward, done, infos)

    def sample(self, batch_size: int, env: VecNormalize | None = None) -> ReplayBufferSamples:
        if self.size() == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        total = self.tree.total
        rng = np.random if self.rng is None else self.rng
        mass = rng.uniform(0.0, total, size=batch_size)  # i.i.d. proportional draws, as in LAP
        leaves = self.tree.find(np.minimum(mass, np.nextafter(total, 0.0)))
        self.last_sampled_leaves = leaves
        return self._get_samples_at(leaves // self.n_envs, leaves % self.n_envs, env)

    def update_priorities(self, priority: th.Tensor | np.ndarray) -> None:
        """Set the priorities of the last sampled batch (one value per sampled transition)."""
        if self.last_sampled_leaves is None:
            raise RuntimeError("update_priorities called before sample()")
        if isinstance(priority, th.Tensor):
            priority = priority.detach().reshape(-1).cpu().numpy()
        priority = np.asarray(priority, dtype=np.float64).reshape(-1)
        if len(priority) != len(self.last_sampled_leaves):
            raise ValueError(f"got {len(priority)} priorities for a batch of {len(self.last_sampled_leaves)}")
        self.tree.set(self.last_sampled_leaves, priority)
        self.max_priority = max(self.max_priority, float(priority.max()))

    def update_priorities_from_td(self, td_abs: th.Tensor) -> None:
        """Priorities from ``|TD|`` (already max-reduced over heads) with this buffer's exponent and min priority."""
        self.update_priorities(lap_priority(td_abs, self.priority_exponent, self.min_priority))

    def __setstate__(self, state: dict[str, Any]) -> None:
        if "alpha" in state:  # pickled before issue 16, when the exponent was named alpha
            state["priority_exponent"] = state.pop("alpha")
        super().__setstate__(state)

    def priorities(self) -> np.ndarray:
        """Current priorities, shape (buffer_size, n_envs); zero for slots not yet filled."""
        return self.tree.get(np.arange(self.buffer_size * self.n_envs)).reshape(self.buffer_size, self.n_envs)
