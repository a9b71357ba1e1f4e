"""Shared fixtures. Tests use tiny networks and budgets; one torch thread keeps 2-core CI fast."""

from __future__ import annotations

import os

import pytest

os.environ.setdefault("MUJOCO_GL", "disable")


@pytest.fixture(autouse=True, scope="session")
def _one_torch_thread():
    try:
        import torch
    except ImportError:  # prior/ tests run without torch
        yield
        return
    torch.set_num_threads(1)
    yield


@pytest.fixture(scope="session")
def protections() -> dict:
    """The sandbox's isolation measures active on this machine (from a harmless program)."""
    from sb3_prodvi.sandbox import PriorSandbox

    with PriorSandbox("def do_simulation(o, a):\n    return o\n", 11, 3) as sb:
        return dict(sb.protections)


TINY = dict(hidden_dim=32, z_dim=32)  # copy before use: SB3 adds keys to policy_kwargs
