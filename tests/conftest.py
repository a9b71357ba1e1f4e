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
pytest_plugins = ["pytester"]  # tests/test_conftest_groups.py runs this file's hooks in a pytest of its own
RAY_FILES = frozenset({"test_cluster.py", "test_sweep_drivers.py", "test_sweep_ray.py", "test_storage_runs.py"})
RAY_STARTED = "starts Ray: add it to RAY_FILES in tests/conftest.py"
_RAY_TMPDIR = pytest.StashKey[str]()  # this process's Ray temp dir
_SESSIONS = pytest.StashKey[set[str]]()  # the Ray sessions there were before a test


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        item.add_marker(pytest.mark.xdist_group("ray" if item.path.name in RAY_FILES else item.path.name))
    items.sort(key=lambda item: item.path.name not in RAY_FILES)  # stable: each file keeps its order


def pytest_configure(config: pytest.Config) -> None:
    """Each pytest process (each xdist worker) gets a Ray temp dir of its own, before any test module is imported:
    a local Ray a test starts, in-process or in a child, makes its session there (not in another Ray's /tmp/ray)."""
    import tempfile

    # short (/tmp where there is one): the sessions' socket paths live under it
    config.stash[_RAY_TMPDIR] = tempfile.mkdtemp(prefix="ray-", dir="/tmp" if os.path.isdir("/tmp") else None)
    os.environ["RAY_TMPDIR"] = config.stash[_RAY_TMPDIR]


def pytest_unconfigure(config: pytest.Config) -> None:
    import shutil

    if _RAY_TMPDIR in config.stash:
        shutil.rmtree(config.stash[_RAY_TMPDIR], ignore_errors=True)


def _ray_sessions(item: pytest.Item) -> set[str]:
    return {p.name for p in Path(item.config.stash[_RAY_TMPDIR], "ray").glob("session_*")}


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item: pytest.Item) -> None:
    item.stash[_SESSIONS] = _ray_sessions(item)  # before any fixture of the test (a module's included) is set up


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo):
    """A test outside ``RAY_FILES`` during whose setup, call or teardown a Ray session appeared fails, saying so."""
    outcome = yield
    report = outcome.get_result()
    if call.when != "teardown" or item.path.name in RAY_FILES or _SESSIONS not in item.stash:
        return
    if _ray_sessions(item) - item.stash[_SESSIONS] and not report.failed:
        report.outcome = "failed"
        report.longrepr = f"{item.path.name} {RAY_STARTED}"
