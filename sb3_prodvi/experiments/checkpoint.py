"""Checkpoints of a training run in ``out/``, and resuming from them (used by :mod:`.train`).

A checkpoint is written after an evaluation, at the start of the next rollout (once the update
of the evaluated step is done, so the model, the replay buffer and the envs agree on one step
N, and the buffer holds all N transitions), and at the end of a run. Each file goes to a
temporary name in ``out/`` and is renamed over the old one (``os.replace``, atomic on one
filesystem): ``replay_buffer.pkl`` (SB3's ``save_replay_buffer``: the LAP priorities are a numpy
attribute of the buffer), ``run_state.pkl`` (random streams and the training and evaluation
envs mid-episode, :mod:`.runstate`) and, last, ``model.zip`` (with ``_last_obs`` and the
normaliser statistics). The model is the commit point: on resume, evaluations after its step are
dropped. A run resumed from a checkpoint continues exactly as the uninterrupted run would
(same updates, same episodes, same evaluations), up to float non-associativity across machines.
``evaluations.npz`` is renamed in after each evaluation (and rewritten by :func:`log_evaluation`
when the run's final evaluation is not one ``EvalCallback`` made).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Callable

import numpy as np

MODEL, BUFFER, EVALUATIONS, STATE = "model.zip", "replay_buffer.pkl", "evaluations.npz", "run_state.pkl"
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


def save_checkpoint(model: Any, out: Path, eval_env: Any = None) -> None:
    """Replay buffer, run state (RNG, envs), then model, each atomically."""
    import cloudpickle

    from sb3_prodvi.experiments.runstate import capture_rng, capture_vec_env

    atomic_write(out / BUFFER, model.save_replay_buffer)
    state = {"num_timesteps": int(model.num_timesteps), "rng": capture_rng(), "env": capture_vec_env(model.env),
             "eval_env": None if eval_env is None else capture_vec_env(eval_env)}
    atomic_write(out / STATE, lambda tmp: tmp.write_bytes(cloudpickle.dumps(state)))
    atomic_write(out / MODEL, model.save)


def restore_run_state(out: Path, model: Any, eval_env: Any = None) -> bool:
    """Put the checkpoint's random streams and env states back (after loading model and buffer).

    False when there is no state for this checkpoint (an older run): the caller reseeds instead.
    """
    import pickle

    from sb3_prodvi.experiments.runstate import restore_rng, restore_vec_env

    path = out / STATE
    if not path.is_file():
        return False
    state = pickle.loads(path.read_bytes())
    if state["num_timesteps"] != model.num_timesteps:  # killed between writing the state and the model
        return False
    restored = restore_vec_env(model.env, state["env"])
    if eval_env is not None:
        restore_vec_env(eval_env, state["eval_env"])
    restore_rng(state["rng"])
    return restored


def checkpoint_at_rollout_start(out: Path, eval_env: Any) -> Any:
    """A callback that writes the checkpoint at the start of the rollout after each evaluation."""
    from stable_baselines3.common.callbacks import BaseCallback

    class CheckpointAtRolloutStart(BaseCallback):
        due = False

        def _on_rollout_start(self) -> None:
            if self.due:
                save_checkpoint(self.model, out, eval_env)
                self.due = False

        def _on_step(self) -> bool:
            return True

    return CheckpointAtRolloutStart()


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


def log_evaluation(out: Path, callback: Any, env_id: str, algo: str) -> None:
    """Log an ``EvalCallback``'s last evaluation (appended to its history by the caller) to
    ``evaluations.npz`` (rewritten from the history) and ``evaluations.jsonl``."""
    import time

    from sb3_prodvi.experiments.runlog import append_evaluation, evaluation_record

    def write(tmp: Path) -> None:
        with tmp.open("wb") as f:  # a file object: np.savez adds no .npz suffix
            np.savez(f, timesteps=callback.evaluations_timesteps, results=callback.evaluations_results,
                     ep_lengths=callback.evaluations_length)

    atomic_write(out / EVALUATIONS, write)
    append_evaluation(out, evaluation_record(callback.evaluations_timesteps[-1], callback.evaluations_results[-1],
                                             callback.evaluations_length[-1], env_id, algo, time.time()))


def after_eval_callback(out: Path | None, env_id: str, algo: str, checkpoint: Any = None) -> Any:
    """The ``callback_after_eval`` of the run's ``EvalCallback``: print the evaluation, log it to
    ``evaluations.jsonl`` (:mod:`.runlog`) and mark ``checkpoint`` (from
    :func:`checkpoint_at_rollout_start`) due."""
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
            if checkpoint is not None:
                checkpoint.due = True
            return True

    return AfterEval()
