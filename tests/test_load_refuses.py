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
    makers = {"TD3": (TD3, "sb3"), "SAC": (SAC, "sb3"), "ProDVITD3": (ProDVITD3, "prodvi"),
              "ProDVISAC": (ProDVISAC, "prodvi"), "DeepTD3": (DeepTD3, "deep"), "DeepSAC": (DeepSAC, "deep")}
    paths = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for name, (cls, kind) in makers.items():
            paths[name] = str(root / f"{name}.zip")
            cls("MlpPolicy", "Pendulum-v1", policy_kwargs=TINY[kind], seed=0).save(paths[name])
    return paths


OURS = {"ProDVITD3": ProDVITD3, "ProDVISAC": ProDVISAC, "DeepTD3": DeepTD3, "DeepSAC": DeepSAC}
PACKAGE = {"TD3": "stable_baselines3", "SAC": "stable_baselines3"}
POLICY = {"TD3": "TD3Policy", "SAC": "SACPolicy", "ProDVITD3": "ProDVITD3Policy", "ProDVISAC": "ProDVISACPolicy",
          "DeepTD3": "DeepTD3Policy", "DeepSAC": "DeepSACPolicy"}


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
    assert str(info.value) == (f"{saved[held]} holds a {package} {held} model (policy {POLICY[held]}), "
                               f"not a {loader} one: load it with {package}.{held}.load")
    assert "\n" not in str(info.value)


def test_plain_td3_named_with_its_policy(saved: dict[str, str]) -> None:
    with pytest.raises(ValueError, match=r"holds a stable_baselines3 TD3 model \(policy TD3Policy\), not a "
                                         r"ProDVITD3 one: load it with stable_baselines3\.TD3\.load"):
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
