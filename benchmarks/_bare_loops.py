"""Bare, CleanRL-style PyTorch TD3 and SAC loops on ProDVI's networks (the benchmarks' references)."""

from __future__ import annotations

import contextlib
import copy

import torch as th
import torch.nn.functional as F
from torch import nn
from torch.distributions import Normal

from sb3_prodvi.common.networks import ObservationDecoder, StateActionEncoder, ValueHead
from sb3_prodvi.common.torch_steps import frozen_parameters
from sb3_prodvi.hyperparams import GYM, OPTIM, VALUE
from sb3_prodvi.hyperparams import TD3 as TD3_HP

OBS_DIM, ACT_DIM = 11, 3  # Hopper-v5


class ReplayTensors:
    """Preallocated float32 tensors of random transitions, sampled by ``torch.randint``."""

    def __init__(self, n: int, obs_dim: int, act_dim: int):
        self.n = n
        self.obs, self.next_obs = th.randn(n, obs_dim), th.randn(n, obs_dim)
        self.actions = th.rand(n, act_dim) * 2 - 1
        self.rewards = th.randn(n, 1)
        self.dones = (th.rand(n, 1) < 0.01).float()

    def sample(self, batch: int) -> tuple[th.Tensor, ...]:
        idx = th.randint(0, self.n, (batch,))
        return self.obs[idx], self.actions[idx], self.next_obs[idx], self.rewards[idx], self.dones[idx]


class BareEncoderCritic(nn.Module):
    """The ProDVI encoder-critic built from the library's modules, without any SB3 wrapper.

    ``today=True`` runs each module's plain ``net`` (torch's spectral-norm parametrisation at
    every forward): the update as it was before issue 10.
    """

    def __init__(self, obs_dim: int, act_dim: int, hidden: int, today: bool = False):
        super().__init__()
        self.today = today
        self.encoder = StateActionEncoder(obs_dim, act_dim, hidden, hidden)
        self.value_heads = nn.ModuleList([ValueHead(hidden, hidden) for _ in range(2)])
        self.decoder = ObservationDecoder(hidden, obs_dim, hidden)

    def forward(self, obs: th.Tensor, act: th.Tensor) -> tuple[th.Tensor, th.Tensor, th.Tensor]:
        if self.today:
            z = self.encoder.net(th.cat([obs, act], dim=-1))
            return self.value_heads[0].net(z), self.value_heads[1].net(z), z
        z = self.encoder(obs, act)
        return self.value_heads[0](z), self.value_heads[1](z), z

    def decode(self, z: th.Tensor) -> th.Tensor:
        return self.decoder.net(z) if self.today else self.decoder(z)


class BareLoop:
    """What the bare TD3 and SAC loops share: critic, its optimiser, data and the value update.

    ``today=False``: the same math as ProDVITD3/SAC now (fast SN layers, fused AdamW, critic
    frozen in the actor objective); ``today=True``: the loop as it was before issue 10.
    """

    def __init__(self, hidden: int, batch: int, n_data: int = 10_000, today: bool = False):
        self.batch, self.today = batch, today
        self.fused = not today
        self.critic = BareEncoderCritic(OBS_DIM, ACT_DIM, hidden, today)
        self.critic_target = copy.deepcopy(self.critic).eval()  # eval like SB3's targets: no SN power step
        self.critic_opt = th.optim.AdamW(
            self.critic.parameters(), lr=OPTIM.learning_rate, weight_decay=OPTIM.weight_decay, fused=self.fused
        )
        self.data = ReplayTensors(n_data, OBS_DIM, ACT_DIM)
        self.aux_coef = GYM.aux_coef
        self.n_updates = 0

    def critic_step(self, obs, act, next_obs, target_q) -> None:
        q1, q2, z = self.critic(obs, act)
        loss = F.huber_loss(q1, target_q, delta=VALUE.huber_delta) + F.huber_loss(q2, target_q, delta=VALUE.huber_delta)
        loss = loss + self.aux_coef * F.mse_loss(self.critic.decode(z), next_obs)
        self.critic_opt.zero_grad()
        loss.backward()
        for part in (self.critic.encoder, self.critic.value_heads, self.critic.decoder):
            nn.utils.clip_grad_norm_(part.parameters(), VALUE.grad_clip_norm)
        self.critic_opt.step()

    def reading_critic(self):
        """Context for the actor objective: today no freeze, now the critic's weights frozen."""
        return contextlib.nullcontext() if self.today else frozen_parameters(self.critic)


class BareTD3(BareLoop):
    """CleanRL-style TD3 update on ProDVITD3's networks."""

    def __init__(self, hidden: int, batch: int, today: bool = False):
        super().__init__(hidden, batch, today=today)
        self.actor = nn.Sequential(
            nn.Linear(OBS_DIM, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU(), nn.Linear(hidden, ACT_DIM), nn.Tanh()
        )
        self.actor_target = copy.deepcopy(self.actor).eval()
        self.actor_opt = th.optim.AdamW(
            self.actor.parameters(), lr=OPTIM.learning_rate, weight_decay=OPTIM.weight_decay, fused=self.fused
        )

    def run(self, n: int) -> None:
        for _ in range(n):
            self.n_updates += 1
            obs, act, next_obs, rew, done = self.data.sample(self.batch)
            with th.no_grad():
                clip = TD3_HP.target_noise_clip
                noise = (th.randn_like(act) * TD3_HP.target_policy_noise).clamp(-clip, clip)
                next_act = (self.actor_target(next_obs) + noise).clamp(-1, 1)
                tq1, tq2, _ = self.critic_target(next_obs, next_act)
                target_q = rew + (1 - done) * VALUE.gamma * th.min(tq1, tq2)
            self.critic_step(obs, act, next_obs, target_q)
            if self.n_updates % TD3_HP.policy_delay == 0:
                with self.reading_critic():
                    q1, q2, _ = self.critic(obs, self.actor(obs))
                actor_loss = -(0.5 * (q1 + q2)).mean()
                self.actor_opt.zero_grad()
                actor_loss.backward(inputs=list(self.actor.parameters()))  # as ProDVITD3: actor grads only
                self.actor_opt.step()
            if self.n_updates % VALUE.target_update_interval == 0:
                self.critic_target.load_state_dict(self.critic.state_dict())
                self.actor_target.load_state_dict(self.actor.state_dict())


class GaussianActor(nn.Module):
    """SB3's SAC actor math: 2 ReLU layers, mean and clamped log-std heads, tanh squash."""

    def __init__(self, hidden: int):
        super().__init__()
        self.latent = nn.Sequential(nn.Linear(OBS_DIM, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU())
        self.mu, self.log_std = nn.Linear(hidden, ACT_DIM), nn.Linear(hidden, ACT_DIM)

    def action_log_prob(self, obs: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        latent = self.latent(obs)
        dist = Normal(self.mu(latent), self.log_std(latent).clamp(-20, 2).exp())
        gaussian = dist.rsample()
        action = th.tanh(gaussian)
        log_prob = dist.log_prob(gaussian).sum(dim=1) - th.log(1 - action**2 + 1e-6).sum(dim=1)
        return action, log_prob


class BareSAC(BareLoop):
    """CleanRL-style SAC update (entropy tuning, hard critic sync) on ProDVISAC's networks."""

    def __init__(self, hidden: int, batch: int, today: bool = False):
        super().__init__(hidden, batch, today=today)
        self.actor = GaussianActor(hidden)
        self.actor_opt = th.optim.AdamW(
            self.actor.parameters(), lr=OPTIM.learning_rate, weight_decay=OPTIM.weight_decay, fused=self.fused
        )
        self.log_alpha = th.zeros(1, requires_grad=True)
        self.alpha_opt = th.optim.Adam([self.log_alpha], lr=OPTIM.learning_rate)
        self.target_entropy = -float(ACT_DIM)

    def run(self, n: int) -> None:
        for _ in range(n):
            self.n_updates += 1
            obs, act, next_obs, rew, done = self.data.sample(self.batch)
            action_pi, log_prob = self.actor.action_log_prob(obs)
            log_prob = log_prob.reshape(-1, 1)
            alpha = self.log_alpha.detach().exp()
            alpha_loss = -(self.log_alpha * (log_prob + self.target_entropy).detach()).mean()
            self.alpha_opt.zero_grad()
            alpha_loss.backward()
            self.alpha_opt.step()
            with th.no_grad():
                next_act, next_log_prob = self.actor.action_log_prob(next_obs)
                tq1, tq2, _ = self.critic_target(next_obs, next_act)
                next_q = th.min(tq1, tq2) - alpha * next_log_prob.reshape(-1, 1)
                target_q = rew + (1 - done) * VALUE.gamma * next_q
            self.critic_step(obs, act, next_obs, target_q)
            with self.reading_critic():
                q1, q2, _ = self.critic(obs, action_pi)
            actor_loss = (alpha * log_prob - th.min(q1, q2)).mean()
            self.actor_opt.zero_grad()
            actor_loss.backward(inputs=list(self.actor.parameters()))  # as ProDVISAC: actor grads only
            self.actor_opt.step()
            if self.n_updates % VALUE.target_update_interval == 0:
                self.critic_target.load_state_dict(self.critic.state_dict())
