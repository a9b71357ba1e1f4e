"""The paper's default hyperparameters, in one place.

Every default used by the algorithms, the normaliser, the buffer and the prior pipeline
is read from here (paper: Table "Default hyperparameters of AnonMethod and NormMethod"
and Table "Default hyperparameters of ProDVI"; SPEC.md section 2). Nothing else in the
package should carry one of these numbers as a literal.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class NetworkDefaults:
    hidden_dim: int = 450  # every hidden layer: encoder, value heads, decoder, actor
    z_dim: int = 450  # state-action embedding z_sa


@dataclass(frozen=True)
class ValueLearningDefaults:
    gamma: float = 0.99
    n_step: int = 1
    huber_delta: float = 1.0  # Huber (smooth L1) on both value heads; pairs with LAP min priority 1
    grad_clip_norm: float = 20.0  # encoder, value heads, decoder
    target_update_interval: int = 250  # hard copy of every target network, in value updates


@dataclass(frozen=True)
class OptimDefaults:
    learning_rate: float = 3e-4
    weight_decay: float = 1e-4  # AdamW, all networks
    batch_size: int = 256
    buffer_size: int = 1_000_000
    learning_starts: int = 25_000  # uniform random actions before the first update
    exploration_noise: float = 0.1  # N(0, 0.1^2) on the [-1, 1] action scale


@dataclass(frozen=True)
class TD3Defaults:
    policy_delay: int = 2
    target_policy_noise: float = 0.2
    target_noise_clip: float = 0.5


@dataclass(frozen=True)
class LAPDefaults:
    alpha: float = 0.4  # priority exponent
    min_priority: float = 1.0


@dataclass(frozen=True)
class DomainDefaults:
    """What differs between Gymnasium MuJoCo and DMControl."""

    aux_coef: float
    norm_queue_size: int  # NormMethod episode history |Q|; EMA beta = 1 - 1/|Q|
    action_repeat: int


@dataclass(frozen=True)
class NormMethodDefaults:
    clip_obs: float = 10.0
    min_episodes_for_exclusion: int = 10  # the low-return rule only applies once the queue has this many
    iqr_factor: float = 1.5  # Tukey's lower fence: exclude returns below Q1 - 1.5 * IQR
    epsilon: float = 1e-8


@dataclass(frozen=True)
class ProDVIDefaults:
    """Prior distillation (paper Table "Default hyperparameters of ProDVI")."""

    n_synthetic: int = 7_000_000
    obs_clip: float = 10.0  # synthetic o ~ N(0, I) clipped to +-O, targets clipped to +-O
    epochs: int = 5
    batch_size: int = 256
    learning_rate: float = 3e-4
    weight_decay: float = 1e-4
    shrink_alpha: float = 0.5  # theta_init = alpha * theta_pretrained + (1 - alpha) * theta_fresh


@dataclass(frozen=True)
class RuntimeDefaults:
    """Process settings that the ``prodvi`` command applies (importing the library changes nothing)."""

    # torch threads for `prodvi train` (`--threads`). Measured (benchmarks/RESULTS.md, bench_backbone
    # details 6, 8, 11) on the 2-core machine shared with other processes: 2 threads made the update
    # 5-27x slower in wall clock (every parallel region waits for the core another process holds;
    # the old update as much as the new), while pretraining on a momentarily idle machine ran 1.5x
    # faster in wall clock at 1.3x the CPU. 1 is the robust choice, and a sweep runs a process per core.
    torch_threads: int = 1


NETWORK = NetworkDefaults()
VALUE = ValueLearningDefaults()
OPTIM = OptimDefaults()
TD3 = TD3Defaults()
LAP = LAPDefaults()
NORM = NormMethodDefaults()
PRODVI = ProDVIDefaults()
RUNTIME = RuntimeDefaults()
GYM = DomainDefaults(aux_coef=10.0, norm_queue_size=200, action_repeat=1)
DMC = DomainDefaults(aux_coef=2.0, norm_queue_size=400, action_repeat=2)

EVAL_FREQ = 5_000  # env steps between evaluations
EVAL_EPISODES = 10
SEEDS = (42, 99, 123, 520, 668)


def is_dmc_id(env_id: str | None) -> bool:
    """True for DeepMind Control Suite ids as registered by shimmy (``dm_control/dog-run-v0``)."""
    return bool(env_id) and str(env_id).startswith("dm_control/")


def domain_defaults(env_id: str | None) -> DomainDefaults:
    """The Gym or DMControl defaults for an environment id (Gym for anything not DMC)."""
    return DMC if is_dmc_id(env_id) else GYM
