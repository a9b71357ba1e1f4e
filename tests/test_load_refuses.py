"""``load()`` refuses a file it cannot train, saying what the file holds (issue 17, item 3)."""

from __future__ import annotations

import warnings

import pytest
from stable_baselines3 import SAC, TD3

from sb3_prodvi import DeepSAC, DeepTD3, ProDVISAC, ProDVITD3

TINY = {"prodvi": {"hidden_dim": 16, "z_dim": 16}, "deep": {"hidden_dim": 16}, "sb3": {"net_arch": [16]}}


@pytest.fixture(scope="module")
def saved(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    """One tiny saved model of each kind, untrained (what the file holds is all that matters)."""
    root = tmp_path_factory.mktemp("zips")
    makers = {
        "TD3": (TD3, "sb3"),
        "SAC": (SAC, "sb3"),
        "ProDVITD3": (ProDVITD3, "prodvi"),
        "ProDVISAC": (ProDVISAC, "prodvi"),
        "DeepTD3": (DeepTD3, "deep"),
        "DeepSAC": (DeepSAC, "deep"),
    }
    paths = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for name, (cls, kind) in makers.items():
            paths[name] = str(root / f"{name}.zip")
            cls("MlpPolicy", "Pendulum-v1", policy_kwargs=TINY[kind], seed=0).save(paths[name])
    return paths


OURS = {"ProDVITD3": ProDVITD3, "ProDVISAC": ProDVISAC, "DeepTD3": DeepTD3, "DeepSAC": DeepSAC}
PACKAGE = {"TD3": "stable_baselines3", "SAC": "stable_baselines3"}
POLICY = {
    "TD3": "TD3Policy",
    "SAC": "SACPolicy",
    "ProDVITD3": "ProDVITD3Policy",
    "ProDVISAC": "ProDVISACPolicy",
    "DeepTD3": "DeepTD3Policy",
    "DeepSAC": "DeepSACPolicy",
}


@pytest.mark.parametrize("loader", sorted(OURS))
@pytest.mark.parametrize("held", ["TD3", "SAC", "ProDVITD3", "ProDVISAC", "DeepTD3", "DeepSAC"])
def test_load_refuses_another_algorithms_file(saved: dict[str, str], loader: str, held: str) -> None:
    cls = OURS[loader]
    if held == loader:
        model = cls.load(saved[held], env="Pendulum-v1")
        assert isinstance(model.policy, cls.policy_aliases["MlpPolicy"])
        return
    package = PACKAGE.get(held, "sb3_prodvi")
    with pytest.raises(ValueError) as info:
        cls.load(saved[held], env="Pendulum-v1")
    assert str(info.value) == (
        f"{saved[held]} holds a {package} {held} model (policy {POLICY[held]}), "
        f"not a {loader} one: load it with {package}.{held}.load"
    )
    assert "\n" not in str(info.value)


def test_plain_td3_named_with_its_policy(saved: dict[str, str]) -> None:
    with pytest.raises(
        ValueError,
        match=r"holds a stable_baselines3 TD3 model \(policy TD3Policy\), not a "
        r"ProDVITD3 one: load it with stable_baselines3\.TD3\.load",
    ):
        ProDVITD3.load(saved["TD3"])


def test_path_without_suffix_still_loads(saved: dict[str, str]) -> None:
    model = ProDVITD3.load(saved["ProDVITD3"][: -len(".zip")])
    assert isinstance(model, ProDVITD3)


@pytest.mark.parametrize("cls", [ProDVITD3, DeepSAC])
def test_missing_path_named_as_given(tmp_path, cls: type) -> None:
    with pytest.raises(FileNotFoundError) as info:
        cls.load(tmp_path / "nope.zip")
    assert str(info.value) == f"{tmp_path / 'nope.zip'}: no such model file"
    with pytest.raises(FileNotFoundError) as info:
        cls.load(str(tmp_path / "nope"))
    assert str(info.value) == f"{tmp_path / 'nope'}: no such model file (nor {tmp_path / 'nope'}.zip)"
    assert "zip.zip" not in str(info.value)


@pytest.mark.parametrize("cls", [ProDVITD3, ProDVISAC, DeepTD3, DeepSAC])
def test_one_load_in_the_mro_builds_the_env_once(saved: dict[str, str], cls: type, monkeypatch) -> None:
    """One ``load`` override (the mixins add steps through hooks), and an env id is built once."""
    from stable_baselines3.common.base_class import BaseAlgorithm

    overrides = [k.__qualname__ for k in cls.__mro__ if "load" in vars(k) and k is not BaseAlgorithm]
    assert overrides == ["FlexibleLoadMixin"]
    built, factory = [], cls.env_factory

    def counting_make_env(env_id, **kwargs):
        built.append(env_id)
        return factory(env_id, **kwargs)

    monkeypatch.setattr(cls, "env_factory", staticmethod(counting_make_env))
    model = cls.load(saved[cls.__name__], env="Pendulum-v1")
    assert built == ["Pendulum-v1"] and model.get_env() is not None


def _saved_data(path):
    import zipfile

    from stable_baselines3.common.save_util import json_to_data

    with zipfile.ZipFile(path) as archive:
        return json_to_data(archive.read("data").decode())


def test_a_zip_holds_its_lap_exponent_and_a_setting_it_would_load_with_another_value_is_refused(tmp_path) -> None:
    """The LAP trap: a default model used to save ``replay_buffer_kwargs={}``, so a zip saved before a
    change of the default loaded with the new exponent, silently. Now the zip holds the numbers it
    runs with, and records them (``settings``); a loaded model that would run with another value is
    refused in one line naming the field, unless the caller passes the value or accepts the change."""
    from sb3_prodvi.hyperparams import LAP, NETWORK, NORM, VALUE
    from tests.test_td3 import _rewrite_saved_data

    path = tmp_path / "default.zip"
    ProDVITD3("MlpPolicy", "Pendulum-v1", buffer_size=100, seed=0).save(path)
    data = _saved_data(path)
    assert data["replay_buffer_kwargs"] == {"priority_exponent": LAP.priority_exponent, "min_priority": LAP.min_priority}
    assert (data["policy_kwargs"]["hidden_dim"], data["policy_kwargs"]["z_dim"]) == (NETWORK.hidden_dim, NETWORK.z_dim)
    record = data["settings"]
    assert (record["LAP.priority_exponent"], record["NORM.clip_obs"], record["VALUE.huber_delta"]) == (
        LAP.priority_exponent,
        NORM.clip_obs,
        VALUE.huber_delta,
    )
    assert ProDVITD3.load(path, env="Pendulum-v1").replay_buffer.priority_exponent == LAP.priority_exponent

    def saved_by_older_code_when_the_default_was_06(data):
        data["replay_buffer_kwargs"] = {}
        data["settings"]["LAP.priority_exponent"] = 0.6

    _rewrite_saved_data(path, saved_by_older_code_when_the_default_was_06)
    with pytest.raises(ValueError) as info:
        ProDVITD3.load(path, env="Pendulum-v1")
    assert str(info.value) == (
        f"{path} was saved with settings this code would change (saved -> now): "
        f"LAP.priority_exponent 0.6 -> {LAP.priority_exponent!r}. Pass them to load (e.g. "
        "replay_buffer_kwargs=...) or accept_changed_settings=True to load it with today's values"
    )
    with pytest.warns(UserWarning, match=r"loaded with today's settings.*: LAP\.priority_exponent 0\.6 -> 0\.4$"):
        accepted = ProDVITD3.load(path, env="Pendulum-v1", accept_changed_settings=True)
    assert accepted.replay_buffer.priority_exponent == LAP.priority_exponent
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the caller's own value: no difference to name
        given = ProDVITD3.load(path, env="Pendulum-v1", replay_buffer_kwargs=dict(priority_exponent=0.6))
    assert given.replay_buffer.priority_exponent == 0.6

    _rewrite_saved_data(path, lambda data: data.pop("settings"))  # a zip from before the record
    with pytest.warns(UserWarning, match="saved before models recorded their settings") as said:
        ProDVITD3.load(path, env="Pendulum-v1")
    assert sum("recorded their settings" in str(w.message) for w in said) == 1


def test_the_deep_agents_record_their_settings_too(saved: dict[str, str]) -> None:
    from sb3_prodvi.hyperparams import TD3 as TD3_DEFAULTS

    record = _saved_data(saved["DeepTD3"])["settings"]
    assert record["TD3.policy_delay"] == TD3_DEFAULTS.policy_delay and "LAP.priority_exponent" not in record
    assert "TD3.policy_delay" not in _saved_data(saved["DeepSAC"])["settings"]
