"""Checkpoints of a training run in ``out/``, and resuming from them (used by :mod:`.train`).

A checkpoint is three files, each written to a temporary name in ``out/`` and renamed over the
old one (``os.replace``, atomic on one filesystem): ``evaluations.npz``, ``replay_buffer.pkl``
(SB3's ``save_replay_buffer``: the LAP priorities are a numpy attribute of the buffer, so they
are in it) and, last, ``model.zip`` (with the normaliser statistics). The model is the commit
point: on resume, evaluations after its step are dropped, and a replay buffer that got ahead of
it by one checkpoint only holds transitions the run really collected. A checkpoint written at
an evaluation of step N holds N - 1 transitions (SB3 stores step N's after the callbacks run);
the one at the end of a run holds them all.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Callable

import numpy as np

MODEL, BUFFER, EVALUATIONS = "model.zip", "replay_buffer.pkl", "evaluations.npz"
EVAL_SCRATCH = ".eval_tmp"  # EvalCallback's own (non-atomic) np.savez goes here, then is renamed


def atomic_write(path: Path, write: Callable[[Path], Any]) -> None:
    """``write(tmp)`` then rename ``tmp`` to ``path``; ``tmp`` ends in ``.tmp`` so SB3 adds no suffix."""
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def save_checkpoint(model: Any, out: Path) -> None:
    """Replay buffer, then model, atomically (``evaluations.npz`` is renamed in by :class:`AfterEval`)."""
    atomic_write(out / BUFFER, model.save_replay_buffer)
    atomic_write(out / MODEL, model.save)


def check_out_dir(out: Path | None, resume: bool) -> None:
    """Refuse to overwrite a non-empty ``out`` without ``resume``, and ``resume`` without a checkpoint."""
    if not resume:
        if out is not None and out.is_dir() and any(out.iterdir()):
            raise ValueError(f"--out {out} is not empty; pass --resume to continue the run saved there, "
                             "or choose a new folder")
        if out is not None and out.exists() and not out.is_dir():
            raise ValueError(f"--out {out} is a file, not a folder")
        return
    if out is None:
        raise ValueError("--resume needs --out, the folder of the run to continue")
    missing = [name for name in ("config.json", MODEL, BUFFER) if not (out / name).is_file()]
    if missing:
        raise ValueError(f"--resume: {out} holds no resumable run (missing {', '.join(missing)})")


def check_same_config(saved: dict[str, Any], given: dict[str, Any], allowed: tuple[str, ...]) -> None:
    """A resumed run keeps its settings: every field but ``allowed`` must equal the saved one."""
    diffs = [f"{key}: saved {saved.get(key)!r}, given {value!r}" for key, value in given.items()
             if key not in allowed and json.loads(json.dumps(value, default=str)) != saved.get(key)]
    if diffs:
        raise ValueError("--resume continues the run as it was configured; pass the same settings "
                         "(only --steps and --device may change): " + "; ".join(diffs))


def saved_num_timesteps(out: Path) -> int:
    """``num_timesteps`` of the saved model, read without building it (no env needed)."""
    from stable_baselines3.common.save_util import load_from_zip_file

    data, _, _ = load_from_zip_file(out / MODEL, load_data=True, device="cpu")
    return int(data["num_timesteps"])


def restore_evaluations(callback: Any, out: Path, upto: int) -> None:
    """Refill an ``EvalCallback``'s history from ``out/evaluations.npz`` (evaluations <= ``upto``),
    and drop the lines of ``evaluations.jsonl`` after ``upto``."""
    from sb3_prodvi.experiments.runlog import trim_evaluations

    trim_evaluations(out, upto)
    path = out / EVALUATIONS
    if not path.is_file():
        return
    with np.load(path) as data:
        keep = data["timesteps"] <= upto
        callback.evaluations_timesteps = [int(x) for x in data["timesteps"][keep]]
        callback.evaluations_results = [list(map(float, r)) for r in data["results"][keep]]
        callback.evaluations_length = [list(map(int, r)) for r in data["ep_lengths"][keep]]
        if "successes" in data:
            callback.evaluations_successes = [list(r) for r in data["successes"][keep]]
    if callback.evaluations_results:
        callback.best_mean_reward = max(float(np.mean(r)) for r in callback.evaluations_results)
        callback.last_mean_reward = float(np.mean(callback.evaluations_results[-1]))


def after_eval_callback(out: Path | None, env_id: str, algo: str) -> Any:
    """The ``callback_after_eval`` of the run's ``EvalCallback``: print the evaluation, log it to
    ``evaluations.jsonl`` (:mod:`.runlog`) and checkpoint."""
    import time

    from stable_baselines3.common.callbacks import BaseCallback

    from sb3_prodvi.experiments.runlog import append_evaluation, evaluation_record

    class AfterEval(BaseCallback):
        """Prints ``step N: return mean +- std ...`` and writes the log and checkpoint to ``out``."""

        def _on_step(self) -> bool:
            parent = self.parent
            record = evaluation_record(self.num_timesteps, parent.evaluations_results[-1],
                                       parent.evaluations_length[-1], env_id, algo, time.time())
            score = "" if record["normalized"] is None else \
                f", {record['reference']}-normalised score {record['normalized']:.3f}"
            print(f"eval at step {self.num_timesteps}: return {record['mean']:.1f} +- {record['std']:.1f} over "
                  f"{len(record['returns'])} episodes{score}", flush=True)
            if out is not None:
                os.replace(Path(parent.log_path).with_suffix(".npz"), out / EVALUATIONS)
                append_evaluation(out, record)
                save_checkpoint(self.model, out)
            return True

    return AfterEval()
