"""Deep-SAC: vanilla SAC with deeper, spectral-normalised value networks (the SAC-table normaliser)."""

from __future__ import annotations

from typing import Any, ClassVar, TypeVar

from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, Schedule
from stable_baselines3.sac import SAC

from sb3_prodvi.common.exploration import UniformWarmupMixin
from sb3_prodvi.common.loading import FlexibleLoadMixin
from sb3_prodvi.deep._common import checked_env
from sb3_prodvi.deep.policies import DeepSACPolicy, running_stats_and_sn_vectors
from sb3_prodvi.envs import make_env
from sb3_prodvi.hyperparams import OPTIM

SelfDeepSAC = TypeVar("SelfDeepSAC", bound="DeepSAC")


class DeepSAC(FlexibleLoadMixin, UniformWarmupMixin, SAC):
    """SAC (Adam, MSE, Polyak targets, automatic entropy tuning, no normaliser, no prioritised
    replay, no auxiliary loss) whose twin value networks have 5 Linear layers, spectral norm on
    layers 2-4, width 450; the squashed-Gaussian actor has SAC's depth at width 450.

    Defaults: learning rate 3e-4, batch 256, 25k pure uniform random steps (as Deep-TD3).
    Other parameters as SB3's ``SAC`` (``tau``, ``ent_coef``, ``train_freq``, ... via ``kwargs``).

    Random streams: replay batches from the model's own stream; the action sampling from torch's
    global generator (``torch.distributions`` takes none; see :mod:`sb3_prodvi.common.streams`).
    """

    normalizes_observations: ClassVar[bool] = False  # an env id is built with make_env(id, normalize=False)
    env_factory = staticmethod(make_env)
    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": DeepSACPolicy}
    policy: DeepSACPolicy

    def __init__(
        self,
        policy: str | type[DeepSACPolicy],
        env: GymEnv | str | None,
        learning_rate: float | Schedule = OPTIM.learning_rate,
        buffer_size: int = OPTIM.buffer_size,
        learning_starts: int = OPTIM.learning_starts,
        batch_size: int = OPTIM.batch_size,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        _init_setup_model: bool = True,
        **kwargs: Any,
    ):
        super().__init__(
            policy,
            checked_env(env, "DeepSAC"),  # type: ignore[arg-type]
            learning_rate=learning_rate,
            buffer_size=buffer_size,
            learning_starts=learning_starts,
            batch_size=batch_size,
            policy_kwargs=dict(policy_kwargs or {}),  # SB3 writes into it: never the caller's dict
            verbose=verbose,
            _init_setup_model=_init_setup_model,
            **kwargs,
        )

    def _setup_model(self) -> None:
        super()._setup_model()
        # Also hard-copy the spectral-norm vectors into the target (see running_stats_and_sn_vectors).
        self.batch_norm_stats = running_stats_and_sn_vectors(self.critic)
        self.batch_norm_stats_target = running_stats_and_sn_vectors(self.critic_target)

    def learn(
        self: SelfDeepSAC,
        total_timesteps: int,
        callback: Any = None,
        log_interval: int = 4,
        tb_log_name: str = "DeepSAC",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfDeepSAC:
        """SB3's ``learn``; tensorboard runs are named ``DeepSAC_<n>`` (SB3's ``SAC`` would write ``SAC_<n>``)."""
        return super().learn(
            total_timesteps=total_timesteps,
            callback=callback,
            log_interval=log_interval,
            tb_log_name=tb_log_name,
            reset_num_timesteps=reset_num_timesteps,
            progress_bar=progress_bar,
        )
