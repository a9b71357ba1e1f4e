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


# the storage tests' (tests/test_storage*.py): retries of milliseconds, a moto S3 server per module, a fresh bucket
@pytest.fixture
def quick_retries(monkeypatch):
    from dataclasses import replace

    from sb3_prodvi.hyperparams import STORAGE

    quick = replace(STORAGE, attempts=3, backoff_s=0.01, max_backoff_s=0.02)
    monkeypatch.setattr("sb3_prodvi.experiments.run.store.STORAGE", quick)  # the retries are the store's


@pytest.fixture(scope="module")
def s3():
    pytest.importorskip("s3fs")
    from tests._storage_utils import moto_server

    with moto_server() as (server, endpoint):
        yield server, endpoint


@pytest.fixture
def bucket(s3, monkeypatch):
    from tests._storage_utils import new_bucket, s3_env

    s3_env(monkeypatch, s3[1])
    return new_bucket()
