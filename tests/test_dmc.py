"""DeepMind Control tasks through make_env: action repeat, flattening order, episode length."""

from __future__ import annotations

import sys

import numpy as np
import pytest

pytest.importorskip("shimmy")
suite = pytest.importorskip("dm_control.suite")

from sb3_prodvi import MissingExtraError  # noqa: E402
from sb3_prodvi.common.constructor import env_id_of  # noqa: E402
from sb3_prodvi.common.normalize import NormMethodVecEnv  # noqa: E402
from sb3_prodvi.dmc import PAPER_DMC_TASKS, dmc_observation_layout, make_dmc_env  # noqa: E402
from sb3_prodvi.envs import make_env  # noqa: E402
from sb3_prodvi.hyperparams import DMC  # noqa: E402

# The documented layouts (sb3_prodvi.dmc module docstring).
DOG_LAYOUT = [
    ("joint_angles", 73), ("joint_velocites", 73), ("torso_pelvis_height", 2), ("z_projection", 9),
    ("torso_com_velocity", 3), ("inertial_sensors", 9), ("foot_forces", 12), ("touch_sensors", 4),
    ("actuator_state", 38),
]  # fmt: skip
HUMANOID_LAYOUT = [
    ("joint_angles", 21), ("head_height", 1), ("extremities", 12), ("torso_vertical", 3),
    ("com_velocity", 3), ("velocity", 27),
]  # fmt: skip
DIMS = {"dog": (223, 38), "humanoid": (67, 21)}


def _domain_task(env_id: str) -> tuple[str, str]:
    domain, task = env_id.removeprefix("dm_control/").removesuffix("-v0").split("-", 1)
    return domain, task


@pytest.mark.parametrize("env_id", PAPER_DMC_TASKS)
def test_task_constructs_and_repeats_actions(env_id):
    domain, _ = _domain_task(env_id)
    obs_dim, act_dim = DIMS[domain]
    env = make_env(env_id, seed=0)
    try:
        assert isinstance(env, NormMethodVecEnv) and env.queue_size == DMC.norm_queue_size
        assert env_id_of(env) == env_id
        assert env.observation_space.shape == (obs_dim,) and env.observation_space.dtype == np.float32
        assert env.action_space.shape == (act_dim,)
        assert sum(size for _, size in dmc_observation_layout(env_id)) == obs_dim
        env.reset()
        physics = env.venv.envs[0].unwrapped.physics
        control_dt = env.venv.envs[0].unwrapped.control_timestep()
        for _ in range(3):
            t0 = physics.data.time
            obs, _, _, infos = env.step(env.action_space.sample()[None])
            # one agent step = DMC.action_repeat control steps ("frames")
            assert physics.data.time - t0 == pytest.approx(DMC.action_repeat * control_dt)
            assert infos[0]["frames"] == DMC.action_repeat
            assert obs.shape == (1, obs_dim) and np.isfinite(obs).all()
    finally:
        env.close()


def test_documented_layouts_match_dm_control_spec_order():
    assert dmc_observation_layout("dm_control/dog-run-v0") == DOG_LAYOUT
    assert dmc_observation_layout("dm_control/humanoid-walk-v0") == HUMANOID_LAYOUT
    raw = suite.load("humanoid", "stand")
    assert [key for key, _ in HUMANOID_LAYOUT] == list(raw.observation_spec())


def test_flat_observation_is_spec_order_concatenation():
    """Same seed: our flat reset obs equals the raw dm_control obs concatenated in spec order."""
    raw = suite.load("humanoid", "run", task_kwargs={"random": 5})
    expected = np.concatenate([np.ravel(v) for v in raw.reset().observation.values()])
    env = make_dmc_env("dm_control/humanoid-run-v0")
    obs, _ = env.reset(seed=5)
    np.testing.assert_allclose(obs, expected.astype(np.float32))
    # Repeated action: our reward is the sum of two raw control steps, obs the second one.
    action = np.linspace(-1, 1, 21, dtype=np.float32)
    raw_steps = [raw.step(action) for _ in range(DMC.action_repeat)]
    obs, reward, *_ = env.step(action)
    assert reward == pytest.approx(sum(ts.reward for ts in raw_steps))
    expected = np.concatenate([np.ravel(v) for v in raw_steps[-1].observation.values()])
    np.testing.assert_allclose(obs, expected.astype(np.float32))
    env.close()


def test_episode_is_500_agent_steps():
    env = make_env("dm_control/humanoid-stand-v0", n_envs=2, seed=1)
    env.reset()
    steps = 0
    for _ in range(500):
        _, _, dones, infos = env.step(np.zeros((2, 21), dtype=np.float32))
        steps += 1
        if dones.any():
            break
    assert steps == 500 and dones.all()
    assert infos[0]["episode"]["l"] == 500  # Monitor counts agent steps (1000 frames)
    assert infos[0]["TimeLimit.truncated"]  # dm_control's time limit is a truncation, not a termination
    env.close()


def test_seeded_dmc_is_reproducible():
    def first_obs(seed):
        env = make_env("dm_control/humanoid-walk-v0", n_envs=2, seed=seed, normalize=False)
        obs = env.reset()
        env.close()
        return obs

    np.testing.assert_array_equal(first_obs(2), first_obs(2))
    assert not np.array_equal(first_obs(2), first_obs(3))


def test_bad_dmc_id_and_missing_extra(monkeypatch):
    with pytest.raises(ValueError, match="dm_control/dog-run-v0"):
        make_env("dm_control/dog-runn-v0")
    monkeypatch.setitem(sys.modules, "shimmy", None)  # as if the [dmc] extra were not installed
    with pytest.raises(MissingExtraError, match=r"sb3-prodvi\[dmc\]"):
        make_env("dm_control/dog-run-v0")


def test_short_prodvitd3_run_on_dmc():
    """The ProDVI backbone trains on a DMC task built by make_env and picks the DMC aux weight."""
    from sb3_prodvi.td3 import ProDVITD3

    env = make_env("dm_control/humanoid-run-v0", seed=0)
    model = ProDVITD3(
        "MlpPolicy", env, learning_starts=50, batch_size=16, buffer_size=500,
        policy_kwargs=dict(hidden_dim=16, z_dim=16), seed=0,
    )  # fmt: skip
    assert model.aux_coef == DMC.aux_coef
    model.learn(120)
    assert model.num_timesteps == 120
    env.close()


def test_the_missing_extra_error_has_a_public_name():
    """What a traceback and the API docs call it is importable as such: not the private ``_extras``."""
    import sb3_prodvi

    cls = sb3_prodvi.MissingExtraError
    assert f"{cls.__module__}.{cls.__qualname__}" == "sb3_prodvi.MissingExtraError"
    assert issubclass(cls, ImportError)
