"""Every prior shipped under priors/: hash, dimensions, honest metadata, sandbox check."""

from __future__ import annotations

from pathlib import Path

import pytest

from sb3_prodvi.prior.sandbox import check_prior
from sb3_prodvi.prior.store import load_prior

PRIORS = Path(__file__).resolve().parents[1] / "priors"
FOLDERS = sorted(p.parent for p in PRIORS.glob("*/*/meta.json"))


def test_some_priors_are_shipped():
    assert FOLDERS, f"no prior folders under {PRIORS}"


@pytest.fixture(scope="module", params=FOLDERS, ids=lambda p: f"{p.parent.name}/{p.name}")
def prior(request):
    return load_prior(request.param)  # verifies the content hash


def test_meta_matches_the_env(prior):
    env_id = prior.meta["env_id"]
    if env_id.startswith("dm_control/") or prior.meta.get("domain", env_id) != env_id:
        pytest.skip("DMC domain prior: no single gymnasium env to compare with")
    gym = pytest.importorskip("gymnasium")
    env = gym.make(env_id)
    try:
        assert prior.meta["obs_dim"] == env.observation_space.shape[0]
        assert prior.meta["act_dim"] == env.action_space.shape[0]
        assert prior.meta["action_low"] == pytest.approx(env.action_space.low.tolist())
        assert prior.meta["action_high"] == pytest.approx(env.action_space.high.tolist())
    finally:
        env.close()


def test_meta_is_honest(prior):
    assert "no LLM was queried" in prior.meta["model"]
    assert prior.meta.get("provenance")


def test_sandbox_check(prior):
    report = check_prior(prior, n=2000)
    assert report.ok, report.format()
    assert report.gate.ok and report.batched is True and report.n_failed == 0, report.format()
