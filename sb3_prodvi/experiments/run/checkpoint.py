"""Checkpoints of a training run in ``out/``, and resuming from them (used by :mod:`sb3_prodvi.experiments.run.train`).

A checkpoint is written after an evaluation, at the start of the next rollout (once the update
of the evaluated step is done, so the model, the replay buffer and the envs agree on one step
N, and the buffer holds all N transitions: :mod:`sb3_prodvi.experiments.run.callbacks`), and at
the end of a run. It is **one unit**: a new
folder ``checkpoints/step-<N>-<token>/`` receives ``replay_buffer.pkl`` (SB3's
``save_replay_buffer``, with the LAP priorities), ``run_state.pkl`` (random streams and the
training and evaluation envs mid-episode, :mod:`sb3_prodvi.experiments.run.state`), ``model.zip`` (with ``_last_obs``
and the normaliser statistics), ``evaluations.npz`` (the evaluation history up to N) and, last,
``manifest.json`` (N and each file's size and sha256), each fsynced. Then the symbolic link
``out/checkpoint`` is switched to the new folder with one rename, and older folders are removed.
A kill at any moment leaves ``checkpoint`` on a whole checkpoint, the previous or the new one.
``out/model.zip`` and ``out/replay_buffer.pkl`` are links through ``checkpoint``: the current
checkpoint's files.

Resuming (:func:`open_checkpoint`) first checks the whole checkpoint: every file's size and hash,
the model's, the state's and the buffer's step against the manifest, the evaluation log against
the evaluation history; a mismatch is refused with one line naming the file, before anything in
``out/`` changes. A resumed run continues exactly as the uninterrupted run would (same updates,
same episodes, same evaluations), up to float non-associativity across machines.

Fault injection, for the tests: with ``PRODVI_FAULT_KILL_AT=<boundary>@<k>`` in the environment,
the process SIGKILLs itself at ``<boundary>`` of its ``k``-th checkpoint save (:data:`BOUNDARIES`).
"""

from __future__ import annotations

import hashlib
import json
import os
import secrets
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sb3_prodvi.experiments.run.atomic import atomic_write, fsync_dir, fsync_file

MODEL, BUFFER, EVALUATIONS, STATE = "model.zip", "replay_buffer.pkl", "evaluations.npz", "run_state.pkl"
MANIFEST, CURRENT, FOLDERS = "manifest.json", "checkpoint", "checkpoints"
LINKED = (MODEL, BUFFER)  # out/<name> -> checkpoint/<name>
EVAL_SCRATCH = ".eval_tmp"  # EvalCallback's own (non-atomic) writes go here, then are renamed
#: where a save can be cut: after each file of the new folder, after its manifest, after the switch
BOUNDARIES = ("start", *(f"wrote:{n}" for n in (BUFFER, STATE, MODEL, EVALUATIONS, MANIFEST)), "switched", "cleaned")
_saves = 0


class CheckpointError(ValueError):
    """A checkpoint that cannot be resumed; the message names the file and what is wrong."""


def _boundary(name: str) -> None:
    spec = os.environ.get("PRODVI_FAULT_KILL_AT")
    if spec and spec == f"{name}@{_saves}":
        import signal

        os.kill(os.getpid(), signal.SIGKILL)


def file_sha256(path: Path) -> str:
    """The sha256 of a file's bytes, as the manifest records it."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def has_checkpoint(out: Path) -> bool:
    """``out`` holds a checkpoint to resume (not checked: see :func:`open_checkpoint`), or a
    checkpoint folder without its link (then resuming says so; it is never deleted as unstarted)."""
    return (Path(out) / CURRENT / MANIFEST).is_file() or bool(_orphan_checkpoints(Path(out)))


def _orphan_checkpoints(out: Path) -> list[Path]:
    """Checkpoint folders with a manifest, whatever the link says (newest step last)."""
    return sorted(p.parent for p in (out / FOLDERS).glob(f"step-*/{MANIFEST}")) if (out / FOLDERS).is_dir() else []


def _identity(out: Path) -> dict[str, Any]:
    """What ties a checkpoint to its run: ``config.json``'s env, algorithm and seed."""
    try:
        config = json.loads((out / "config.json").read_text())
    except (OSError, ValueError):
        return {}
    return {k: config.get(k) for k in ("env_id", "algo", "seed")} if isinstance(config, dict) else {}


def save_checkpoint(model: Any, out: Path, eval_env: Any = None) -> Path:
    """Write a new checkpoint folder and switch ``out/checkpoint`` to it (see the module docstring)."""
    import cloudpickle

    from sb3_prodvi.experiments.run.state import capture_rng, capture_vec_env

    global _saves
    _saves += 1
    _boundary("start")
    step = int(model.num_timesteps)
    root = out / FOLDERS
    root.mkdir(exist_ok=True)
    folder = root / f"step-{step:09d}-{secrets.token_hex(4)}"
    folder.mkdir()
    state = {
        "num_timesteps": step,
        "rng": capture_rng(model),
        "env": capture_vec_env(model.env),
        "eval_env": None if eval_env is None else capture_vec_env(eval_env),
    }
    writers: dict[str, Callable[[Path], Any]] = {
        BUFFER: model.save_replay_buffer,
        STATE: lambda p: p.write_bytes(cloudpickle.dumps(state)),
        MODEL: model.save,
        EVALUATIONS: lambda p: (
            shutil.copyfile(out / EVALUATIONS, p) if (out / EVALUATIONS).is_file() else write_evaluations_npz(p, [], [], [])
        ),
    }
    files = {}
    for name, write in writers.items():
        write(folder / name)
        fsync_file(folder / name)
        files[name] = {"bytes": (folder / name).stat().st_size, "sha256": file_sha256(folder / name)}
        _boundary(f"wrote:{name}")
    manifest = {"step": step, "buffer_size": int(model.replay_buffer.size()), "run": _identity(out), "files": files}
    (folder / MANIFEST).write_text(json.dumps(manifest, indent=2))
    fsync_file(folder / MANIFEST)
    fsync_dir(folder)
    _boundary(f"wrote:{MANIFEST}")
    fsync_dir(root)  # the new folder's entry is on disk before the link names it
    link = out / f".{CURRENT}.tmp"
    if os.path.lexists(link):
        link.unlink()
    os.symlink(Path(FOLDERS) / folder.name, link)
    os.replace(link, out / CURRENT)  # the commit point
    fsync_dir(out)
    _boundary("switched")
    remove_stale(out)
    _boundary("cleaned")
    return folder


def remove_stale(out: Path) -> None:
    """Remove checkpoint folders other than the current one and leftover temporary files, and
    make the ``out/model.zip`` / ``out/replay_buffer.pkl`` links."""
    current = (out / CURRENT).resolve() if os.path.lexists(out / CURRENT) else None
    if (out / FOLDERS).is_dir():
        for folder in (out / FOLDERS).iterdir():
            if folder.resolve() != current:
                shutil.rmtree(folder, ignore_errors=True) if folder.is_dir() else folder.unlink()
    for tmp in out.glob(".*.tmp"):
        tmp.unlink(missing_ok=True) if not tmp.is_dir() else shutil.rmtree(tmp, ignore_errors=True)
    if current is not None:
        for name in LINKED:
            if not os.path.lexists(out / name):
                os.symlink(Path(CURRENT) / name, out / name)


def write_evaluations_npz(path: Path, timesteps: list, results: list, ep_lengths: list) -> None:
    """``evaluations.npz`` as SB3's ``EvalCallback`` writes it, from an evaluation history."""
    with path.open("wb") as f:  # a file object: np.savez adds no .npz suffix
        np.savez(
            f,
            timesteps=np.asarray(timesteps, dtype=np.int64),
            results=np.asarray(results, dtype=np.float64),
            ep_lengths=np.asarray(ep_lengths, dtype=np.int64),
        )


@dataclass(frozen=True)
class Checkpoint:
    """A checked checkpoint of ``out``: its step and folder (from :func:`open_checkpoint`)."""

    out: Path
    folder: Path
    step: int
    eval_timesteps: tuple[int, ...]

    def path(self, name: str) -> Path:
        return self.folder / name


def open_checkpoint(out: Path) -> Checkpoint:
    """The current checkpoint of ``out``, checked whole before anything is loaded or changed.

    :raises CheckpointError: one line naming the damaged or disagreeing file.
    """
    out = Path(out)
    link = out / CURRENT
    if os.path.lexists(link) and not link.is_symlink():
        raise CheckpointError(
            f"{link}: a folder, not the link to checkpoints/<step>/ (the run folder was copied "
            "with its links followed?): copy it again keeping links (cp -a, rsync -l)"
        )
    if not os.path.lexists(link) and _orphan_checkpoints(out):
        newest = _orphan_checkpoints(out)[-1]
        raise CheckpointError(
            f"{link}: missing, but {newest} holds a checkpoint (the link was lost in a copy?): "
            f"restore it with ln -s {FOLDERS}/{newest.name} {link}"
        )
    if not os.path.lexists(link):
        if (out / MODEL).is_file() and not (out / MODEL).is_symlink():
            raise CheckpointError(
                f"{out / MODEL}: a checkpoint of an older layout (files renamed one by one, no "
                "manifest), which cannot be checked whole; start the run again in a new --out"
            )
        raise CheckpointError(
            f"{out} holds no checkpoint yet (the run stopped before its first one): "
            "pass --restart to start it again from step 0"
        )
    folder = link.resolve()
    try:
        manifest = json.loads((folder / MANIFEST).read_text())
        step, files = int(manifest["step"]), dict(manifest["files"])
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise CheckpointError(f"{folder / MANIFEST}: damaged or missing ({type(err).__name__}: {err})") from None
    for name in (BUFFER, STATE, MODEL, EVALUATIONS):
        path = folder / name
        if name not in files or not path.is_file():
            raise CheckpointError(f"{path}: missing from the checkpoint")
        if path.stat().st_size != files[name]["bytes"] or file_sha256(path) != files[name]["sha256"]:
            raise CheckpointError(f"{path}: damaged (its size or sha256 differs from {MANIFEST})")

    saved_run, this_run = manifest.get("run") or {}, _identity(out)
    if saved_run and this_run and saved_run != this_run:
        raise CheckpointError(
            f"{folder / MANIFEST}: a checkpoint of another run ({saved_run}), not of this folder's config.json ({this_run})"
        )

    timesteps = _loaded_files_agree(folder, manifest, step)
    if any(t > step for t in timesteps):
        raise CheckpointError(f"{folder / EVALUATIONS}: evaluations after the checkpoint's step {step}")
    from sb3_prodvi.experiments.run.log import EVALUATIONS_LOG, read_evaluations

    try:
        logged = tuple(r["step"] for r in read_evaluations(out) if r["step"] <= step)
    except ValueError as err:  # names the file and line
        raise CheckpointError(str(err)) from None
    if logged != timesteps:
        raise CheckpointError(
            f"{out / EVALUATIONS_LOG}: evaluations at steps {list(logged)} up to step {step}, "
            f"but the checkpoint's history has {list(timesteps)}"
        )
    return Checkpoint(out=out, folder=folder, step=step, eval_timesteps=timesteps)


def _loaded_files_agree(folder: Path, manifest: dict[str, Any], step: int) -> tuple[int, ...]:
    """Load model data, state, buffer and evaluations of a checkpoint folder whose hashes matched;
    check they agree with the manifest's ``step``; return the evaluation timesteps."""
    import pickle

    from stable_baselines3.common.save_util import load_from_pkl, load_from_zip_file

    def agree(name: str, what: str, got: Any, want: Any) -> None:
        if got != want:
            raise CheckpointError(f"{folder / name}: {what} {got}, but {MANIFEST} says {want}")

    try:
        data, _, _ = load_from_zip_file(folder / MODEL, load_data=True, device="cpu")
        if data is None:
            raise CheckpointError(f"{folder / MODEL}: holds no model data")
        agree(MODEL, "step", int(data["num_timesteps"]), step)
        state = pickle.loads((folder / STATE).read_bytes())
        agree(STATE, "step", int(state["num_timesteps"]), step)
        buffer = load_from_pkl(folder / BUFFER)
        agree(BUFFER, "transitions", int(buffer.size()), min(step, int(buffer.buffer_size)))
        agree(BUFFER, "transitions", int(buffer.size()), int(manifest.get("buffer_size", buffer.size())))
        with np.load(folder / EVALUATIONS) as npz:
            return tuple(int(t) for t in npz["timesteps"])
    except CheckpointError:
        raise
    except Exception as err:  # a file that hashes right but does not load: written by another version
        raise CheckpointError(f"{folder}: a file does not load ({type(err).__name__}: {err})") from None


def restore_run_state(checkpoint: Checkpoint, model: Any, eval_env: Any = None) -> bool:
    """Put the checkpoint's random streams and env states back (after loading model and buffer).

    False when the training env's state was not captured (``SubprocVecEnv``): the caller reseeds."""
    import pickle

    from sb3_prodvi.experiments.run.state import restore_rng, restore_vec_env

    state = pickle.loads(checkpoint.path(STATE).read_bytes())
    restored = restore_vec_env(model.env, state["env"])
    if eval_env is not None and state["eval_env"] is not None:
        restore_vec_env(eval_env, state["eval_env"])
    restore_rng(state["rng"], model)  # the global streams and the model's own (common/streams.py)
    return restored


def check_out_dir(out: Path | None, resume: bool) -> None:
    """Refuse to overwrite a non-empty ``out`` without ``resume``, and ``resume`` without a saved run."""
    if out is not None and out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} is a file, not a folder")
    if not resume:
        if out is not None and out.is_dir() and any(out.iterdir()):
            raise ValueError(
                f"--out {out} is not empty; pass --resume to continue the run saved there, or choose a new folder"
            )
        return
    if out is None:
        raise ValueError("--resume needs --out, the folder of the run to continue")
    if not (out / "config.json").is_file():
        raise ValueError(f"--resume: {out} holds no resumable run (missing config.json)")


def clear_unstarted_run(out: Path | None) -> None:
    """Empty ``out`` for ``--restart``: a run that stopped before its first checkpoint (its config,
    logs and monitor csvs go; nothing of them could be resumed). A checkpointed run is refused."""
    if out is None:
        raise ValueError("--restart needs --out, the folder of the run to start again")
    if not out.is_dir():
        return
    if os.path.lexists(out / CURRENT) or (out / MODEL).exists() or _orphan_checkpoints(out):
        raise ValueError(
            f"--restart: {out} holds a checkpoint; --resume continues it (to discard it, delete the folder yourself)"
        )
    if any(out.iterdir()) and not (out / "config.json").is_file():
        raise ValueError(f"--restart: {out} holds no run (no config.json): not emptying it")
    for path in out.iterdir():
        shutil.rmtree(path) if path.is_dir() and not path.is_symlink() else path.unlink()


def restore_evaluations(callback: Any, checkpoint: Checkpoint) -> None:
    """Refill an ``EvalCallback``'s history from the checkpoint's ``evaluations.npz``, put that
    history back as ``out/evaluations.npz`` and drop the lines of ``evaluations.jsonl`` after it."""
    from sb3_prodvi.experiments.run.log import trim_evaluations

    out = checkpoint.out
    trim_evaluations(out, checkpoint.step)
    atomic_write(out / EVALUATIONS, lambda tmp: shutil.copyfile(checkpoint.path(EVALUATIONS), tmp))
    with np.load(checkpoint.path(EVALUATIONS)) as data:
        callback.evaluations_timesteps = [int(x) for x in data["timesteps"]]
        callback.evaluations_results = [list(map(float, r)) for r in data["results"]]
        callback.evaluations_length = [list(map(int, r)) for r in data["ep_lengths"]]
        if "successes" in data:
            callback.evaluations_successes = [list(r) for r in data["successes"]]
    if callback.evaluations_results:
        callback.best_mean_reward = max(float(np.mean(r)) for r in callback.evaluations_results)
        callback.last_mean_reward = float(np.mean(callback.evaluations_results[-1]))
