"""On-disk cache of pretrained encoder+decoder weights (docs/method.rst, 'Distillation', Reuse), used by
:mod:`~sb3_prodvi.distill.training`.

Entries are keyed by the sha256 of what determines the pretrained weights, taken from what
actually runs (:func:`pretraining_fields`): the program text given to the sandbox, the
description, the dims, the action bounds sampled and those the encoder is fed, the network
shapes, the :class:`~sb3_prodvi.distill.config.DistillConfig` and the torch, numpy and package
versions — not the hash a prior's ``meta.json`` claims. Nothing that leaves the weights as they
are is in the key: not the shrink coefficient (applied after the cache), not the sandbox's
settings (its wall clock, memory, failure limit or worker count change whether a prior runs, not
what it computes). Writes are atomic
(temporary file + rename); an unreadable or mismatching entry is ignored and rebuilt.
"""

from __future__ import annotations

import contextlib
import copy
import hashlib
import json
import os
import tempfile
import warnings
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from torch import nn

from sb3_prodvi.distill.config import DistillConfig
from sb3_prodvi.distill.synthetic import block_rows_for

CACHE_FORMAT = 2
# the cap on rows per synthetic block that every format-2 entry was made under (SYNTHETIC.max_block_rows then)
_FORMAT2_MAX_BLOCK_ROWS = 262_144

__all__ = ["CACHE_FORMAT", "cache_key", "default_cache_dir", "load_cached", "pretraining_fields", "save_cached"]


def default_cache_dir() -> Path:
    """``$PRODVI_CACHE`` if set, else ``~/.cache/sb3_prodvi/pretrained``."""
    env = os.environ.get("PRODVI_CACHE")
    return Path(env).expanduser() if env else Path.home() / ".cache" / "sb3_prodvi" / "pretrained"


def cache_key(fields: dict[str, Any]) -> str:
    """sha256 hex digest of the json of ``fields`` (sorted keys): the cache file's name."""
    return hashlib.sha256(json.dumps(fields, sort_keys=True).encode("utf-8")).hexdigest()


def _sha256(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _floats(x) -> list[float]:
    return [float(v) for v in np.asarray(x, np.float64).ravel()]


def pretraining_fields(
    source: str,
    description: str,
    obs_dim: int,
    act_dim: int,
    hidden_dim: int,
    z_dim: int,
    config: DistillConfig,
    sample_bounds: tuple,
    encoder_bounds: tuple,
) -> dict[str, Any]:
    """The json-able fields a pretraining result is keyed by (see the module docstring).

    ``source`` is the program text the sandbox runs, ``sample_bounds`` the ``(low, high)`` the
    synthetic actions are drawn from, ``encoder_bounds`` those mapped to the encoder's [-1, 1].
    """
    from sb3_prodvi import __version__

    fields = {
        "format": CACHE_FORMAT,
        "program_sha256": _sha256(source),
        "description_sha256": _sha256(description),
        "obs_dim": int(obs_dim),
        "act_dim": int(act_dim),
        "hidden_dim": int(hidden_dim),
        "z_dim": int(z_dim),
        "sample_action_low": _floats(sample_bounds[0]),
        "sample_action_high": _floats(sample_bounds[1]),
        "encoder_action_low": _floats(encoder_bounds[0]),
        "encoder_action_high": _floats(encoder_bounds[1]),
        # "sandbox": format-2 keys held the sandbox's keyword arguments, empty unless the caller
        # gave some; kept empty so that the keys of the default settings (and their entries) stay
        "config": asdict(config.with_clip()),
        "sandbox": {},
        "torch": str(th.__version__),
        "numpy": str(np.__version__),
        "version": str(__version__),
    }
    # a seed gives its rows block by block, so the rows per block decide the synthetic dataset: keyed when they
    # differ from what the format-2 entries were made with (their keys stay as they were)
    rows = block_rows_for(obs_dim, act_dim, config.chunk_bytes)
    if rows != max(1, min(_FORMAT2_MAX_BLOCK_ROWS, int(config.chunk_bytes) // ((2 * int(obs_dim) + int(act_dim)) * 8))):
        fields["block_rows"] = rows
    return fields


def load_cached(path: Path, fields: dict[str, Any], encoder: nn.Module, decoder: nn.Module) -> dict | None:
    """Load a cache entry into ``encoder``/``decoder``; None (and a warning) if unusable."""
    if not path.is_file():
        return None
    try:
        entry = th.load(path, map_location="cpu", weights_only=True)
        if entry.get("format") != CACHE_FORMAT or entry.get("fields") != fields:
            raise ValueError("written for other settings")
        enc, dec = copy.deepcopy(encoder), copy.deepcopy(decoder)  # only commit if both load
        enc.load_state_dict(entry["encoder"])
        dec.load_state_dict(entry["decoder"])
    except Exception as exc:  # corrupt, truncated, foreign: rebuild it
        warnings.warn(
            f"ignoring unusable pretraining cache file {path} ({type(exc).__name__}: {exc}); rebuilding it", stacklevel=3
        )
        return None
    encoder.load_state_dict(enc.state_dict())
    decoder.load_state_dict(dec.state_dict())
    return entry["report"]


def save_cached(path: Path, fields: dict[str, Any], encoder: nn.Module, decoder: nn.Module, report: dict[str, Any]) -> bool:
    """Atomic write (temporary file in the same folder + rename); False if not writable."""

    def cpu(module: nn.Module) -> dict[str, th.Tensor]:
        return {k: v.detach().cpu().clone() for k, v in module.state_dict().items()}

    entry = {"format": CACHE_FORMAT, "fields": fields, "encoder": cpu(encoder), "decoder": cpu(decoder), "report": report}
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=".tmp", dir=path.parent)
        try:
            with os.fdopen(fd, "wb") as fh:
                th.save(entry, fh)
            os.replace(tmp, path)
        except BaseException:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            raise
    except OSError as exc:
        warnings.warn(f"could not write the pretraining cache {path}: {exc}", stacklevel=3)
        return False
    return True
