"""ProDVISAC: SAC on the same encoder-critic, buffer and normaliser as ProDVITD3.

Squashed-Gaussian actor, automatic entropy tuning, and a hard copy of the critic target every
250 value updates instead of Polyak averaging. ``aux=False`` gives the "w/o Aux" variant.
"""

from __future__ import annotations

from typing import Any, ClassVar, TypeVar

import numpy as np
import torch as th
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, Schedule
from stable_baselines3.sac import SAC

from sb3_prodvi.common.algorithm import EncoderCriticAlgorithm
from sb3_prodvi.common.constructor import (
    encoder_critic_constructor_defaults,
    prepare_normalized_env,
    refuse_memory_optimized_buffer,
)
from sb3_prodvi.common.torch_steps import frozen_parameters
from sb3_prodvi.envs import make_env
from sb3_prodvi.hyperparams import OPTIM, VALUE
from sb3_prodvi.sac.policies import MlpPolicy, ProDVISACPolicy

SelfProDVISAC = TypeVar("SelfProDVISAC", bound="ProDVISAC")


# the ignore below (misc): critic and critic_target are EncoderCritics (ContinuousCritic's interface, not its class)
class ProDVISAC(EncoderCriticAlgorithm, SAC):  # type: ignore[misc]
    """SAC with the ProDVI encoder-critic (paper defaults; see :mod:`sb3_prodvi.hyperparams`).

    :param aux: train the decoder on the next normalised observation (``False``: "w/o Aux").
    :param aux_coef: weight of the auxiliary loss; ``None`` picks 10 (Gym) or 2 (DMControl).
    :param target_update_interval: value updates between hard copies of the critic target. Unlike
        SB3's SAC (Polyak steps every N updates), this counts updates between hard copies.
    :param tau: not used (hard copies replace Polyak averaging; a warning says so when it is given).
    :param n_steps: must be 1 (n-step returns are refused: see ``_refuse_n_step_returns``).
    :param optimize_memory_usage: must be ``False`` (see
        :func:`~sb3_prodvi.common.constructor.refuse_memory_optimized_buffer`).
    :param action_noise: added to the policy's sampled actions after warm-up, as in SB3's SAC
        (default ``None``: SAC explores through its stochastic policy).
    :param use_sde: gSDE exploration in the actor, as in SB3's SAC (the critic does not depend on it);
        ``sde_sample_freq`` and ``use_sde_at_warmup`` as in SB3. Not used in the paper.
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

    Other parameters are SB3's ``SAC`` (``ent_coef="auto"``, ``target_entropy="auto"``);
    ``learning_starts`` defaults to 25_000 and ``replay_buffer_class`` to ``LAPReplayBuffer``.

    Random streams: the replay batches come from the model's own ``replay`` stream, but the
    action sampling (rollouts and updates, ``torch.distributions``) from torch's global generator,
    which a stray ``torch`` draw or another model in the process moves (:mod:`sb3_prodvi.common.streams`).
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": MlpPolicy}
    env_factory = staticmethod(make_env)
    policy: ProDVISACPolicy

    def __init__(
        self,
        policy: str | type[ProDVISACPolicy],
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
        ent_coef: str | float = "auto",
        target_entropy: str | float = "auto",
        use_sde: bool = False,
        sde_sample_freq: int = -1,
        use_sde_at_warmup: bool = False,
        aux: bool = True,
        aux_coef: float | None = None,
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
            ent_coef=ent_coef,
            target_entropy=target_entropy,
            use_sde=use_sde,
            sde_sample_freq=sde_sample_freq,
            use_sde_at_warmup=use_sde_at_warmup,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            policy_kwargs=dict(policy_kwargs or {}),  # SB3 writes into it: never the caller's dict
            verbose=verbose,
            seed=seed,
            device=device,
            _init_setup_model=False,
        )
        # SAC explores through its stochastic policy: no extra action noise unless action_noise is given
        self._init_encoder_critic(aux, aux_coef, 0.0, target_update_interval, tau, n_steps, huber_delta, grad_clip_norm)
        self.prior, self.prior_kwargs, self.prior_info = prior, dict(prior_kwargs or {}), None
        self._init_compile(compile)
        if _init_setup_model:
            self._setup_model()
            if prior is not None or self.prior_kwargs:
                # distil the prior into the fresh encoder (not on load(): the saved weights follow);
                # the stage is imported only here, so importing the algorithm loads none of it
                from sb3_prodvi.distill.pretrain import apply_prior

                self.prior_info = apply_prior(self, prior, self.prior_kwargs)

    def _entropy_coef_step(self, log_prob: th.Tensor) -> th.Tensor:
        """Automatic entropy tuning (as SB3's SAC); returns the coefficient to use this update."""
        if self.ent_coef_optimizer is None or self.log_ent_coef is None:
            return self.ent_coef_tensor
        assert isinstance(self.target_entropy, float)  # set by SB3's _setup_model, as in SB3's SAC.train
        ent_coef = th.exp(self.log_ent_coef.detach())
        ent_coef_loss = -(self.log_ent_coef * (log_prob + self.target_entropy).detach()).mean()
        self.ent_coef_optimizer.zero_grad()
        ent_coef_loss.backward()
        self.ent_coef_optimizer.step()
        return ent_coef

    def train(self, gradient_steps: int, batch_size: int = OPTIM.batch_size) -> None:
        self.policy.set_training_mode(True)
        with self._compile_fallback():
            self._train(gradient_steps, batch_size)

    def _train(self, gradient_steps: int, batch_size: int) -> None:
        optimizers = [self.actor.optimizer, self.critic.optimizer]
        if self.ent_coef_optimizer is not None:
            optimizers.append(self.ent_coef_optimizer)
        self._update_learning_rate(optimizers)
        critic_losses, actor_losses, ent_coefs = [], [], []
        for _ in range(gradient_steps):
            self._n_updates += 1
            data = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)
            if self.use_sde:  # a fresh gSDE noise matrix per gradient step, as SB3's SAC
                self.actor.reset_noise()

            actions_pi, log_prob = self.actor.action_log_prob(data.observations)
            ent_coef = self._entropy_coef_step(log_prob.reshape(-1, 1))
            ent_coefs.append(ent_coef.item())

            with th.no_grad():  # soft clipped double-Q target (the sampling stays eager)
                next_actions, next_log_prob = self.actor.action_log_prob(data.next_observations)
                target_q = self._compiled(self._target_q)(data, next_actions, next_log_prob, ent_coef)
            critic_losses.append(self._critic_step(data, target_q))  # Huber + aux, clip, LAP priorities

            with frozen_parameters(self.critic):  # the critic is read here, not trained
                min_q_pi = self._compiled(self._min_q)(data.observations, actions_pi)
            actor_loss = (ent_coef * log_prob.reshape(-1, 1) - min_q_pi).mean()
            self.actor.optimizer.zero_grad()
            # gradients into the actor only: the critic weight gradients of this pass would be
            # discarded by the next critic zero_grad anyway (same update, less work)
            actor_loss.backward(inputs=list(self.actor.parameters()))
            self.actor.optimizer.step()
            actor_losses.append(actor_loss.item())

            self._sync_targets_if_due()  # hard copy of the critic every 250 updates

        self._log_critic(critic_losses)
        self.logger.record("train/actor_loss", float(np.mean(actor_losses)))
        self.logger.record("train/ent_coef", float(np.mean(ent_coefs)))

    @th.no_grad()
    def _target_q(self, data: Any, next_actions: th.Tensor, next_log_prob: th.Tensor, ent_coef: th.Tensor) -> th.Tensor:
        next_q = th.min(*self.critic_target(data.next_observations, next_actions))
        next_q = next_q - ent_coef * next_log_prob.reshape(-1, 1)
        return data.rewards + (1 - data.dones) * self.gamma * next_q

    def _min_q(self, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        return th.min(*self.critic(obs, actions))

    def learn(
        self: SelfProDVISAC,
        total_timesteps: int,
        callback: Any = None,
        log_interval: int = 4,
        tb_log_name: str = "ProDVISAC",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfProDVISAC:
        return super().learn(
            total_timesteps=total_timesteps,
            callback=callback,
            log_interval=log_interval,
            tb_log_name=tb_log_name,
            reset_num_timesteps=reset_num_timesteps,
            progress_bar=progress_bar,
        )
