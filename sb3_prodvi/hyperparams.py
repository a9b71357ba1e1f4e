"""The paper's settings, one frozen dataclass per component.

Each component takes its settings explicitly and reads no module global: the algorithms'
keyword arguments (``huber_delta=``, ``grad_clip_norm=``...) and the buffer's
(``priority_exponent=``) default to these fields and are saved with the model;
``NormMethodVecEnv(settings=NORM)``, ``PriorSandbox(settings=SANDBOX)``,
``generate_prior(llm=LLM)`` and ``distil_prior(config=DistillConfig(...))`` take whole objects.
The CLI, the sweep, the zoo YAMLs and the studies build from these instead of restating numbers. Sources:
paper Table "Default hyperparameters of AnonMethod and NormMethod" (AnonMethod table), Table
"Default hyperparameters of ProDVI" (ProDVI table), docs/method.rst ('Backbone', 'Decisions'). A default lives here once.

To change a default: edit the field here. To change it for one run: ``dataclasses.replace``, e.g.
``PriorSandbox(..., settings=dataclasses.replace(SANDBOX, sandbox_timeout_s=5))`` or
``ProDVITD3(..., replay_buffer_kwargs=dict(priority_exponent=0.6))``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any


def _require(ok: bool, message: str) -> None:
    if not ok:
        raise ValueError(message)


@dataclass(frozen=True)
class NetworkSettings:
    """Widths (AnonMethod table: 450 for every hidden layer and for z_sa)."""

    hidden_dim: int = 450  # every hidden layer: encoder, value heads, decoder, actor
    z_dim: int = 450  # state-action embedding z_sa


@dataclass(frozen=True)
class ValueUpdateSettings:
    """The encoder-critic's value step (AnonMethod table; docs/method.rst, 'Backbone')."""

    gamma: float = 0.99
    n_step: int = 1
    huber_delta: float = 1.0  # Huber (smooth L1) on both value heads; pairs with LAP min priority 1
    grad_clip_norm: float = 20.0  # encoder, value heads, decoder; each clipped to this L2 norm
    target_update_interval: int = 250  # hard copy of every target network, in value updates

    def __post_init__(self) -> None:
        _require(0.0 <= self.gamma <= 1.0, f"gamma must be in [0, 1], got {self.gamma}")
        _require(self.huber_delta > 0, f"huber_delta must be > 0, got {self.huber_delta}")
        _require(self.grad_clip_norm > 0, f"grad_clip_norm must be > 0, got {self.grad_clip_norm}")
        _require(self.target_update_interval >= 1, f"target_update_interval must be >= 1, got {self.target_update_interval}")


@dataclass(frozen=True)
class OptimSettings:
    """Optimiser and data collection (AnonMethod table)."""

    learning_rate: float = 3e-4
    weight_decay: float = 1e-4  # AdamW, all networks
    batch_size: int = 256
    buffer_size: int = 1_000_000
    learning_starts: int = 25_000  # uniform random actions before the first update
    exploration_noise: float = 0.1  # N(0, 0.1^2) on the [-1, 1] action scale


@dataclass(frozen=True)
class TD3Settings:
    """TD3's own (Fujimoto et al. 2018; AnonMethod table)."""

    policy_delay: int = 2
    target_policy_noise: float = 0.2
    target_noise_clip: float = 0.5


@dataclass(frozen=True)
class LAPSettings:
    """Loss-adjusted prioritised replay (AnonMethod table: alpha 0.4, min priority 1)."""

    priority_exponent: float = 0.4  # the paper's alpha of LAP: p_i = max(|delta_i|, min_priority)^exponent
    min_priority: float = 1.0

    def __post_init__(self) -> None:
        _require(self.priority_exponent >= 0, f"priority_exponent must be >= 0, got {self.priority_exponent}")
        _require(self.min_priority > 0, f"min_priority must be > 0, got {self.min_priority}")


@dataclass(frozen=True)
class NormMethodSettings:
    """NormMethod, the episode-aware observation normaliser (paper section NormMethod; docs/method.rst, 'NormMethod')."""

    clip_obs: float = 10.0  # normalised observations are clipped to +-clip_obs (also the synthetic data's clip)
    min_episodes_for_exclusion: int = 10  # the low-return rule applies once the queue holds this many
    iqr_factor: float = 1.5  # Tukey's lower fence: exclude returns below Q1 - 1.5 * IQR
    epsilon: float = 1e-8

    def __post_init__(self) -> None:
        _require(self.clip_obs > 0 and math.isfinite(self.clip_obs), f"clip_obs must be finite and > 0, got {self.clip_obs}")
        _require(
            self.min_episodes_for_exclusion >= 1,
            f"min_episodes_for_exclusion must be >= 1, got {self.min_episodes_for_exclusion}",
        )
        _require(self.iqr_factor >= 0, f"iqr_factor must be >= 0, got {self.iqr_factor}")
        _require(self.epsilon > 0, f"epsilon must be > 0, got {self.epsilon}")


@dataclass(frozen=True)
class DomainSettings:
    """What differs between Gymnasium MuJoCo and DMControl (AnonMethod table, two columns)."""

    aux_coef: float
    norm_queue_size: int  # NormMethod episode history |Q|; EMA beta = 1 - 1/|Q|
    action_repeat: int
    default_budget: int  # env steps of a paper run


@dataclass(frozen=True)
class ProDVISettings:
    """Prior distillation (ProDVI table). Its observation clip is NormMethod's ``NORM.clip_obs`` (of the
    model's normaliser when there is one), not a second number: synthetic observations live in the
    space the normaliser produces."""

    n_synthetic: int = 7_000_000
    epochs: int = 5
    batch_size: int = 256
    learning_rate: float = 3e-4
    weight_decay: float = 1e-4
    shrink_alpha: float = 0.5  # theta_init = shrink_alpha * theta_pretrained + (1 - shrink_alpha) * theta_fresh


@dataclass(frozen=True)
class SandboxSettings:
    """Running an untrusted prior program (docs/method.rst, 'Executing a prior': isolation; ProDVI table: failure tolerance).

    The four isolation switches are on for every real use; a test turns one off to reach the
    OS-level limit behind it (documented seam, never a production setting).
    """

    sandbox_timeout_s: float = 60.0  # wall clock of one worker request (one chunk of rows)
    startup_timeout_s: float = 60.0  # a worker's interpreter start and numpy import (trusted, slow on a loaded machine)
    memory_mb: int = 2048  # RLIMIT_DATA of each worker
    max_open_files: int = 64  # RLIMIT_NOFILE of each worker
    stop_after_timeouts: int = 2  # a program that hangs this often in one batch is sent nothing more
    max_source_chars: int = 1_000_000  # the static gate refuses a longer program before parsing it
    max_failure_rate: float = 0.01  # a batch with more failed rows than this rejects the prior
    check_n: int = 10_000  # random transitions of `prodvi check` and of a repair round's check
    probe_size: int = 32  # rows of the first call that decides batched vs per-sample mode
    # a chunk (one worker request) fills this much shared memory per slot: Hopper reaches the row cap
    # below, Humanoid ~2.9k rows; large enough that a batched prior's per-call overhead vanishes
    chunk_bytes: int = 16 << 20
    max_chunk_rows: int = 65_536  # rows per chunk whatever the dims (a tiny env would get millions)
    min_sample_chunk_rows: int = 16  # smallest per-sample chunk: several chunks per worker balance the load
    # one protocol frame either way: the init message carries the program source (max_source_chars)
    # and an answer at most max_request_errors short messages; a worker sending more is broken or hostile
    max_message_bytes: int = 4 << 20
    max_request_errors: int = 5  # [row, message] pairs a worker reports per request (the rest are counted)
    max_kept_errors: int = 10  # worker error lines a batch's EvalResult keeps for the rejection report
    max_report_dims: int = 24  # per-dimension rows of the check report shown to the model (a prompt's length)
    static_gate: bool = True
    in_process_guards: bool = True
    privilege_drop: bool = True
    landlock: bool = True

    def __post_init__(self) -> None:
        _require(self.sandbox_timeout_s > 0, f"sandbox_timeout_s must be > 0, got {self.sandbox_timeout_s}")
        _require(self.startup_timeout_s > 0, f"startup_timeout_s must be > 0, got {self.startup_timeout_s}")
        _require(self.max_open_files >= 16, f"max_open_files must be >= 16, got {self.max_open_files}")
        _require(self.stop_after_timeouts >= 1, f"stop_after_timeouts must be >= 1, got {self.stop_after_timeouts}")
        _require(self.max_source_chars >= 1, f"max_source_chars must be >= 1, got {self.max_source_chars}")
        _require(self.memory_mb >= 64, f"memory_mb must be >= 64, got {self.memory_mb}")
        _require(0.0 <= self.max_failure_rate < 1.0, f"max_failure_rate must be in [0, 1), got {self.max_failure_rate}")
        _require(self.check_n >= 1 and self.probe_size >= 1, "check_n and probe_size must be >= 1")
        _require(
            self.chunk_bytes >= 1 and self.max_chunk_rows >= 1 and self.min_sample_chunk_rows >= 1,
            "chunk_bytes, max_chunk_rows and min_sample_chunk_rows must be >= 1",
        )
        _require(self.max_message_bytes >= 1 << 16, f"max_message_bytes must be >= 65536, got {self.max_message_bytes}")
        _require(
            self.max_request_errors >= 1 and self.max_kept_errors >= 1 and self.max_report_dims >= 1,
            "max_request_errors, max_kept_errors and max_report_dims must be >= 1",
        )


@dataclass(frozen=True)
class SyntheticDataSettings:
    """Memory of the synthetic transitions of a distillation (:mod:`sb3_prodvi.distill.synthetic`).

    Not recorded with a model: a distillation's settings are in its config (``DistillConfig.chunk_bytes``,
    ``max_ram_bytes`` default to these), and its result lives in the model's weights.
    """

    block_bytes: int = 64 << 20  # float64 inputs + outputs of one block sent through the sandbox
    max_block_rows: int = 262_144  # rows per block whatever the dims (a small env would get millions)
    max_ram_bytes: int = 512 << 20  # float32 targets kept in RAM between epochs; beyond it they are recomputed


@dataclass(frozen=True)
class LLMClientSettings:
    """The OpenAI-compatible client of `prodvi generate` and `generate_prior` (same from Python and the CLI)."""

    llm_timeout_s: float = 600.0  # one chat-completions request; a reasoning model may think for minutes
    max_retries: int = 4  # on timeouts, connection errors, 429 and 5xx
    backoff_s: float = 2.0  # first wait; doubles per retry
    max_backoff_s: float = 60.0
    temperature: float = 1.0
    api_key_env: str = "OPENAI_API_KEY"

    def __post_init__(self) -> None:
        _require(self.llm_timeout_s > 0, f"llm_timeout_s must be > 0, got {self.llm_timeout_s}")
        _require(self.max_retries >= 0, f"max_retries must be >= 0, got {self.max_retries}")
        _require(
            self.backoff_s >= 0 and self.max_backoff_s >= self.backoff_s,
            f"need 0 <= backoff_s <= max_backoff_s, got {self.backoff_s}, {self.max_backoff_s}",
        )


@dataclass(frozen=True)
class RunProtocolSettings:
    """The paper's evaluation protocol (docs/method.rst, 'Experiments') and the report's statistics."""

    eval_freq: int = 5_000  # env steps between evaluations
    eval_episodes: int = 10
    seeds: tuple[int, ...] = (42, 99, 123, 520, 668)
    bootstrap_reps: int = 2000  # stratified bootstrap resamples for the report's CIs
    confidence: float = 0.95  # the coverage of every CI the report and the studies give
    heartbeat_s: float = 30.0  # a training run touches its <run>.running this often (experiments/run/lock.py)
    stale_after_beats: int = 4  # --status takes a run as running until this many heartbeats are missed
    final_window: int = 10  # evaluations in the report's final-window mean (results/walker2d_250k/PLAN.md)


@dataclass(frozen=True)
class StudySettings:
    """Default sizes of the two studies (`prodvi study accuracy|probe`): CPU-sized, not the paper's."""

    accuracy_n: int = 100_000  # random-action transitions per env of the accuracy study
    probe_updates: int = 2000  # gradient updates per predictor (paper: 0.25M and 0.5M)
    probe_n_synthetic: int = 200_000  # synthetic transitions of the probe's distillation
    probe_replay_steps: int = 20_000  # env steps of the Deep-TD3 agent whose replay data the probe fits
    probe_bootstrap_reps: int = 10_000  # percentile bootstrap of the probe's per-seed differences
    probe_heldout_rows: int = 20_000  # held-out rows scored per predictor: enough for a stable MSE, cheap to score


@dataclass(frozen=True)
class StorageSettings:
    """Runs whose ``--out`` is a storage URL (:mod:`sb3_prodvi.experiments.run.storage`): retries and leases."""

    attempts: int = 5  # tries of one storage operation before the run stops (its last committed unit stands)
    backoff_s: float = 0.5  # the wait after the first failed try, doubled after each further one
    max_backoff_s: float = 20.0  # the longest wait between two tries
    lease_s: float = 120.0  # a run's lease.json expires this long after its last renewal
    renew_s: float = 30.0  # the worker renews its lease this often, on a timer (well inside lease_s)
    # a worker that finds a run's lease held watches it: a holder that renews it within this many renew_s is
    # live (the run is left to it); one that does not is dead (its node died), and its lease is taken over at expiry
    renew_grace: float = 1.5
    takeover_margin_s: float = 5.0  # the wait for a dead holder's lease ends this long after its expiry

    def __post_init__(self) -> None:
        # below one period a live holder would look dead; a watch past the expiry would outlast its lease
        _require(self.renew_grace >= 1.0, f"renew_grace must be >= 1, got {self.renew_grace}")
        _require(
            self.renew_s * self.renew_grace < self.lease_s,
            f"renew_s * renew_grace ({self.renew_s * self.renew_grace}) must be below lease_s ({self.lease_s})",
        )


@dataclass(frozen=True)
class SweepSettings:
    """``prodvi sweep`` on a Ray cluster."""

    max_retries: int = 3  # Ray reruns a run whose node died this often; it resumes from its last checkpoint
    connect_timeout_s: float = 10.0  # the TCP probe of a cluster address before Ray is asked to join it

    def __post_init__(self) -> None:
        _require(self.max_retries >= 0, f"max_retries must be >= 0, got {self.max_retries}")


@dataclass(frozen=True)
class RuntimeSettings:
    """Process settings that the ``prodvi`` command applies (importing the library changes nothing)."""

    # torch threads for `prodvi train` (`--threads`). Measured (benchmarks/RESULTS.md, bench_backbone
    # details 6, 8, 11) on the 2-core machine shared with other processes: 2 threads made the update
    # 5-27x slower in wall clock (every parallel region waits for the core another process holds;
    # the old update as much as the new), while pretraining on a momentarily idle machine ran 1.5x
    # faster in wall clock at 1.3x the CPU. 1 is the robust choice, and a sweep runs a process per core.
    torch_threads: int = 1
    # `prodvi train --hidden-dim` above this is refused at once (the paper's is 450); below it the
    # network's estimated bytes are checked against this machine's memory (experiments/run/validate.py)
    max_hidden_dim: int = 65536


NETWORK = NetworkSettings()
VALUE = ValueUpdateSettings()
OPTIM = OptimSettings()
TD3 = TD3Settings()
LAP = LAPSettings()
NORM = NormMethodSettings()
PRODVI = ProDVISettings()
SANDBOX = SandboxSettings()
SYNTHETIC = SyntheticDataSettings()
LLM = LLMClientSettings()
PROTOCOL = RunProtocolSettings()
STUDY = StudySettings()
RUNTIME = RuntimeSettings()
STORAGE = StorageSettings()
SWEEP = SweepSettings()
GYM = DomainSettings(aux_coef=10.0, norm_queue_size=200, action_repeat=1, default_budget=1_000_000)
DMC = DomainSettings(aux_coef=2.0, norm_queue_size=400, action_repeat=2, default_budget=500_000)


#: the settings whose values change what a run computes: recorded in each saved model
#: (``settings``, the values it runs with) and each run's ``config.json`` (these, at its start)
RECORDED_SETTINGS = ("NETWORK", "VALUE", "OPTIM", "TD3", "LAP", "NORM", "PRODVI", "GYM", "DMC")


def settings_record() -> dict[str, Any]:
    """Today's values of :data:`RECORDED_SETTINGS`, one flat entry per field (``"LAP.priority_exponent": 0.4``).

    A domain's ``default_budget`` is left out: a run's steps are in its own config.
    """
    record: dict[str, Any] = {}
    for name in RECORDED_SETTINGS:
        for field, value in asdict(globals()[name]).items():
            if field != "default_budget":
                record[f"{name}.{field}"] = value
    return record


def settings_changes(saved: dict[str, Any], now: dict[str, Any]) -> list[str]:
    """``"LAP.priority_exponent 0.4 -> 0.6"`` for each setting both records hold with different values."""
    return [f"{key} {saved[key]!r} -> {value!r}" for key, value in now.items() if key in saved and saved[key] != value]


def is_dmc_id(env_id: str | None) -> bool:
    """True for DeepMind Control Suite ids as registered by shimmy (``dm_control/dog-run-v0``)."""
    return bool(env_id) and str(env_id).startswith("dm_control/")


def domain_defaults(env_id: str | None) -> DomainSettings:
    """The Gym or DMControl settings for an environment id (Gym for anything not DMC)."""
    return DMC if is_dmc_id(env_id) else GYM


def refuse_renamed_keywords(owner: str, given: dict, moved: dict[str, str], unknown: str = "is not an argument") -> None:
    """Raise a one-line TypeError for the first keyword in ``given`` (a ``**kwargs`` catch-all).

    ``moved`` maps a keyword that a settings object or a new name replaced to the text that says
    where it went (``"is now 'priority_exponent'"``); any other keyword gets ``unknown``. A bare
    TypeError from Python would not say what the argument is called now.
    """
    for name in given:
        raise TypeError(f"{owner}: '{name}' {moved.get(name, unknown)}")
