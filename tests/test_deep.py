"""Deep-TD3 / Deep-SAC: architecture, smoke learning, save/load."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from torch import nn
from torch.nn.utils import parametrize

from sb3_prodvi.deep import DeepSAC, DeepSACPolicy, DeepTD3, DeepTD3Policy
from sb3_prodvi.deep.policies import deep_net_arch
from sb3_prodvi.envs import make_env
from sb3_prodvi.hyperparams import NETWORK

ALGOS = [DeepTD3, DeepSAC]
TINY = dict(hidden_dim=16)


@pytest.fixture(autouse=True, scope="module")
def _one_torch_thread():
    """Tiny networks run fastest on one thread (and leave the other core to the envs)."""
    previous = th.get_num_threads()
    th.set_num_threads(1)
    yield
    th.set_num_threads(previous)


def _value_nets(model):
    return [*model.critic.q_networks, *model.critic_target.q_networks]


def _linears(net: nn.Module) -> list[nn.Linear]:
    return [m for m in net.modules() if isinstance(m, nn.Linear)]


@pytest.mark.parametrize("algo", ALGOS)
def test_default_architecture(algo):
    model = algo("MlpPolicy", "Pendulum-v1")
    assert isinstance(model.policy, (DeepTD3Policy, DeepSACPolicy))
    width = NETWORK.hidden_dim
    for net in _value_nets(model):
        linears = _linears(net)
        assert len(linears) == 5
        assert [parametrize.is_parametrized(layer, "weight") for layer in linears] == [False, True, True, True, False]
        assert [layer.out_features for layer in linears] == [width] * 4 + [1]
        assert sum(isinstance(m, nn.ReLU) for m in net) == 4
    actor_linears = _linears(model.actor)
    assert len(actor_linears) == (3 if algo is DeepTD3 else 4)  # SAC: mu and log_std heads on 2 hidden layers
    assert [layer.out_features for layer in actor_linears[:2]] == [width, width]
    assert not any(parametrize.is_parametrized(layer) for layer in actor_linears)
    assert isinstance(model.critic.optimizer, th.optim.Adam) and not isinstance(model.critic.optimizer, th.optim.AdamW)


def test_net_arch_resolution():
    assert deep_net_arch(hidden_dim=8) == {"pi": [8, 8], "qf": [8, 8, 8, 8]}
    assert deep_net_arch(dict(pi=[4], qf=[3, 3])) == {"pi": [4], "qf": [3, 3]}
    with pytest.raises(ValueError, match="not both"):
        deep_net_arch([4], hidden_dim=4)
    with pytest.raises(ValueError, match="net_arch"):
        deep_net_arch(dict(pi=[4]))


@pytest.mark.parametrize("algo", ALGOS)
def test_smoke_learn_and_save_load(algo, tmp_path):
    env = make_env("Pendulum-v1", seed=0, normalize=False)
    model = algo("MlpPolicy", env, learning_starts=100, batch_size=32, policy_kwargs=TINY, seed=0)
    before = [p.detach().clone() for p in model.critic.parameters()]
    model.learn(300)
    assert model.num_timesteps == 300
    assert any(not th.equal(a, b) for a, b in zip(before, model.critic.parameters(), strict=True))
    # targets track the online spectral-norm vectors (they are hard-copied, not power-iterated)
    u_online = [t for n, t in model.critic.state_dict().items() if n.endswith("._u")]
    u_target = [t for n, t in model.critic_target.state_dict().items() if n.endswith("._u")]
    assert len(u_online) == 6 and all(th.equal(a, b) for a, b in zip(u_online, u_target, strict=True))

    model.save(tmp_path / "model.zip")
    loaded = algo.load(tmp_path / "model.zip", env=env)
    obs = np.random.default_rng(0).normal(size=(8, 3)).astype(np.float32)
    np.testing.assert_array_equal(model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0])
    for a, b in zip(model.critic_target.state_dict().values(), loaded.critic_target.state_dict().values(), strict=True):
        assert th.equal(a, b)
    env.close()


def test_td3_exploration_noise_default_and_off():
    model = DeepTD3("MlpPolicy", "Pendulum-v1", policy_kwargs=TINY)
    assert model.action_noise is not None
    assert np.allclose(model.action_noise.sigma, 0.1)
    assert DeepTD3("MlpPolicy", "Pendulum-v1", policy_kwargs=TINY, exploration_noise=0).action_noise is None


@pytest.mark.parametrize("algo", ALGOS)
def test_bad_env_is_a_clear_error(algo):
    with pytest.raises(ValueError, match=f"{algo.__name__} supports flat Box observations and Box actions"):
        algo("MlpPolicy", "CartPole-v1")


def test_warns_on_normalised_env():
    env = make_env("Pendulum-v1")
    with pytest.warns(UserWarning, match="normalize=False"):
        DeepTD3("MlpPolicy", env, policy_kwargs=TINY)
    env.close()
