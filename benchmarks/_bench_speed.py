"""Issue 10's measurements for ``bench_backbone.py``: today's baseline, compile, threads, pretraining.

"Today's" baseline is the update as it was before the speed work, in a bare loop: torch's
spectral-norm parametrisation at every forward (``module.net``), the per-tensor AdamW loop and a
critic that records a graph in the actor objective. Ours is ``model.train`` (eager, and with
``compile=True``); pretraining is ``distill.training._train`` against a bare loop of the same
math and against today's loop.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from functools import partial

import numpy as np
import torch as th
import torch.nn.functional as F
from _bench_utils import Rates, timed

from sb3_prodvi.common.networks import ObservationDecoder, StateActionEncoder
from sb3_prodvi.hyperparams import PRODVI


def alternate_many(rounds: int, units: int, sides: dict[str, Callable[[int], object]]) -> dict[str, Rates]:
    """Like ``_bench_utils.alternate`` for any number of sides; the order rotates every round."""
    names = list(sides)
    rates = {n: Rates() for n in names}
    for i in range(rounds):
        for name in names[i % len(names) :] + names[: i % len(names)]:
            wall, cpu = timed(partial(sides[name], units))
            rates[name].wall.append(units / wall)
            rates[name].cpu.append(units / max(cpu, 1e-9))
    return rates


def matmul_peak(rounds: int, n: int = 450, reps: int = 40) -> Rates:
    """FLOP/s of an ``n x n @ n x n`` float32 matmul (the machine's reference, this process)."""
    a, b = th.randn(n, n), th.randn(n, n)
    flops = 2 * n**3 * reps
    rates = Rates()
    th.mm(a, b)
    for _ in range(rounds):
        wall, cpu = timed(lambda: [th.mm(a, b) for _ in range(reps)])
        rates.wall.append(flops / wall)
        rates.cpu.append(flops / max(cpu, 1e-9))
    return rates


class _InMemory:
    """The part of ``SyntheticTransitions`` that ``_train`` reads, over random arrays."""

    def __init__(self, n: int, obs_dim: int, act_dim: int, block: int, seed: int = 0):
        rng = np.random.default_rng(seed)
        self.obs = rng.standard_normal((n, obs_dim), dtype=np.float32)
        self.act = rng.uniform(-1, 1, (n, act_dim)).astype(np.float32)
        self.target = rng.standard_normal((n, obs_dim), dtype=np.float32)
        self.n_used, self.block_rows = n, block
        self.n_blocks = -(-n // block)

    def block(self, i: int):
        s = slice(i * self.block_rows, (i + 1) * self.block_rows)
        return self.obs[s], self.act[s], self.target[s]


class PretrainSides:
    """Pretraining samples/s: ``_train`` (ours), a bare loop of the same math, today's loop."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: int, batch: int = PRODVI.batch_size, n: int = 20_480):
        self.batch, self.hidden = batch, hidden
        self.dims = obs_dim, act_dim
        self.data = _InMemory(n, obs_dim, act_dim, block=n)
        self.obs, self.act, self.target = (th.as_tensor(x) for x in (self.data.obs, self.data.act, self.data.target))
        self.bare = self._modules(fused=True)
        self.today = self._modules(fused=False)
        self.ours_modules = self._modules(fused=True)[:2]

    def _modules(self, fused: bool):
        enc = StateActionEncoder(*self.dims, self.hidden, self.hidden)
        dec = ObservationDecoder(self.hidden, self.dims[0], self.hidden)
        opt = th.optim.AdamW(
            [*enc.parameters(), *dec.parameters()], lr=PRODVI.learning_rate, weight_decay=PRODVI.weight_decay, fused=fused
        )
        return enc, dec, opt

    def ours(self, n_samples: int) -> None:
        from sb3_prodvi.distill.training import _train

        self.data.n_used = n_samples  # one epoch over the first n_samples rows
        self.data.block_rows, self.data.n_blocks = n_samples, 1
        enc, dec = self.ours_modules
        _train(
            enc,
            dec,
            self.data,
            epochs=1,
            batch_size=self.batch,
            lr=PRODVI.learning_rate,
            weight_decay=PRODVI.weight_decay,
            seed=0,
            device=th.device("cpu"),
            scale=(-np.ones(self.dims[1]), np.ones(self.dims[1])),
            progress=False,
        )

    def _loop(self, modules, n_samples: int, plain: bool) -> None:
        enc, dec, opt = modules
        order = th.randperm(n_samples)
        for s in range(0, n_samples, self.batch):
            rows = order[s : s + self.batch]
            o, a, t = self.obs[rows], self.act[rows], self.target[rows]
            pred = dec.net(enc.net(th.cat([o, a], dim=-1))) if plain else dec(enc(o, a))
            loss = F.mse_loss(pred, t)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()

    def bare_loop(self, n_samples: int) -> None:
        self._loop(self.bare, n_samples, plain=False)

    def today_loop(self, n_samples: int) -> None:
        self._loop(self.today, n_samples, plain=True)


def with_threads(n: int, fn: Callable[[int], object]) -> Callable[[int], object]:
    """``fn`` run with ``n`` torch threads (restored afterwards)."""

    def run(units: int) -> None:
        before = th.get_num_threads()
        th.set_num_threads(n)
        try:
            fn(units)
        finally:
            th.set_num_threads(before)

    return run


def log(msg: str) -> None:
    print(f"[{time.strftime('%H:%M:%S')}] {msg}", flush=True)
