"""Deep-TD3: vanilla TD3 with deeper, spectral-normalised value networks (the Gym score normaliser)."""

from __future__ import annotations

from typing import Any, ClassVar, TypeVar

from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, Schedule
from stable_baselines3.td3 import TD3

from sb3_prodvi.common.exploration import UniformWarmupMixin
from sb3_prodvi.common.loading import FlexibleLoadMixin
from sb3_prodvi.common.streams import torch_generator_as_global
from sb3_prodvi.deep._common import checked_env, gaussian_exploration_noise
from sb3_prodvi.deep.policies import DeepTD3Policy, running_stats_and_sn_vectors
from sb3_prodvi.envs import make_env
from sb3_prodvi.hyperparams import OPTIM
from sb3_prodvi.hyperparams import TD3 as TD3_DEFAULTS

SelfDeepTD3 = TypeVar("SelfDeepTD3", bound="DeepTD3")


class DeepTD3(FlexibleLoadMixin, UniformWarmupMixin, TD3):
    """TD3 (Adam, MSE, Polyak targets, no normaliser, no prioritised replay, no auxiliary loss)
    whose twin value networks have 5 Linear layers, spectral norm on layers 2-4, width 450.

    Defaults follow the original TD3 recipe the paper's reference runs use: learning rate 3e-4,
    batch 256, 25k pure uniform random steps (no noise added), then Gaussian exploration noise ``N(0, 0.1^2)``,
    target-policy noise 0.2 clipped at 0.5, policy delay 2.

    :param exploration_noise: std of the Gaussian exploration noise on the [-1, 1] action
        scale, used when ``action_noise`` is ``None``; ``0`` or ``None`` disables it.

    Other parameters as SB3's ``TD3`` (``tau``, ``gamma``, ``train_freq``, ... via ``kwargs``).
    """

    normalizes_observations: ClassVar[bool] = False  # an env id is built with make_env(id, normalize=False)
    env_factory = staticmethod(make_env)
    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": DeepTD3Policy}
    policy: DeepTD3Policy

    def __init__(
        self,
        policy: str | type[DeepTD3Policy],
        env: GymEnv | str | None,
        learning_rate: float | Schedule = OPTIM.learning_rate,
        buffer_size: int = OPTIM.buffer_size,
        learning_starts: int = OPTIM.learning_starts,
        batch_size: int = OPTIM.batch_size,
        action_noise: ActionNoise | None = None,
        exploration_noise: float | None = OPTIM.exploration_noise,
        policy_delay: int = TD3_DEFAULTS.policy_delay,
        target_policy_noise: float = TD3_DEFAULTS.target_policy_noise,
        target_noise_clip: float = TD3_DEFAULTS.target_noise_clip,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        _init_setup_model: bool = True,
        **kwargs: Any,
    ):
        super().__init__(
            policy,
            checked_env(env, "DeepTD3"),  # type: ignore[arg-type]
            learning_rate=learning_rate,
            buffer_size=buffer_size,
            learning_starts=learning_starts,
            batch_size=batch_size,
            action_noise=action_noise,
            policy_delay=policy_delay,
            target_policy_noise=target_policy_noise,
            target_noise_clip=target_noise_clip,
            policy_kwargs=dict(policy_kwargs or {}),  # SB3 writes into it: never the caller's dict
            verbose=verbose,
            _init_setup_model=False,
            **kwargs,
        )
        self.exploration_noise = exploration_noise
        if self.action_noise is None:
            self.action_noise = gaussian_exploration_noise(getattr(self, "action_space", None), exploration_noise)
        if _init_setup_model:
            self._setup_model()

    def _setup_model(self) -> None:
        super()._setup_model()
        # Also hard-copy the spectral-norm vectors into the targets (see running_stats_and_sn_vectors).
        self.critic_batch_norm_stats = running_stats_and_sn_vectors(self.critic)
        self.critic_batch_norm_stats_target = running_stats_and_sn_vectors(self.critic_target)

    def train(self, gradient_steps: int, batch_size: int = OPTIM.batch_size) -> None:
        """SB3's ``TD3.train``, its target-policy noise drawn from the model's ``target_noise`` stream."""
        # SB3 draws it with Tensor.normal_ from torch's global generator and takes no generator
        with torch_generator_as_global(self.random_streams.target_noise):
            super().train(gradient_steps, batch_size)

    def learn(
        self: SelfDeepTD3,
        total_timesteps: int,
        callback: Any = None,
        log_interval: int = 4,
        tb_log_name: str = "DeepTD3",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfDeepTD3:
        """SB3's ``learn``; tensorboard runs are named ``DeepTD3_<n>`` (SB3's ``TD3`` would write ``TD3_<n>``)."""
        return super().learn(
            total_timesteps=total_timesteps,
            callback=callback,
            log_interval=log_interval,
            tb_log_name=tb_log_name,
            reset_num_timesteps=reset_num_timesteps,
            progress_bar=progress_bar,
        )
