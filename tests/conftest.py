"""Shared fixtures. Tests use tiny networks and budgets; one torch thread keeps 2-core CI fast."""

from __future__ import annotations

import os
from pathlib import Path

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


# pytest-xdist (``-n logical --dist loadgroup`` in pyproject's addopts) runs a file's tests in one worker, so its
# module fixtures are built once. Every file whose tests start Ray runs in one worker too, one after another:
# Ray instances started side by side pick ports that can fall into each other's ranges. They come first, the
# longest unit of work; the rest fills the other workers.
RAY_FILES = frozenset(
    {"test_cluster.py", "test_cluster_yaml.py", "test_sweep_drivers.py", "test_sweep_ray.py", "test_storage_runs.py"}
)


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        item.add_marker(pytest.mark.xdist_group("ray" if item.path.name in RAY_FILES else item.path.name))
    items.sort(key=lambda item: item.path.name not in RAY_FILES)  # stable: each file keeps its order


@pytest.fixture(autouse=True)
def _ray_only_in_ray_files(request):
    """A test outside ``RAY_FILES`` that starts Ray fails, saying so (it would run beside the Ray worker)."""
    if request.node.path.name in RAY_FILES:
        yield
        return
    import shutil
    import tempfile

    # short (/tmp where there is one): the Ray session's socket paths would live under it
    tmp = tempfile.mkdtemp(prefix="ray-", dir="/tmp" if os.path.isdir("/tmp") else None)
    old = os.environ.get("RAY_TMPDIR")
    os.environ["RAY_TMPDIR"] = tmp  # a Ray started by this test, in-process or in a child, makes its session here
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("RAY_TMPDIR", None)
        else:
            os.environ["RAY_TMPDIR"] = old
        started = any(Path(tmp, "ray").glob("session_*"))
        shutil.rmtree(tmp, ignore_errors=True)
    if started:
        pytest.fail(f"{request.node.path.name} starts Ray: add it to RAY_FILES in tests/conftest.py", pytrace=False)
