"""Shared by the sandbox tests: small programs, a runner with chosen settings, and the isolation
measures active on this machine."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sb3_prodvi.hyperparams import SANDBOX
from sb3_prodvi.sandbox import PriorRejected, PriorSandbox

OBS, ACT = 11, 3
UNGUARDED = dict(static_gate=False, in_process_guards=False)


def sandbox_settings(**changes):
    """The shipped sandbox settings with ``changes`` (10 s wall clock unless given)."""
    changes.setdefault("sandbox_timeout_s", 10.0)
    return dataclasses.replace(SANDBOX, **changes)


VECTORISED = """
import numpy as np
import math

def do_simulation(observation, action):
    o = np.asarray(observation, dtype=np.float64)
    a = np.asarray(action, dtype=np.float64)
    nxt = o.copy()
    nxt[..., 0] += 0.008 * o[..., 5]
    nxt[..., 5:8] += 0.008 * np.tanh(a) * math.pi
    return nxt
"""

PER_SAMPLE = """
import math

def do_simulation(observation, action):
    x = float(observation[0]) + 0.01 * math.sin(float(action[0]))
    return [x] + [float(v) * 0.5 for v in observation[1:]]
"""


def per_sample_reference(obs, act):
    out = obs * 0.5
    out[:, 0] = obs[:, 0] + 0.01 * np.sin(act[:, 0])
    return out


def run(source, n=64, n_workers=None, **changes):
    """Open a sandbox with the settings ``changes``, evaluate n random rows without the
    failure-rate check."""
    with PriorSandbox(source, OBS, ACT, settings=sandbox_settings(**changes), n_workers=n_workers) as sb:
        obs, act = sb.random_inputs(n, seed=1)
        return sb, sb.evaluate(obs, act, check=False)


def fs_protected(p: dict) -> bool:
    return bool(p["uid_dropped"] or p["landlock_filesystem"])


def rejected(source, **kwargs) -> PriorRejected:
    with pytest.raises(PriorRejected) as info:
        run(source, **kwargs)
    return info.value
