"""Environment descriptions: every observation dimension labelled, deterministic text, clear errors."""

from __future__ import annotations

import ast

import numpy as np
import pytest

from sb3_prodvi.prior.describe import describe, describe_env

GYM_DIMS = {
    "Ant-v5": (105, 8),
    "HalfCheetah-v5": (17, 6),
    "Hopper-v5": (11, 3),
    "Humanoid-v5": (348, 17),
    "Walker2d-v5": (17, 6),
}


def _docstring_labels(desc, prefix):
    return [line for line in desc.docstring.splitlines() if line.startswith(prefix)]


@pytest.mark.parametrize("env_id", sorted(GYM_DIMS))
def test_gym_labels_cover_every_dimension(env_id):
    import gymnasium as gym

    desc = describe(env_id)
    env = gym.make(env_id)
    assert desc.obs_dim == env.observation_space.shape[0] == GYM_DIMS[env_id][0]
    assert desc.act_dim == env.action_space.shape[0] == GYM_DIMS[env_id][1]
    assert len(_docstring_labels(desc, "observation[")) == desc.obs_dim
    assert len(_docstring_labels(desc, "action[")) == desc.act_dim
    assert len(set(desc.obs_labels)) == desc.obs_dim  # no two dimensions share a label
    np.testing.assert_allclose(desc.action_low, env.action_space.low, atol=1e-6)
    tree = ast.parse(desc.source)  # the description is valid Python
    (cls,) = [n for n in tree.body if isinstance(n, ast.ClassDef)]
    assert {f.name for f in cls.body if isinstance(f, ast.FunctionDef)} == {"__init__", "do_simulation"}
    for needle in ("self.timestep", "self.frame_skip", "self.gravity", "self.bodies", "self.joints", "self.actuators"):
        assert needle in desc.init_body
    env.close()


def test_hopper_numbers_come_from_the_model():
    desc = describe("Hopper-v5")
    assert "self.timestep = 0.002" in desc.init_body and "self.frame_skip = 4" in desc.init_body
    assert "'gear': 200.0" in desc.init_body and "'range': [-2.617994, 0.0]" in desc.init_body
    assert desc.obs_labels[0].startswith("z-coordinate of the torso")
    assert "angular velocity of the foot hinge" in desc.obs_labels[10]


def test_humanoid_extra_parts_are_labelled():
    labels = describe("Humanoid-v5").obs_labels
    assert sum("(cinert)" in x for x in labels) == 130 and sum("(cvel)" in x for x in labels) == 78
    assert sum("(qfrc_actuator)" in x for x in labels) == 17 and sum("(cfrc_ext)" in x for x in labels) == 78


@pytest.mark.parametrize("domain,dims", [("dog", (223, 38)), ("humanoid", (67, 21))])
def test_dmc_domains_label_every_dimension(domain, dims):
    desc = describe(domain)
    assert (desc.obs_dim, desc.act_dim) == dims and desc.domain == domain
    assert len(_docstring_labels(desc, "observation[")) == dims[0]
    assert not any(label.split(" [")[0].endswith("]") for label in desc.obs_labels)  # no bare key[i]
    assert "self.action_repeat = 2" in desc.init_body
    ast.parse(desc.source)


def test_dmc_task_id_maps_to_domain_and_matches_env_layout():
    task = describe("dm_control/humanoid-run-v0")
    assert task.domain == "humanoid" and task.source == describe("humanoid").source
    # cross-check the flatten order with the env wrapper's documented layout
    dmc = pytest.importorskip("sb3_prodvi.dmc")
    layout = getattr(dmc, "dmc_observation_layout", None)
    if layout is not None:
        keys = [key for key, size in layout("dm_control/humanoid-run-v0") for _ in range(size)]
        assert [label.rsplit("[", 1)[1].rstrip("]") for label in task.obs_labels] == keys


def test_descriptions_are_byte_identical_across_calls():
    for env_id in ("Hopper-v5", "Humanoid-v5", "dog"):
        assert describe_env(env_id) == describe_env(env_id)


def test_generic_box_env_uses_extra_text():
    text = describe_env("Pendulum-v1", extra_text="A pendulum swinging up.")
    desc = describe("Pendulum-v1")
    assert "A pendulum swinging up." in text
    assert desc.obs_labels[0].startswith("obs[0]") and desc.action_labels[0].startswith("action[0]")
    assert (desc.obs_dim, desc.act_dim) == (3, 1) and desc.action_high == (2.0,)


def test_errors_are_clear():
    with pytest.raises(ValueError, match="Box"):
        describe("CartPole-v1")
    with pytest.raises(ValueError, match="unknown environment id"):
        describe("NoSuchEnv-v9")
    with pytest.raises(ValueError, match="unknown DMControl"):
        describe("dm_control/dog-fly-v0")
