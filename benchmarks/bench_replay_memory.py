"""Replay-buffer memory: SB3's ReplayBuffer on the raw float64 MuJoCo space vs ours (float32).

Gymnasium MuJoCo observations are float64, and SB3's buffer stores the space's dtype. Since
the hardening issue, ``make_env`` casts observations to float32 and ``LAPReplayBuffer`` stores
float32 whatever the space, which halves observation storage.

Two parts, in one run:
* the buffer's arrays (``nbytes``, all of them: obs, next obs, actions, rewards, dones, timeouts
  and the LAP sum tree) at the paper's 1M transitions, per paper task, before and after;
* a measured check for Humanoid-v5: a fresh process fills a buffer of ``--n`` real-shaped
  transitions (every page touched), and reports its RSS growth, before and after.

    python benchmarks/bench_replay_memory.py            # --n 250000
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from _bench_utils import publish

TASKS = [
    "Ant-v5",
    "HalfCheetah-v5",
    "Hopper-v5",
    "Humanoid-v5",
    "Walker2d-v5",
    "dm_control/dog-run-v0",
    "dm_control/humanoid-run-v0",
]

_FILL = r"""
import json, resource, sys
import numpy as np
import gymnasium as gym
from stable_baselines3.common.buffers import ReplayBuffer
from sb3_prodvi.common.buffers import LAPReplayBuffer
kind, n = sys.argv[1], int(sys.argv[2])
env = gym.make("Humanoid-v5")
def rss():
    with open("/proc/self/status") as f:
        return next(int(l.split()[1]) for l in f if l.startswith("VmRSS")) * 1024
before = rss()
cls = ReplayBuffer if kind == "before" else LAPReplayBuffer
buf = cls(n, env.observation_space, env.action_space, device="cpu")
obs = np.ones((1, *env.observation_space.shape)); act = np.zeros((1, *env.action_space.shape), np.float32)
for _ in range(n):
    buf.add(obs, obs, act, np.zeros(1), np.zeros(1), [{}])
print(json.dumps({"rss_growth": rss() - before, "dtype": str(buf.observations.dtype)}))
"""


def buffer_nbytes(env_id: str, n: int) -> tuple[int, int]:
    """(SB3 ReplayBuffer on the raw space, LAPReplayBuffer on make_env's space) array bytes."""
    import gymnasium as gym
    from stable_baselines3.common.buffers import ReplayBuffer

    from sb3_prodvi import make_env
    from sb3_prodvi.common.buffers import LAPReplayBuffer
    from sb3_prodvi.common.spaces import _Float32Observation

    ours_env = make_env(env_id, normalize=False)
    layer = ours_env.envs[0]
    while not isinstance(layer, _Float32Observation) and hasattr(layer, "env"):
        layer = layer.env
    # below the float32 cast; an env already in float32 (no cast) is its own "before"
    raw_space = layer.env.observation_space if isinstance(layer, _Float32Observation) else ours_env.observation_space
    assert ours_env.observation_space.dtype == np.float32
    act = ours_env.action_space
    sizes = []
    for cls, space in ((ReplayBuffer, raw_space), (LAPReplayBuffer, ours_env.observation_space)):
        buf = cls(n, space, act, device="cpu")  # np.zeros: nothing is touched yet
        arrays = [v for v in vars(buf).values() if isinstance(v, np.ndarray)]
        if isinstance(buf, LAPReplayBuffer):
            arrays.append(buf.tree.nodes)
        sizes.append(sum(a.nbytes for a in arrays))
        del buf
    ours_env.close()
    del gym
    return sizes[0], sizes[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--n", type=int, default=250_000, help="transitions filled in the measured check")
    args = parser.parse_args()
    load0 = os.getloadavg()
    lines = ["| task | obs dim | SB3 buffer, raw float64 obs | ours (float32 obs) | ratio |", "|---|---|---|---|---|"]
    from sb3_prodvi import make_env

    for task in TASKS:
        before, after = buffer_nbytes(task, 1_000_000)
        dim = make_env(task, normalize=False).observation_space.shape[0]
        lines.append(f"| {task} | {dim} | {before / 2**30:.2f} GiB | {after / 2**30:.2f} GiB | {after / before:.3f} |")
        print(lines[-1], flush=True)
    measured = {}
    for kind in ("before", "after"):
        out = subprocess.run([sys.executable, "-c", _FILL, kind, str(args.n)], capture_output=True, text=True, check=True)
        measured[kind] = json.loads(out.stdout.strip().splitlines()[-1])
        print(kind, measured[kind], flush=True)
    b, a = measured["before"]["rss_growth"], measured["after"]["rss_growth"]
    publish(
        "## bench_replay_memory",
        [
            "Replay buffer at the paper's 1M transitions (array bytes: observations, next observations, actions,",
            "rewards, dones, timeouts, and the LAP sum tree on our side). Before: SB3's ReplayBuffer on the raw",
            "float64 Gymnasium/shimmy observation space (what the buffer stored before the float32 cast). After:",
            "`LAPReplayBuffer` on `make_env`'s float32 space. The DMC rows were float32 already (shimmy's",
            "flattened observation): there the small difference is the LAP sum tree.",
            "",
            *lines,
            "",
            f"Measured, Humanoid-v5, {args.n:,} transitions filled in a fresh process (every page touched), RSS growth:",
            f"before (float64 obs) {b / 2**30:.2f} GiB, after (float32 obs + sum tree) {a / 2**30:.2f} GiB, "
            f"ratio {a / b:.3f}; scaled to 1M: {b / 2**30 * 1e6 / args.n:.2f} GiB -> {a / 2**30 * 1e6 / args.n:.2f} GiB.",
        ],
        load0,
    )


if __name__ == "__main__":
    main()
