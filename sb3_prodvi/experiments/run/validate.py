"""Every setting of a run checked before anything starts: one clear line per bad input.

:func:`validate_config` is the one check of a :class:`~sb3_prodvi.experiments.run.train.TrainConfig`,
shared by ``prodvi train`` (:func:`sb3_prodvi.experiments.run.train.run_training`) and ``prodvi sweep``
(:func:`sb3_prodvi.experiments.sweep.driver.plan`, before Ray starts or ``sweep.json`` is written).
Messages name the command-line flag, which ``train`` and ``sweep`` share. Import-light: no torch
until a CUDA / MPS device is checked.
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any

from sb3_prodvi.hyperparams import RUNTIME
from sb3_prodvi.registry import algorithm, algorithm_names

__all__ = ["ALGOS", "MAX_SEED", "check_out_path", "device_problem", "network_bytes", "parse_seeds", "validate_config"]

#: seeds go to numpy's legacy ``np.random.seed`` (SB3's ``set_random_seed``), which takes [0, 2**32).
#: A fact of numpy, not a setting: it stays here (the hard cap on ``--hidden-dim`` is
#: ``RUNTIME.max_hidden_dim`` in hyperparams.py)
MAX_SEED = 2**32 - 1
#: the ``--algo`` names of ``prodvi train`` / the sweep's runs, from the registry
ALGOS = algorithm_names()
# parameters of the four agents' networks (with targets) per hidden_dim**2, measured: ProDVI-TD3 16.1,
# ProDVI-SAC 15.1, Deep-TD3 14.1, Deep-SAC 13.1; x4 bytes x2.5 for the gradients and Adam's two moments
_PARAMS_PER_H2, _BYTES_PER_PARAM = 16, 4 * 2.5


def network_bytes(hidden_dim: int) -> int:
    """About how many bytes the networks of a run with this width take (weights, targets, Adam)."""
    return int(_PARAMS_PER_H2 * hidden_dim**2 * _BYTES_PER_PARAM)


def _machine_memory() -> int | None:
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return None  # not POSIX: the hard cap only


def device_problem(device: str, here: bool = True) -> str | None:
    """Why ``device`` (``auto``, ``cpu``, ``cuda[:N]``, ``mps``) cannot be used, or None;
    ``here``: also whether this machine has it (not for a cluster's workers)."""
    if not isinstance(device, str) or not re.fullmatch(r"auto|cpu|cuda(:\d+)?|mps", device):
        return f"expected auto, cpu, cuda, cuda:N or mps, got {device!r}"
    if not here:
        return None
    if device.startswith("cuda"):
        import torch

        if not torch.cuda.is_available():
            return f"{device}: CUDA is not available on this machine"
        if int(device.partition(":")[2] or 0) >= torch.cuda.device_count():
            return f"{device}: only {torch.cuda.device_count()} CUDA device(s)"
    elif device == "mps":
        import torch

        if not torch.backends.mps.is_available():
            return "mps is not available on this machine"
    return None


def check_out_path(out: str | Path, flag: str = "--out", what: str = "folder") -> None:
    """Refuse an output folder that is a file, or lies under a file (``FILE/run``), or whose
    nearest existing folder cannot be written: nothing is created. A storage URL is probed where it
    is opened (:func:`sb3_prodvi.experiments.run.storage.open_store`)."""
    from sb3_prodvi.experiments.run.storage import is_url

    if is_url(out):
        return
    path = Path(out)
    if path.exists() and not path.is_dir():
        raise ValueError(f"{flag} {out} is a file, not a {what}")
    for parent in path.parents:  # as the user wrote it; a relative path ends at "."
        if parent.exists():
            if not parent.is_dir():
                raise ValueError(f"{flag} {out}: {parent} is a file, not a folder")
            if not path.exists() and not os.access(parent, os.W_OK | os.X_OK):
                raise ValueError(f"{flag} {out}: cannot create it, {parent} is not writable")
            return


def parse_seeds(text: str, flag: str = "--seeds") -> list[int]:
    """``"42,99,123"`` -> ``[42, 99, 123]``; each an integer in [0, :data:`MAX_SEED`], none twice."""
    seeds = []
    for part in (p.strip() for p in str(text).split(",")):
        if not part:
            continue
        try:
            seeds.append(int(part))
        except ValueError:
            raise ValueError(f"{flag} {text}: {part!r} is not an integer seed (comma-separated, e.g. 42,99,123)") from None
        if not 0 <= seeds[-1] <= MAX_SEED:
            raise ValueError(f"{flag} {text}: seed {seeds[-1]} is outside [0, {MAX_SEED}]")
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"{flag} {text}: a seed appears twice")
    return seeds


def _int_in(value: Any, flag: str, low: int, high: int | None = None, optional: bool = True) -> None:
    if value is None and optional:
        return
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"{flag} {value!r}: expected an integer")
    if value < low or (high is not None and value > high):
        bound = f">= {low}" if high is None else f"in [{low}, {high}]"
        raise ValueError(f"{flag} {value}: must be {bound}")


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def validate_config(cfg: Any, check_device: bool = True, check_env: bool = True) -> None:
    """Refuse a :class:`~sb3_prodvi.experiments.run.train.TrainConfig` that cannot run, with one line naming the flag.

    Checked: algorithm, env id (registered, nothing built), steps, seed, learning starts, width
    (``RUNTIME.max_hidden_dim``, and :func:`network_bytes` against this machine's memory on a CPU),
    evaluation frequency and episodes, device (and, with ``check_device``, that this machine has it),
    prior settings (``shrink_alpha`` in [0, 1], the shrink-and-perturb coefficient of docs/method.rst, 'Distillation'), the
    sandbox's wall clock and ``out``.
    """
    if cfg.algo not in ALGOS:
        raise ValueError(f"--algo {cfg.algo!r}: choose one of {', '.join(ALGOS)}")
    if check_env:
        from sb3_prodvi.envs import check_env_id

        check_env_id(cfg.env_id)
    _int_in(cfg.steps, "--steps", 1, optional=False)
    _int_in(cfg.seed, "--seed", 0, MAX_SEED, optional=False)
    _int_in(cfg.learning_starts, "--learning-starts", 0)
    _int_in(cfg.hidden_dim, "--hidden-dim", 1, RUNTIME.max_hidden_dim)
    _int_in(cfg.eval_freq, "--eval-freq", 1, optional=False)
    _int_in(cfg.eval_episodes, "--eval-episodes", 1, optional=False)
    _int_in(cfg.prior_k, "--prior", 1)
    _int_in(cfg.n_synthetic, "--synthetic", 1)
    if cfg.shrink_alpha is not None and (not _is_number(cfg.shrink_alpha) or not 0.0 <= cfg.shrink_alpha <= 1.0):
        raise ValueError(f"--shrink-alpha {cfg.shrink_alpha}: the shrink-and-perturb coefficient must be in [0, 1]")
    if not _is_number(cfg.sandbox_timeout_s) or not cfg.sandbox_timeout_s > 0:
        raise ValueError(f"--sandbox-timeout {cfg.sandbox_timeout_s}: seconds per sandbox request, must be > 0")
    if not cfg.aux and not algorithm(cfg.algo).is_prodvi:
        raise ValueError("--no-aux applies to prodvi_td3 / prodvi_sac only")
    problem = device_problem(cfg.device, here=check_device)
    if problem:
        raise ValueError(f"--device {problem}")
    if cfg.hidden_dim is not None:
        need, have = network_bytes(cfg.hidden_dim), _machine_memory()
        on_cpu = cfg.device == "cpu" or (cfg.device == "auto" and not _cuda_available())
        if on_cpu and have is not None and need > have:
            raise ValueError(
                f"--hidden-dim {cfg.hidden_dim}: the networks need about {need / 2**30:.0f} GiB, "
                f"more than this machine's {have / 2**30:.0f} GiB of memory"
            )
    if cfg.out is not None:
        check_out_path(cfg.out)


def _cuda_available() -> bool:
    import torch

    return bool(torch.cuda.is_available())
