"""sb3-prodvi: Programmatic Dynamics Priors for Value Network Initialization on Stable-Baselines3.

Public names are imported lazily, so that ``sb3_prodvi.prior`` (describing, generating and
checking a prior) works without importing torch or the RL stack.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

_PUBLIC = {
    "ProDVITD3": "sb3_prodvi.td3",
    "ProDVISAC": "sb3_prodvi.sac",
    "DeepTD3": "sb3_prodvi.deep",
    "DeepSAC": "sb3_prodvi.deep",
    "make_env": "sb3_prodvi.envs",
    "NormMethodVecEnv": "sb3_prodvi.common.normalize",
    "LAPReplayBuffer": "sb3_prodvi.common.buffers",
    "load_prior": "sb3_prodvi.prior.store",
    "pretrain_from_prior": "sb3_prodvi.distill",
    "normalized_score": "sb3_prodvi.scores",
}

__all__ = [*_PUBLIC, "__version__"]


def __getattr__(name: str):
    if name in _PUBLIC:
        return getattr(importlib.import_module(_PUBLIC[name]), name)
    raise AttributeError(f"module 'sb3_prodvi' has no attribute {name!r}")
