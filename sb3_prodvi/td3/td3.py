"""ProDVITD3: TD3 on the shared SN encoder-critic with aux decoder, LAP, Huber, AdamW, hard sync.

This is the paper's backbone ("AnonMethod"); ``aux=False`` is its "w/o Aux" variant.
Use it with an env wrapped in :class:`~sb3_prodvi.common.normalize.NormMethodVecEnv`
(``sb3_prodvi.make_env`` does this).
"""

from __future__ import annotations

from typing import Any, ClassVar, TypeVar

import numpy as np
import torch as th
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, Schedule
from stable_baselines3.td3 import TD3

from sb3_prodvi.common.algorithm import EncoderCriticAlgorithm
from sb3_prodvi.common.constructor import (
    encoder_critic_constructor_defaults,
    prepare_normalized_env,
    refuse_memory_optimized_buffer,
)
from sb3_prodvi.common.torch_steps import frozen_parameters
from sb3_prodvi.envs import make_env
from sb3_prodvi.hyperparams import OPTIM, VALUE
from sb3_prodvi.hyperparams import TD3 as TD3_DEFAULTS
from sb3_prodvi.td3.policies import MlpPolicy, ProDVITD3Policy

SelfProDVITD3 = TypeVar("SelfProDVITD3", bound="ProDVITD3")


# the ignore below (misc): critic and critic_target are EncoderCritics (ContinuousCritic's interface, not its class)
class ProDVITD3(EncoderCriticAlgorithm, TD3):  # type: ignore[misc]
    """TD3 with the ProDVI encoder-critic (paper defaults; see :mod:`sb3_prodvi.hyperparams`).

    :param aux: train the decoder on the next normalised observation (``False``: "w/o Aux").
    :param aux_coef: weight of the auxiliary loss; ``None`` picks 10 (Gym) or 2 (DMControl).
    :param exploration_noise: std of the Gaussian action noise when ``action_noise`` is None.
    :param target_update_interval: value updates between hard copies of all target networks.
    :param huber_delta: the Huber loss's delta on both value heads (``VALUE.huber_delta``, paper 1).
    :param grad_clip_norm: L2 norm each of encoder, value heads and decoder is clipped to
        (``VALUE.grad_clip_norm``, paper 20). Both are saved with the model.
    :param prior: a :class:`~sb3_prodvi.prior.store.Prior` (``load_prior(env_id)``): distil it into the
        encoder after construction (:func:`~sb3_prodvi.distill.pretrain.apply_prior`); not saved,
        ``prior_info`` (env id, k, hash, settings, report) is. ``prior_kwargs``: the distillation's
        settings by name (``DistillConfig`` fields, ``shrink_alpha``, ``sandbox``, ``cache_dir``, ...).
    :param compile: ``torch.compile`` the update's steps (target, value loss, actor objective) as
        whole graphs: the same math and random numbers, a one-off compile, then a few % faster on a
        CPU (the update is matmul-bound there; see ``benchmarks/RESULTS.md``). Falls back to eager
        with a warning where compile is unavailable or a graph fails to build. Saved with the model.

    Other parameters are SB3's ``TD3``; defaults that differ from SB3 are the paper's:
    ``learning_rate=3e-4``, ``learning_starts=25_000``, ``replay_buffer_class=LAPReplayBuffer``.

    :param tau: not used: the targets are hard-copied every ``target_update_interval`` updates
        (a warning says so when it is given).
    :param n_steps: must be 1 (n-step returns are refused: see ``_refuse_n_step_returns``).
    :param optimize_memory_usage: must be ``False`` (see
        :func:`~sb3_prodvi.common.constructor.refuse_memory_optimized_buffer`).
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": MlpPolicy}
    env_factory = staticmethod(make_env)
    policy: ProDVITD3Policy

    def __init__(
        self,
        policy: str | type[ProDVITD3Policy],
        env: GymEnv | str,
        learning_rate: float | Schedule | None = None,
        buffer_size: int = OPTIM.buffer_size,
        learning_starts: int | None = None,
        batch_size: int = OPTIM.batch_size,
        gamma: float = VALUE.gamma,
        train_freq: int | tuple[int, str] = 1,
        gradient_steps: int = 1,
        action_noise: ActionNoise | None = None,
        replay_buffer_class: type[ReplayBuffer] | None = None,
        replay_buffer_kwargs: dict[str, Any] | None = None,
        optimize_memory_usage: bool = False,
        policy_delay: int = TD3_DEFAULTS.policy_delay,
        target_policy_noise: float = TD3_DEFAULTS.target_policy_noise,
        target_noise_clip: float = TD3_DEFAULTS.target_noise_clip,
        aux: bool = True,
        aux_coef: float | None = None,
        exploration_noise: float = OPTIM.exploration_noise,
        target_update_interval: int = VALUE.target_update_interval,
        tau: float | None = None,
        n_steps: int = VALUE.n_step,
        huber_delta: float = VALUE.huber_delta,
        grad_clip_norm: float = VALUE.grad_clip_norm,
        prior: Any = None,
        prior_kwargs: dict[str, Any] | None = None,
        compile: bool = False,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
    ):
        refuse_memory_optimized_buffer(optimize_memory_usage)
        replay_buffer_class, learning_starts, learning_rate = encoder_critic_constructor_defaults(
            replay_buffer_class, learning_starts, learning_rate
        )
        super().__init__(
            policy,
            prepare_normalized_env(env, make_env),
            learning_rate=learning_rate,
            buffer_size=buffer_size,
            learning_starts=learning_starts,
            batch_size=batch_size,
            gamma=gamma,
            train_freq=train_freq,
            gradient_steps=gradient_steps,
            action_noise=action_noise,
            replay_buffer_class=replay_buffer_class,
            replay_buffer_kwargs=replay_buffer_kwargs,
            policy_delay=policy_delay,
            target_policy_noise=target_policy_noise,
            target_noise_clip=target_noise_clip,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            policy_kwargs=dict(policy_kwargs or {}),  # SB3 writes into it: never the caller's dict
            verbose=verbose,
            seed=seed,
            device=device,
            _init_setup_model=False,
        )
        self._init_encoder_critic(
            aux, aux_coef, exploration_noise, target_update_interval, tau, n_steps, huber_delta, grad_clip_norm
        )
        self.prior, self.prior_kwargs, self.prior_info = prior, dict(prior_kwargs or {}), None
        self._init_compile(compile)
        if _init_setup_model:
            self._setup_model()
            if prior is not None or self.prior_kwargs:
                # distil the prior into the fresh encoder (not on load(): the saved weights follow);
                # the stage is imported only here, so importing the algorithm loads none of it
                from sb3_prodvi.distill.pretrain import apply_prior

                self.prior_info = apply_prior(self, prior, self.prior_kwargs)

    def _target_pairs(self) -> list:
        return [(self.critic, self.critic_target), (self.actor, self.actor_target)]

    def train(self, gradient_steps: int, batch_size: int = OPTIM.batch_size) -> None:
        self.policy.set_training_mode(True)
        with self._compile_fallback():
            self._train(gradient_steps, batch_size)

    def _train(self, gradient_steps: int, batch_size: int) -> None:
        self._update_learning_rate([self.actor.optimizer, self.critic.optimizer])
        critic_losses, actor_losses = [], []
        for _ in range(gradient_steps):
            self._n_updates += 1
            data = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)

            # the model's own target-noise stream, not torch's global one (common/streams.py)
            noise = th.randn(
                data.actions.shape,
                generator=self.random_streams.target_noise,
                device=data.actions.device,
                dtype=data.actions.dtype,
            )
            noise = (noise * self.target_policy_noise).clamp(-self.target_noise_clip, self.target_noise_clip)
            target_q = self._compiled(self._target_q)(data, noise)
            critic_losses.append(self._critic_step(data, target_q))  # Huber + aux, clip, LAP priorities

            if self._n_updates % self.policy_delay == 0:
                with frozen_parameters(self.critic):  # the critic is read here, not trained
                    actor_loss = self._compiled(self._actor_objective)(data.observations)
                self.actor.optimizer.zero_grad()
                # gradients into the actor only: the critic weight gradients of this pass would be
                # discarded by the next critic zero_grad anyway (same update, ~10% less work)
                actor_loss.backward(inputs=list(self.actor.parameters()))
                self.actor.optimizer.step()
                actor_losses.append(actor_loss.item())

            self._sync_targets_if_due()  # hard copy of critic and actor every 250 updates

        self._log_critic(critic_losses)
        if actor_losses:
            self.logger.record("train/actor_loss", float(np.mean(actor_losses)))

    @th.no_grad()
    def _target_q(self, data: Any, noise: th.Tensor) -> th.Tensor:
        """Clipped double-Q target with target policy smoothing (``noise`` drawn by the caller)."""
        next_actions = (self.actor_target(data.next_observations) + noise).clamp(-1, 1)
        next_q = th.min(*self.critic_target(data.next_observations, next_actions))
        return data.rewards + (1 - data.dones) * self.gamma * next_q

    def _actor_objective(self, obs: th.Tensor) -> th.Tensor:
        return -self.critic.mean_q(obs, self.actor(obs)).mean()

    def learn(
        self: SelfProDVITD3,
        total_timesteps: int,
        callback: Any = None,
        log_interval: int = 4,
        tb_log_name: str = "ProDVITD3",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfProDVITD3:
        return super().learn(
            total_timesteps=total_timesteps,
            callback=callback,
            log_interval=log_interval,
            tb_log_name=tb_log_name,
            reset_num_timesteps=reset_num_timesteps,
            progress_bar=progress_bar,
        )
