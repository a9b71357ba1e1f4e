"""The SB3 callbacks of a run with ``out/`` and the evaluation log they keep (for :mod:`sb3_prodvi.experiments.run.train`).

After each evaluation (:func:`after_eval_callback`): the evaluation printed, logged to
``evaluations.jsonl`` (:mod:`sb3_prodvi.experiments.run.log`), a new ``best_model.zip`` moved in and
the checkpoint marked due; at the start of the next rollout (:func:`checkpoint_at_rollout_start`)
the checkpoint written (:func:`sb3_prodvi.experiments.run.checkpoint.save_checkpoint`). An
evaluation made outside ``EvalCallback`` (the run's last) is logged the same way
(:func:`log_evaluation`).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

from sb3_prodvi.experiments.run.atomic import atomic_write, fsync_dir, fsync_file
from sb3_prodvi.experiments.run.checkpoint import EVALUATIONS, save_checkpoint, write_evaluations_npz

__all__ = ["after_eval_callback", "checkpoint_at_rollout_start", "log_evaluation"]


def checkpoint_at_rollout_start(out: Path, eval_env: Any, on_saved: Callable[[int], Any] | None = None) -> Any:
    """A callback that writes the checkpoint at the start of the rollout after each evaluation, then
    calls ``on_saved(step)`` (a run at a storage URL commits it there)."""
    from stable_baselines3.common.callbacks import BaseCallback

    class CheckpointAtRolloutStart(BaseCallback):
        due = False

        def _on_rollout_start(self) -> None:
            if self.due:
                save_checkpoint(self.model, out, eval_env)
                self.due = False
                if on_saved is not None:
                    on_saved(int(self.model.num_timesteps))

        def _on_step(self) -> bool:
            return True

    return CheckpointAtRolloutStart()


def log_evaluation(out: Path, callback: Any, env_id: str, algo: str) -> None:
    """Log an ``EvalCallback``'s last evaluation (appended to its history by the caller) to
    ``evaluations.npz`` (rewritten from the history) and ``evaluations.jsonl``."""
    import time

    from sb3_prodvi.experiments.run.log import append_evaluation, evaluation_record

    atomic_write(
        out / EVALUATIONS,
        lambda tmp: write_evaluations_npz(
            tmp, callback.evaluations_timesteps, callback.evaluations_results, callback.evaluations_length
        ),
    )
    append_evaluation(
        out,
        evaluation_record(
            callback.evaluations_timesteps[-1],
            callback.evaluations_results[-1],
            callback.evaluations_length[-1],
            env_id,
            algo,
            time.time(),
        ),
    )


def after_eval_callback(out: Path | None, env_id: str, algo: str, checkpoint: Any = None) -> Any:
    """The ``callback_after_eval`` of the run's ``EvalCallback``: print the evaluation, log it to
    ``evaluations.jsonl`` (:mod:`sb3_prodvi.experiments.run.log`), move a new ``best_model.zip`` in from the scratch folder
    (fsynced, renamed) and mark ``checkpoint`` (from :func:`checkpoint_at_rollout_start`) due."""
    import time

    from stable_baselines3.common.callbacks import BaseCallback, EvalCallback

    from sb3_prodvi.experiments.run.log import append_evaluation, evaluation_record

    class AfterEval(BaseCallback):
        """Prints ``step N: return mean +- std ...`` and writes the log and checkpoint to ``out``."""

        def _on_step(self) -> bool:
            parent = self.parent
            if not isinstance(parent, EvalCallback):
                raise TypeError(f"AfterEval is an EvalCallback's callback_after_eval, not {type(parent).__name__}'s")
            record = evaluation_record(
                self.num_timesteps, parent.evaluations_results[-1], parent.evaluations_length[-1], env_id, algo, time.time()
            )
            score = (
                "" if record["normalized"] is None else f", {record['reference']}-normalised score {record['normalized']:.3f}"
            )
            print(
                f"eval at step {self.num_timesteps}: return {record['mean']:.1f} +- {record['std']:.1f} over "
                f"{len(record['returns'])} episodes{score}",
                flush=True,
            )
            if out is not None:
                if parent.log_path is not None:  # without a log_path EvalCallback wrote no files to move
                    scratch = Path(parent.log_path).parent
                    for name in (EVALUATIONS, "best_model.zip"):
                        if (scratch / name).is_file():
                            fsync_file(scratch / name)
                            os.replace(scratch / name, out / name)
                fsync_dir(out)
                append_evaluation(out, record)
            if checkpoint is not None:
                checkpoint.due = True
            return True

    return AfterEval()
