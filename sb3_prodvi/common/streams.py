"""Random streams owned by a model, not by the process (ProDVI and the Deep reference agents).

SB3 draws the replay batches and the Gaussian exploration noise from numpy's process-wide
generator and TD3's target-policy noise from torch's: two models trained alternately in one
process then change each other's runs, and one stray ``np.random.rand()`` between construction
and ``learn()`` changes the weights. :class:`RandomStreams` gives each model its own generators,
derived from the model's seed with ``numpy.random.SeedSequence(seed).spawn(3)`` (independent
of each other and of the global streams SB3 seeds with the same number):

* ``replay``: a numpy ``Generator`` for the replay buffer's batches
  (:class:`~sb3_prodvi.common.buffers.UniformReplayBuffer`, :class:`~sb3_prodvi.common.buffers.LAPReplayBuffer`);
* ``exploration``: a numpy ``Generator`` for the Gaussian exploration noise
  (:class:`~sb3_prodvi.common.exploration.GaussianActionNoise`);
* ``target_noise``: a ``torch.Generator`` on the model's device for TD3's target-policy noise.

The uniform warm-up actions come from the action space's own generator (SB3 seeds it with the
model's seed); ``load()`` now keeps its saved state instead of reseeding it.

The streams are saved in the model zip (``save`` / ``load`` continue them) and in a run
checkpoint's ``run_state.pkl`` (:func:`sb3_prodvi.experiments.run.state.capture_rng`).
``set_random_seed(seed)`` derives fresh ones. Exact continuation needs the same device type: a
CPU generator's state does not carry over to CUDA (or back), so a model moved between them
draws its target noise from a new stream, derived deterministically from the same seed.

**What stays on the global streams.** SAC (:class:`~sb3_prodvi.sac.sac.ProDVISAC`,
:class:`~sb3_prodvi.deep.deep_sac.DeepSAC`) samples its actions, in the rollouts and in the
updates, through ``torch.distributions`` (``rsample``), which has no generator argument: those
draws use torch's global generator, so a stray ``torch.rand()`` or a second SAC model in the same
process changes a SAC run (numpy and Python draws do not). A user-given ``action_noise`` of
another class, or a replay buffer other than the two above (e.g. an n-step buffer), draws from
wherever it draws (SB3's: numpy's global generator). The network initialisation uses torch's
global generator, seeded by SB3 right before the networks are built, so it is reproducible.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.noise import NormalActionNoise, VectorizedActionNoise

from sb3_prodvi.common.loading import LoadHooks

__all__ = ["RandomStreams", "RandomStreamsMixin", "torch_generator_as_global"]


def _torch_generator(seq: np.random.SeedSequence, device: th.device) -> th.Generator:
    generator = th.Generator(device=device)
    generator.manual_seed(int(seq.generate_state(1, np.uint64)[0]))
    return generator


def _usable(device: th.device) -> bool:
    return device.type == "cpu" or (device.type == "cuda" and th.cuda.is_available())


class RandomStreams:
    """A model's own generators (see the module docstring), seeded from ``seed``.

    :param seed: the model's seed; ``None`` draws fresh entropy from the OS.
    :param device: where ``target_noise`` lives (the model's device).
    """

    def __init__(self, seed: int | None, device: th.device | str = "cpu"):
        self.seed_sequence = np.random.SeedSequence(seed)
        replay, exploration, self._target_seq = self.seed_sequence.spawn(3)
        self.replay = np.random.default_rng(replay)
        self.exploration = np.random.default_rng(exploration)
        self.target_noise = _torch_generator(self._target_seq, th.device(device))

    def to(self, device: th.device | str) -> RandomStreams:
        """Put ``target_noise`` on ``device``: kept on the same device, a new derived stream otherwise."""
        device = th.device(device)
        if self.target_noise.device != device:
            self.target_noise = _torch_generator(self._target_seq.spawn(1)[0], device)
        return self

    def state(self) -> dict[str, Any]:
        """The generators' states (plain data: numpy bit-generator dicts, torch's state tensor)."""
        return {
            "replay": self.replay.bit_generator.state,
            "exploration": self.exploration.bit_generator.state,
            "target_noise": (str(self.target_noise.device), self.target_noise.get_state()),
        }

    def set_state(self, state: dict[str, Any]) -> None:
        """Put :meth:`state` back, into the same generator objects (the buffer and noise hold them)."""
        self.replay.bit_generator.state = state["replay"]
        self.exploration.bit_generator.state = state["exploration"]
        device, torch_state = state["target_noise"]
        if th.device(device) == self.target_noise.device:  # another device's state does not fit (see to())
            self.target_noise.set_state(torch_state)

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["target_noise"] = (str(self.target_noise.device), self.target_noise.get_state())
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        device, torch_state = state.pop("target_noise")
        self.__dict__.update(state)
        device = th.device(device)
        if _usable(device):
            self.target_noise = th.Generator(device=device)
            self.target_noise.set_state(torch_state)
        else:  # saved on a GPU, read without one (e.g. a checkpoint check): a derived CPU stream
            self.target_noise = _torch_generator(self._target_seq.spawn(1)[0], th.device("cpu"))


@contextlib.contextmanager
def torch_generator_as_global(generator: th.Generator) -> Iterator[None]:
    """Inside, torch's default generator of ``generator``'s device draws ``generator``'s stream.

    For SB3 code that draws from the global generator with no way to pass one (SB3's
    ``TD3.train``): on exit the stream's new state goes back into ``generator`` and the global
    one is as it was. Not thread-safe: other threads' draws inside would take from the stream.
    """
    device = generator.device
    default = (
        th.default_generator
        if device.type == "cpu"
        else th.cuda.default_generators[device.index if device.index is not None else th.cuda.current_device()]
    )
    outside = default.get_state()
    default.set_state(generator.get_state())
    try:
        yield
    finally:
        generator.set_state(default.get_state())
        default.set_state(outside)


class GaussianActionNoise(NormalActionNoise):
    """SB3's ``NormalActionNoise`` drawing from ``rng``, the owning model's ``exploration``
    stream (numpy's global generator while ``None``, as SB3's)."""

    rng: np.random.Generator | None = None  # set by the model (RandomStreamsMixin)

    @property
    def sigma(self) -> np.ndarray:
        """The per-dimension standard deviation (a copy)."""
        return np.array(self._sigma)

    def __call__(self) -> np.ndarray:
        if self.rng is None:
            return super().__call__()
        return self.rng.normal(self._mu, self._sigma).astype(self._dtype)


class RandomStreamsMixin(LoadHooks):
    """Place before SB3's off-policy algorithm in the MRO: the model owns :class:`RandomStreams`.

    ``model.random_streams`` is created by ``set_random_seed`` (which SB3's ``_setup_model``
    calls), kept across ``load()``, and attached to the replay buffer and the exploration noise
    whenever they may have been replaced (``_setup_model``, ``load_replay_buffer``, ``learn``).
    An unset or plain SB3 ``ReplayBuffer`` class becomes
    :class:`~sb3_prodvi.common.buffers.UniformReplayBuffer` (the same buffer, sampling from the
    ``replay`` stream).
    """

    random_streams: RandomStreams
    device: th.device
    action_space: Any
    replay_buffer: Any
    replay_buffer_class: Any
    action_noise: Any

    def set_random_seed(self, seed: int | None = None) -> None:
        """SB3's ``set_random_seed`` (global streams, action space, env), plus fresh own streams."""
        super().set_random_seed(seed)  # type: ignore[misc]
        if seed is not None or getattr(self, "random_streams", None) is None:
            self.random_streams = RandomStreams(seed, self.device)
            self._attach_random_streams()

    def _setup_model(self) -> None:
        from sb3_prodvi.common.buffers import UniformReplayBuffer

        # load(): the saved streams and warm-up state are in __dict__; SB3 reseeds below, keep them
        loaded = self.__dict__.get("random_streams")
        space_rng = getattr(self.action_space, "_np_random", None) if loaded is not None else None
        space_state = None if space_rng is None else space_rng.bit_generator.state
        if self.replay_buffer_class in (None, ReplayBuffer) and getattr(self, "n_steps", 1) == 1:
            self.replay_buffer_class = UniformReplayBuffer
        super()._setup_model()  # type: ignore[misc]
        if loaded is not None:
            self.random_streams = loaded.to(self.device)
            if space_state is not None:
                self.action_space.np_random.bit_generator.state = space_state
        self._attach_random_streams()

    def _after_load(self, overrides: dict[str, Any]) -> None:
        """``load()`` continues the saved streams; ``seed=...`` given to it derives fresh ones."""
        super()._after_load(overrides)
        if overrides.get("seed") is not None:  # SB3 reseeds the global streams with it: ours too
            self.set_random_seed(overrides["seed"])

    def load_replay_buffer(self, path: Any, truncate_last_traj: bool = True) -> None:
        """SB3's ``load_replay_buffer``; the buffer then samples from this model's ``replay`` stream."""
        super().load_replay_buffer(path, truncate_last_traj)  # type: ignore[misc]
        self._attach_random_streams()

    def _setup_learn(self, total_timesteps: int, *args: Any, **kwargs: Any) -> tuple[int, Any]:
        result = super()._setup_learn(total_timesteps, *args, **kwargs)  # type: ignore[misc]
        self._attach_random_streams()  # after SB3 wraps (deep-copies) the noise per env
        return result

    def _attach_random_streams(self) -> None:
        from sb3_prodvi.common.buffers import UniformReplayBuffer

        streams = self.__dict__.get("random_streams")
        if streams is None:
            return
        if isinstance(getattr(self, "replay_buffer", None), UniformReplayBuffer):
            self.replay_buffer.rng = streams.replay
        noise = getattr(self, "action_noise", None)
        for each in noise.noises if isinstance(noise, VectorizedActionNoise) else [noise]:
            if isinstance(each, GaussianActionNoise):
                each.rng = streams.exploration  # one stream for all envs: each env gets its own draws
