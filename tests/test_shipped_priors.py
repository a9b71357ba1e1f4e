"""Every prior shipped under priors/: hash, dimensions, honest metadata, sandbox check."""

from __future__ import annotations

from pathlib import Path

import pytest

from sb3_prodvi.prior.store import load_prior
from sb3_prodvi.sandbox import check_prior

PRIORS = Path(__file__).resolve().parents[1] / "priors"
FOLDERS = sorted(p.parent for p in PRIORS.glob("*/*/meta.json"))


def test_some_priors_are_shipped():
    assert FOLDERS, f"no prior folders under {PRIORS}"


@pytest.fixture(scope="module", params=FOLDERS, ids=lambda p: f"{p.parent.name}/{p.name}")
def prior(request):
    return load_prior(request.param)  # verifies the content hash


def _env_spaces(prior):
    """Observation and action spaces of the env a prior is for; a DMC domain prior is compared with
    that domain's run task (every task of a domain shares the dynamics and spaces)."""
    env_id, domain = prior.meta["env_id"], prior.meta.get("domain")
    if not env_id.startswith("dm_control/") and domain in ("dog", "humanoid"):
        env_id = f"dm_control/{domain}-run-v0"
    if env_id.startswith("dm_control/"):
        from sb3_prodvi.envs import make_env

        env = make_env(env_id, normalize=False)
    else:
        import gymnasium as gym

        env = gym.make(env_id)
    try:
        return env.observation_space, env.action_space
    finally:
        env.close()


def test_meta_matches_the_env(prior):
    obs_space, act_space = _env_spaces(prior)
    assert prior.meta["obs_dim"] == obs_space.shape[0]
    assert prior.meta["act_dim"] == act_space.shape[0]
    assert prior.meta["action_low"] == pytest.approx(act_space.low.tolist())
    assert prior.meta["action_high"] == pytest.approx(act_space.high.tolist())


def test_three_independent_priors_per_paper_domain():
    domains = ["Ant-v5", "HalfCheetah-v5", "Hopper-v5", "Humanoid-v5", "Walker2d-v5", "dog", "humanoid"]
    for domain in domains:
        sources = [load_prior(PRIORS / domain / str(k)).source for k in (1, 2, 3)]
        assert len(set(sources)) == 3, domain


def test_meta_is_honest(prior):
    """No invented model names; #1 says it was checked against the real model, #2/#3 that they are blind."""
    meta = prior.meta
    assert "no LLM was queried" in meta["model"] or "no API was queried" in meta["model"]
    assert meta.get("provenance")
    if meta["k"] == 1:
        assert meta["condition"].startswith("checked") and "compiled" in meta["provenance"]
    else:
        assert meta["condition"].startswith("blind") and "Written blind" in meta["provenance"]
        assert meta["sampling"]["repair_rounds"] == sum(r["stage"].startswith("repair") for r in prior.transcript)


def test_sandbox_check(prior):
    report = check_prior(prior, n=2000)
    assert report.ok, report.format()
    assert report.gate.ok and report.batched is True and report.n_failed == 0, report.format()


def test_blind_notes_say_which_priors_existed(prior):
    """#2/#3 notes do not claim their author read no other prior (the history cannot show it, and
    Walker2d #3 reuses its author's Hopper #3): they list the priors already in the repository."""
    meta = prior.meta
    if meta["k"] == 1:
        return
    assert "did not read the other shipped priors" not in meta["provenance"]
    assert "Other priors: when this program was first committed" in meta["provenance"]
    seen = meta["priors_in_repository"]
    shipped = {f"{p.parent.name}/{p.name}" for p in FOLDERS}
    me = f"{prior.path.parent.name}/{prior.path.name}"
    for entry in [seen["when_first_committed"], *seen.get("when_revised", [])]:
        assert len(entry["commit"]) == 40 and me not in entry["priors"]
        assert set(entry["priors"]) <= shipped
        assert {
            f"{d}/1" for d in ("Ant-v5", "HalfCheetah-v5", "Hopper-v5", "Humanoid-v5", "Walker2d-v5", "dog", "humanoid")
        } <= set(entry["priors"])  # the checked #1s came a day earlier
