"""What ProDVITD3 and ProDVISAC share around SB3's off-policy loop.

:class:`EncoderCriticAlgorithm` is a mixin placed before SB3's ``TD3`` / ``SAC`` in the MRO. It
provides the paper's defaults, the value update on the encoder-critic (Huber + aux, per-component
gradient clipping, LAP priorities), the hard target sync and saving/restoring NormMethod
statistics with the model. Each algorithm's ``train()`` then only holds its own target and
actor/entropy updates. What the constructors settle before SB3's (the env, defaults, refused
options) is :mod:`~sb3_prodvi.common.constructor`; the torch mechanics of the steps (target copy,
frozen parameters, compile) are :mod:`~sb3_prodvi.common.torch_steps`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import pathlib
import warnings
from collections.abc import Callable, Iterable
from typing import Any, ClassVar

import numpy as np
import torch as th
from stable_baselines3.common.buffers import NStepReplayBuffer
from stable_baselines3.common.type_aliases import ReplayBufferSamples
from stable_baselines3.common.vec_env import VecEnv
from torch import nn

from sb3_prodvi.common.buffers import LAPReplayBuffer
from sb3_prodvi.common.constructor import env_id_of, refuse_memory_optimized_buffer
from sb3_prodvi.common.critic import CriticLoss, EncoderCritic, encoder_critic_loss
from sb3_prodvi.common.exploration import UniformWarmupMixin, gaussian_exploration_noise
from sb3_prodvi.common.loading import FlexibleLoadMixin
from sb3_prodvi.common.normalize import find_normmethod
from sb3_prodvi.common.spaces import validate_env_spaces
from sb3_prodvi.common.torch_steps import compile_available, copy_into_target
from sb3_prodvi.hyperparams import LAP, NETWORK, VALUE, domain_defaults

__all__ = ["EncoderCriticAlgorithm"]


class EncoderCriticAlgorithm(FlexibleLoadMixin, UniformWarmupMixin):
    """Mixin for SB3 off-policy algorithms whose critic is an :class:`EncoderCritic`."""

    critic: EncoderCritic
    critic_target: EncoderCritic
    replay_buffer: Any
    env: VecEnv | None
    _n_updates: int
    # zips saved before these settings were saved with the model trained with the paper's values
    settings_of_older_zips: ClassVar[dict[str, Any]] = {"huber_delta": 1.0, "grad_clip_norm": 20.0}
    # said when the model was built; the saved policy_kwargs repeat it
    quiet_load_warnings: ClassVar[tuple[str, ...]] = ("(activation_fn|net_arch)=.* the actor only",)
    recorded_attributes: ClassVar[dict[str, str]] = {
        **FlexibleLoadMixin.recorded_attributes,
        "VALUE.huber_delta": "huber_delta",
        "VALUE.grad_clip_norm": "grad_clip_norm",
        "VALUE.target_update_interval": "target_update_interval",
        "OPTIM.exploration_noise": "exploration_noise",
        "LAP.priority_exponent": "replay_buffer.priority_exponent",
        "LAP.min_priority": "replay_buffer.min_priority",
        "NETWORK.hidden_dim": "policy.hidden_dim",
        "NETWORK.z_dim": "policy.z_dim",
    }  # and NORM.*, from the normaliser (_settings_record)

    def _init_encoder_critic(
        self,
        aux: bool,
        aux_coef: float | None,
        exploration_noise: float,
        target_update_interval: int,
        tau: float | None = None,
        n_steps: int = 1,
        huber_delta: float = VALUE.huber_delta,
        grad_clip_norm: float = VALUE.grad_clip_norm,
    ) -> None:
        """Called from ``__init__`` after SB3's constructor has wrapped the env (``env`` may be
        ``None``: ``load(path)`` for prediction only). Refuses or warns about every argument
        that would otherwise be silently ignored."""
        if not huber_delta > 0 or not grad_clip_norm > 0:
            raise ValueError(f"huber_delta and grad_clip_norm must be > 0, got {huber_delta}, {grad_clip_norm}")
        if aux_coef is not None and aux_coef < 0:
            raise ValueError(f"aux_coef must be >= 0, got {aux_coef}")
        if not aux and aux_coef:
            warnings.warn(
                f"aux=False turns the auxiliary loss off ('w/o Aux'): aux_coef={aux_coef} is not used.",
                UserWarning,
                stacklevel=3,
            )
        if aux_coef is None:
            aux_coef = domain_defaults(env_id_of(self.env)).aux_coef
        if target_update_interval < 1:
            raise ValueError(f"target_update_interval must be >= 1, got {target_update_interval}")
        if target_update_interval == 1:
            warnings.warn(
                "target_update_interval=1 hard-copies the targets after every update, so they equal the "
                "online networks. Here it counts value updates between hard copies (paper: 250), not "
                "Polyak steps as in SB3's SAC.",
                UserWarning,
                stacklevel=3,
            )
        if tau is not None:
            warnings.warn(
                f"tau={tau} is ignored: ProDVI replaces Polyak averaging with a hard copy of the target "
                f"networks every target_update_interval={target_update_interval} value updates.",
                UserWarning,
                stacklevel=3,
            )
        self._refuse_n_step_returns(n_steps)
        self.aux = bool(aux)
        self.aux_coef = float(aux_coef) if aux else 0.0
        self.target_update_interval = int(target_update_interval)
        self.exploration_noise = float(exploration_noise)
        self.huber_delta = float(huber_delta)  # of the value heads' Huber loss; saved with the model
        self.grad_clip_norm = float(grad_clip_norm)  # L2 clip of encoder, value heads, decoder; saved
        self.normalizer_statistics: dict[str, Any] | None = None
        # the zip holds the numbers its buffer and networks run with, not today's defaults of hyperparams.py
        buffer_class = self.replay_buffer_class
        if isinstance(buffer_class, type) and issubclass(buffer_class, LAPReplayBuffer):
            self.replay_buffer_kwargs = {
                "priority_exponent": LAP.priority_exponent,
                "min_priority": LAP.min_priority,
                **(self.replay_buffer_kwargs or {}),  # type: ignore[has-type]
            }
        self.policy_kwargs = {"hidden_dim": NETWORK.hidden_dim, "z_dim": NETWORK.z_dim, **(self.policy_kwargs or {})}  # type: ignore[has-type]
        if self.action_noise is None:
            # no action space yet when load() builds the model without an env; the saved noise follows
            self.action_noise = gaussian_exploration_noise(getattr(self, "action_space", None), exploration_noise)

    def _refuse_n_step_returns(self, n_steps: int) -> None:
        buffer_class = self.replay_buffer_class
        buffer_n_steps = (self.replay_buffer_kwargs or {}).get("n_steps", 1)
        if n_steps > 1 or buffer_n_steps > 1 or (buffer_class is not None and issubclass(buffer_class, NStepReplayBuffer)):
            raise ValueError(
                "n-step returns are not supported: the auxiliary decoder's target is the next observation "
                "(an n-step buffer's next_observations lies n steps ahead) and LAP's priorities are one-step "
                "TD errors; the paper uses 1-step targets. Use the default LAPReplayBuffer."
            )

    # --- optional torch.compile -------------------------------------------------------------------

    def _init_compile(self, compile: bool) -> None:  # the constructor argument's name
        self.compile = bool(compile)

    def _setup_model(self) -> None:
        super()._setup_model()
        if getattr(self, "compile", False):  # also on load(): the flag is saved with the model
            reason = compile_available()
            if reason is not None:
                warnings.warn(f"compile=True: {reason}; training eagerly.", UserWarning, stacklevel=3)
                self.compile = False

    def _compiled(self, step: Callable) -> Callable:
        """``step`` (a bound method of the update), or its ``torch.compile`` d version.

        Whole steps are compiled rather than each network, so inductor sees a target or a loss
        from the inputs to the scalar (graphs built once per model). The random draws stay
        outside (eager), so a compiled update uses the same random numbers as an eager one.
        """
        if not getattr(self, "compile", False):
            return step
        cache = self.__dict__.setdefault("_compiled_steps", {})
        if step.__name__ not in cache:
            cache[step.__name__] = th.compile(step)
        return cache[step.__name__]

    def _compile_fallback(self) -> contextlib.AbstractContextManager:
        """Where a compiled graph fails to build, dynamo runs that step eagerly (and says so).

        A step's code object is shared by every model of the class in the process, each with its
        own guards (one graph per model and step): more variants than dynamo's default limit of 8
        would silently stay eager.
        """
        if not getattr(self, "compile", False):
            return contextlib.nullcontext()
        import torch._dynamo

        return torch._dynamo.config.patch(suppress_errors=True, recompile_limit=64)

    # --- the value update shared by TD3 and SAC -------------------------------------------------

    def _critic_step(self, data: ReplayBufferSamples, target_q: th.Tensor) -> CriticLoss:
        loss = self._compiled(self._critic_loss)(data, target_q)
        self.critic.optimizer.zero_grad()
        loss.total.backward()
        for part in (self.critic.encoder, self.critic.value_heads, self.critic.decoder):
            th.nn.utils.clip_grad_norm_(part.parameters(), self.grad_clip_norm)
        self.critic.optimizer.step()
        if isinstance(self.replay_buffer, LAPReplayBuffer):
            self.replay_buffer.update_priorities_from_td(loss.td_abs)
        return loss._replace(total=loss.total.detach())  # callers keep it for logging only

    def _critic_loss(self, data: ReplayBufferSamples, target_q: th.Tensor) -> CriticLoss:
        return encoder_critic_loss(self.critic, data, target_q, self.aux_coef, self.huber_delta)

    def _target_pairs(self) -> list[tuple[nn.Module, nn.Module]]:
        return [(self.critic, self.critic_target)]

    def _sync_targets_if_due(self) -> bool:
        if self._n_updates % self.target_update_interval != 0:
            return False
        for online, target in self._target_pairs():
            copy_into_target(online, target)
        return True

    def _log_critic(self, losses: list[CriticLoss]) -> None:
        logger = self.logger  # type: ignore[attr-defined]
        logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        logger.record("train/critic_loss", float(np.mean([x.total.item() for x in losses])))
        logger.record("train/value_loss", float(np.mean([x.value.item() for x in losses])))
        logger.record("train/aux_loss", float(np.mean([x.aux.item() for x in losses])))
        if isinstance(self.replay_buffer, LAPReplayBuffer):
            logger.record("train/max_priority", self.replay_buffer.max_priority)

    # --- NormMethod statistics travel with the model --------------------------------------------

    def _excluded_save_params(self) -> list[str]:
        # the Prior object (its program text) stays out of the zip; the small prior_info dict is saved
        return [*super()._excluded_save_params(), "prior", "_warned_predict_without_env", "_compiled_steps"]  # type: ignore[misc]

    def save(
        self,
        path: str | pathlib.Path | io.BufferedIOBase,
        exclude: Iterable[str] | None = None,
        include: Iterable[str] | None = None,
    ) -> None:
        """SB3 ``save`` plus the NormMethod statistics of the training env."""
        norm = find_normmethod(self.env)
        pending = self.normalizer_statistics  # statistics loaded without an env, not yet applied
        if norm is not None:
            self.normalizer_statistics = norm.get_statistics()
        try:
            super().save(path, exclude=exclude, include=include)
        finally:
            self.normalizer_statistics = pending  # the env keeps the live ones; never restore a snapshot

    def _settings_record(self) -> dict[str, Any]:
        """The recorded settings (:attr:`recorded_attributes`) and the normaliser's ``NORM.*``."""
        record = super()._settings_record()
        norm = find_normmethod(self.env)
        pending = self.normalizer_statistics  # loaded without an env: the saved statistics bring their settings
        if norm is not None:
            record.update({f"NORM.{k}": v for k, v in dataclasses.asdict(norm.settings).items()})
        elif isinstance(pending, dict) and isinstance(pending.get("settings"), dict):
            record.update({f"NORM.{k}": v for k, v in pending["settings"].items()})
        return record

    @classmethod
    def _load_env(cls, env: Any, overrides: dict[str, Any]) -> Any:
        """``load``'s env: an id becomes ``make_env(id)`` (NormMethod-wrapped), as the constructor does;
        checked before SB3's asserts, and before the buffer is built ``optimize_memory_usage`` is refused."""
        refuse_memory_optimized_buffer(bool(overrides.get("optimize_memory_usage", False)))
        return validate_env_spaces(super()._load_env(env, overrides))

    def _after_load(self, overrides: dict[str, Any]) -> None:
        """``load()``: the constructor's rules on its keywords; the saved NormMethod statistics are
        restored into the env when one is given.

        Without an env (prediction only) the statistics stay in ``model.normalizer_statistics``
        until ``set_env``; ``predict`` then expects observations normalised by them. The NormMethod
        settings the model was saved with (its clip, ...) come with the statistics.
        """
        super()._after_load(overrides)
        self._check_loaded_settings(overrides)
        self._restore_normalizer()

    def _check_loaded_settings(self, overrides: dict[str, Any]) -> None:
        """SB3's ``load`` writes keyword arguments straight into the model: apply the constructor's rules."""
        if not self.aux and self.aux_coef:
            warnings.warn(
                f"aux=False turns the auxiliary loss off ('w/o Aux'): aux_coef={self.aux_coef} is not used.",
                UserWarning,
                stacklevel=4,
            )
            self.aux_coef = 0.0
        elif self.aux and not self.aux_coef:  # aux=True given to the load of a 'w/o Aux' model
            self.aux_coef = domain_defaults(env_id_of(self.env)).aux_coef
        if overrides.get("tau") is not None:
            warnings.warn(
                f"tau={overrides['tau']} is ignored: the targets are hard-copied every "
                f"target_update_interval={self.target_update_interval} value updates.",
                UserWarning,
                stacklevel=4,
            )
        self._refuse_n_step_returns(int(overrides.get("n_steps", 1)))
        if "exploration_noise" in overrides and "action_noise" not in overrides:
            self.action_noise = gaussian_exploration_noise(self.action_space, overrides["exploration_noise"])

    def set_env(self, env: Any, force_reset: bool = True) -> None:
        super().set_env(env, force_reset=force_reset)
        self._restore_normalizer()

    warn_predict_without_env: ClassVar[bool] = True  # the rl-zoo3 entry point feeds normalised obs

    def predict(self, observation: Any, *args: Any, **kwargs: Any) -> Any:
        if (
            self.env is None
            and self.normalizer_statistics is not None
            and self.warn_predict_without_env
            and not getattr(self, "_warned_predict_without_env", False)
        ):
            warnings.warn(
                "this model was loaded without an env: predict() expects observations normalised with its saved "
                "NormMethod statistics. Pass env=make_env(env_id) to load(), or call set_env(...) first.",
                UserWarning,
                stacklevel=2,
            )
            self._warned_predict_without_env = True  # once per model
        return super().predict(observation, *args, **kwargs)  # type: ignore[misc]

    def _restore_normalizer(self) -> None:
        norm = find_normmethod(self.env)
        if norm is not None and self.normalizer_statistics is not None:
            norm.set_statistics(self.normalizer_statistics)
            self.normalizer_statistics = None  # from now on the env holds the live statistics
