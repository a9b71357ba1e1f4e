"""The replay buffer's share of a checkpoint: its pickle pickled whole (before) vs its filled rows only (after).

A run saves ``replay_buffer.pkl`` at every checkpoint (each 5k steps in the paper's protocol), and a
run whose ``--out`` is a storage URL uploads it each time. SB3 allocates the buffer at its capacity
(the paper's 1M), and the pickle held every row, filled or not: 189 MB for Walker2d-v5 from the first
checkpoint on. Now a buffer that is not yet full pickles the rows up to ``pos`` and the priority leaves
in use, and pads the rest back with zeros on load (``sb3_prodvi/common/buffers.py``; the loaded buffer
equals the saved one, ``tests/test_lap.py``).

For each task, ``LAPReplayBuffer(1_000_000)`` on ``make_env``'s space is filled to each step count (the
values do not matter: a pickle's size does not depend on them) and written to a file both ways, in one run.

    python benchmarks/bench_checkpoint_size.py            # --tasks Hopper-v5,Walker2d-v5,Humanoid-v5
"""

from __future__ import annotations

import argparse
import os
import pickle
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from _bench_utils import publish

FILLS = (5_000, 100_000, 250_000, 1_000_000)


def _written(obj: object, path: Path) -> int:
    with open(path, "wb") as f:
        pickle.dump(obj, f, protocol=pickle.HIGHEST_PROTOCOL)  # SB3's save_to_pkl: the same pickle
    size = path.stat().st_size
    path.unlink()
    return size


def sizes(task: str, folder: Path) -> list[tuple[int, int, int]]:
    """``[(filled, bytes whole, bytes now)]`` for the task's 1M LAP buffer."""
    from sb3_prodvi import make_env
    from sb3_prodvi.common.buffers import LAPReplayBuffer, SumTree, UniformReplayBuffer

    env = make_env(task, normalize=False)
    buf = LAPReplayBuffer(1_000_000, env.observation_space, env.action_space, device="cpu")
    env.close()
    rows = []
    for filled in FILLS:
        buf.pos, buf.full = filled % buf.buffer_size, filled >= buf.buffer_size
        buf.tree.set(np.arange(filled), np.ones(filled))
        now = _written(buf, folder / "now.pkl")
        saved = UniformReplayBuffer.__getstate__, SumTree.__getstate__
        try:  # as before: every attribute whole
            UniformReplayBuffer.__getstate__ = SumTree.__getstate__ = lambda self: self.__dict__.copy()  # type: ignore[method-assign]
            whole = _written(buf, folder / "whole.pkl")
        finally:
            UniformReplayBuffer.__getstate__, SumTree.__getstate__ = saved  # type: ignore[method-assign]
        rows.append((filled, whole, now))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--tasks", default="Hopper-v5,Walker2d-v5,Humanoid-v5")
    args = parser.parse_args()
    load0 = os.getloadavg()
    lines = ["| task | filled | pickled whole | filled rows only | ratio |", "|---|---|---|---|---|"]
    with tempfile.TemporaryDirectory(prefix="prodvi-bench-ckpt-") as folder:
        for task in args.tasks.split(","):
            for filled, whole, now in sizes(task, Path(folder)):
                lines.append(f"| {task} | {filled:,} | {whole / 1e6:.1f} MB | {now / 1e6:.1f} MB | {now / whole:.3f} |")
                print(lines[-1], flush=True)
    publish(
        "## bench_checkpoint_size",
        [
            "`replay_buffer.pkl` of a `LAPReplayBuffer` of the paper's 1M capacity, written by pickle both ways in one",
            "run: before, every row and the whole sum tree; now, a buffer not yet full keeps its filled rows and the",
            "priority leaves in use (the inner sums are rebuilt on load). A checkpoint is this file plus `model.zip`",
            "(27 MB for Walker2d-v5 at width 450) and `run_state.pkl`.",
            "",
            *lines,
        ],
        load0,
    )


if __name__ == "__main__":
    main()
