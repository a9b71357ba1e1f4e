"""Prior store: round trip, hash check, DMC task -> domain, and the shipped Hopper prior."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sb3_prodvi.prior.store import (available_ks, folder_name, load_prior, next_k, save_prior, search_roots,
                                    shipped_root, user_root)

PROGRAM = "import numpy as np\n\ndef do_simulation(observation, action):\n    return np.asarray(observation)\n"


def _save(root, env_id="Hopper-v5", k=1, **kw):
    opts = dict(k=k, source=PROGRAM, description="class Hopper:\n    pass\n", analysis="Step 1: ...\n",
                obs_dim=11, act_dim=3, action_low=[-1, -1, -1], action_high=[1, 1, 1], model="test-model",
                sampling={"temperature": 0.7}, provenance="unit test", root=root)
    opts.update(kw)
    return save_prior(env_id, **opts)


def test_round_trip(tmp_path):
    saved = _save(tmp_path, transcript=[{"stage": "analysis", "response": "r"}])
    loaded = load_prior("Hopper-v5", k=1, root=tmp_path)
    assert loaded.source == PROGRAM and loaded.analysis == "Step 1: ...\n"
    assert (loaded.obs_dim, loaded.act_dim, loaded.k) == (11, 3, 1)
    np.testing.assert_array_equal(loaded.action_low, [-1, -1, -1])
    assert loaded.content_hash == saved.content_hash and loaded.transcript == [{"stage": "analysis", "response": "r"}]
    assert loaded.meta["sampling"] == {"temperature": 0.7} and loaded.meta["model"] == "test-model"
    for path in (loaded.path, loaded.path / "prior.py"):  # by folder or by program path
        assert load_prior(path).content_hash == saved.content_hash
    assert next_k("Hopper-v5", tmp_path) == 2
    with pytest.raises(ValueError, match="already holds a prior"):
        _save(tmp_path)


def test_hash_mismatch_is_an_error(tmp_path):
    prior = _save(tmp_path)
    (prior.path / "prior.py").write_text(PROGRAM + "# edited\n")
    with pytest.raises(ValueError, match="content hash mismatch"):
        load_prior(prior.path)


def test_miss_lists_available_ks(tmp_path):
    _save(tmp_path, k=1)
    _save(tmp_path, k=3)
    assert available_ks("Hopper-v5", tmp_path) == [1, 3]
    with pytest.raises(FileNotFoundError, match="available: 1, 3"):
        load_prior("Hopper-v5", k=2, root=tmp_path)
    with pytest.raises(FileNotFoundError, match="no priors for 'Walker2d-v5'"):
        load_prior("Walker2d-v5", root=tmp_path)


def test_dmc_task_maps_to_domain(tmp_path, monkeypatch):
    assert folder_name("dm_control/dog-run-v0") == "dog" and folder_name("humanoid") == "humanoid"
    _save(tmp_path, env_id="dm_control/dog-run-v0", obs_dim=223, act_dim=2, action_low=[-1, -1], action_high=[1, 1])
    assert (tmp_path / "dog" / "1" / "meta.json").is_file()
    monkeypatch.setenv("PRODVI_PRIORS", str(tmp_path))  # the env var is the default root
    assert load_prior("dm_control/dog-trot-v0").meta["domain"] == "dog"
    assert load_prior("dog").obs_dim == 223


def test_shipped_hopper_prior_is_batch_capable_and_finite(tmp_path, monkeypatch):
    monkeypatch.setenv("PRODVI_PRIORS", str(tmp_path))  # an empty user root: the shipped prior answers
    prior = load_prior("Hopper-v5", k=1)
    assert prior.path == shipped_root() / "Hopper-v5" / "1"
    assert (prior.obs_dim, prior.act_dim) == (11, 3)
    meta = json.loads((prior.path / "meta.json").read_text())
    assert "no LLM was queried" in meta["model"] and "no LLM was queried" in meta["provenance"]
    assert [r["stage"] for r in prior.transcript] == ["analysis", "code"]
    namespace: dict = {}
    exec(compile(prior.source, str(prior.path / "prior.py"), "exec"), namespace)  # our own shipped file
    do_simulation = namespace["do_simulation"]
    rng = np.random.default_rng(0)
    obs = np.clip(rng.standard_normal((4096, 11)), -10, 10)
    act = rng.uniform(prior.action_low, prior.action_high, (4096, 3))
    batch = do_simulation(obs, act)
    assert batch.shape == (4096, 11) and np.isfinite(batch).all()
    single = np.stack([do_simulation(obs[i], act[i]) for i in range(256)])
    np.testing.assert_allclose(single, batch[:256], rtol=1e-12, atol=1e-12)
    extreme = do_simulation(np.clip(10 * rng.standard_normal((4096, 11)), -10, 10), np.sign(act))
    assert np.isfinite(extreme).all() and np.abs(extreme[:, 5:]).max() <= 10.0


def test_user_root_location(tmp_path, monkeypatch):
    monkeypatch.delenv("PRODVI_PRIORS", raising=False)
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "xdg"))
    assert user_root() == tmp_path / "xdg" / "sb3-prodvi" / "priors"
    monkeypatch.setenv("XDG_DATA_HOME", "relative/ignored")  # the XDG spec: only absolute paths count
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert user_root() == tmp_path / "home" / ".local" / "share" / "sb3-prodvi" / "priors"
    monkeypatch.setenv("PRODVI_PRIORS", str(tmp_path / "mine"))
    assert user_root() == tmp_path / "mine" and search_roots() == [tmp_path / "mine", shipped_root()]
    assert search_roots(tmp_path / "only") == [tmp_path / "only"]


def test_user_priors_come_first_and_never_shadow_shipped_ones(tmp_path, monkeypatch):
    monkeypatch.setenv("PRODVI_PRIORS", str(tmp_path))
    shipped = available_ks("Hopper-v5", shipped_root())
    assert shipped and (shipped_root() / "Hopper-v5" / "1" / "meta.json").is_file()
    new = max(shipped) + 1
    assert next_k("Hopper-v5") == new and next_k("Hopper-v5", tmp_path) == new  # shipped numbers count as used
    assert next_k("Hopper-v5", tmp_path / "elsewhere") == 1  # an explicit other root: its own numbers
    mine = _save(None, k=next_k("Hopper-v5"))  # root=None writes to the user root
    assert mine.path == tmp_path / "Hopper-v5" / str(new)
    assert load_prior("Hopper-v5", k=new).path == mine.path
    assert load_prior("Hopper-v5", k=1).path == shipped_root() / "Hopper-v5" / "1"
    assert available_ks("Hopper-v5") == [*shipped, new] and available_ks("Hopper-v5", tmp_path) == [new]
    _save(None, k=1)  # a user prior given the number of a shipped one on purpose is found first
    assert load_prior("Hopper-v5", k=1).path == tmp_path / "Hopper-v5" / "1"
    with pytest.raises(FileNotFoundError, match=f"available: {', '.join(map(str, [*shipped, new]))}"):
        load_prior("Hopper-v5", k=new + 5)
    with pytest.raises(FileNotFoundError, match="no priors for 'Hopper-v5'"):
        load_prior("Hopper-v5", root=tmp_path / "elsewhere")  # an explicit root is the only one searched
