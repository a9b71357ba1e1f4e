"""Prior store: round trip, hash check, DMC task -> domain, and the shipped Hopper prior."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sb3_prodvi.prior.store import (
    available_ks,
    folder_name,
    load_prior,
    next_k,
    save_prior,
    search_roots,
    shipped_root,
    user_root,
)

PROGRAM = "import numpy as np\n\ndef do_simulation(observation, action):\n    return np.asarray(observation)\n"


def _save(root, env_id="Hopper-v5", k=1, **kw):
    opts = dict(
        k=k,
        source=PROGRAM,
        description="class Hopper:\n    pass\n",
        analysis="Step 1: ...\n",
        obs_dim=11,
        act_dim=3,
        action_low=[-1, -1, -1],
        action_high=[1, 1, 1],
        model="test-model",
        sampling={"temperature": 0.7},
        provenance="unit test",
        root=root,
    )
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


# ----------------------------------------------------------------------------- seal (hand-written priors)

PENDULUM = (
    "import numpy as np\n\ndef do_simulation(observation, action):\n"
    "    return np.asarray(observation) + 0.0 * np.asarray(action)[..., :1]\n"
)


def _sandbox_check():
    """The check ``prodvi seal`` passes: the sandbox's (the store never reaches for it itself)."""
    from sb3_prodvi.sandbox import sandbox_check

    return sandbox_check


def test_seal_computes_dims_bounds_and_hash_from_the_env(tmp_path):
    from sb3_prodvi.prior.describe import describe_env
    from sb3_prodvi.prior.seal import seal_prior

    (tmp_path / "prior.py").write_text(PENDULUM)
    prior = seal_prior(tmp_path, "Pendulum-v1", check=_sandbox_check())
    assert (prior.env_id, prior.obs_dim, prior.act_dim, prior.k) == ("Pendulum-v1", 3, 1, 1)
    np.testing.assert_array_equal(prior.action_low, [-2.0])
    np.testing.assert_array_equal(prior.action_high, [2.0])
    assert prior.meta["model"] == "none (hand-written)" and "hand-written" in prior.meta["provenance"]
    assert prior.description == describe_env("Pendulum-v1") and "No analysis" in prior.analysis
    assert prior.meta["check"].startswith("passed") and "reseals" not in prior.meta
    assert load_prior(tmp_path).content_hash == prior.content_hash


def test_an_edited_prior_is_rechecked_and_resealed_with_its_history(tmp_path):
    from sb3_prodvi.prior.seal import seal_prior

    first = _save(tmp_path, env_id="Pendulum-v1", source=PENDULUM, obs_dim=3, act_dim=1, action_low=[-2], action_high=[2])
    (first.path / "prior.py").write_text(PENDULUM.replace("0.0 *", "0.5 *"))
    with pytest.raises(ValueError, match="content hash mismatch"):
        load_prior(first.path)
    again = seal_prior(
        first.path,
        check=_sandbox_check(),  # env from meta
        provenance="test-model's program, action term edited by hand",
    )
    assert again.meta["model"] == "test-model" and again.meta["created"] == first.meta["created"]
    assert again.meta["provenance"] == "test-model's program, action term edited by hand"
    assert [r["previous_content_hash"] for r in again.meta["reseals"]] == [first.content_hash]
    assert again.content_hash != first.content_hash and load_prior(again.path).source.count("0.5 *") == 1
    assert again.meta["sampling"] == {"temperature": 0.7} and again.transcript == first.transcript


def test_seal_refuses_a_failing_program_and_writes_nothing(tmp_path):
    from sb3_prodvi.prior.seal import SealRefused, seal_prior

    (tmp_path / "prior.py").write_text(PENDULUM)
    sealed = seal_prior(tmp_path, "Pendulum-v1", check=_sandbox_check())
    meta_before = (tmp_path / "meta.json").read_text()
    (tmp_path / "prior.py").write_text(PENDULUM.replace("return ", "return 1e400 * "))  # inf everywhere
    with pytest.raises(SealRefused, match=r"fails the sandbox check, not sealed: .*non-finite") as info:
        seal_prior(tmp_path, check=_sandbox_check())
    assert "verdict: REJECTED" in info.value.verdict.report
    assert (tmp_path / "meta.json").read_text() == meta_before and sealed.content_hash in meta_before
    with pytest.raises(ValueError, match="say which environment"):
        (tmp_path / "other").mkdir()
        (tmp_path / "other" / "prior.py").write_text(PENDULUM)
        seal_prior(tmp_path / "other", check=_sandbox_check())


def test_a_prior_folder_given_as_root_is_that_prior(tmp_path):
    prior = _save(tmp_path, k=2)
    assert load_prior("Hopper-v5", root=prior.path).path == prior.path  # whatever k
    with pytest.raises(ValueError, match="holds a prior for 'Hopper-v5', not for 'Walker2d-v5'"):
        load_prior("Walker2d-v5", root=prior.path)
