"""The part of a run's state that SB3's ``save`` leaves out: random streams and the envs.

A checkpoint (see :mod:`sb3_prodvi.experiments.run.checkpoint`) holds the model (with ``_last_obs``, the normaliser
statistics, the action space and its RNG) and the replay buffer (with LAP priorities). For a
resumed run to continue *exactly* as the uninterrupted one would, it also needs:

* the model's own random streams (replay sampling, exploration noise, TD3 target noise:
  :class:`~sb3_prodvi.common.streams.RandomStreams`; the model zip holds them too, the run state
  is put back last so a checkpoint's streams are the run's whatever ``load`` did);
* the global random streams: torch (CPU and CUDA; SAC's action sampling draws from it), numpy's
  global generator and Python's ``random``;
* the training and evaluation envs mid-episode: every wrapper layer's attributes (the MuJoCo
  ``MjData``, ``TimeLimit``'s step count, the env's ``np_random``, ``Monitor``'s episode counters,
  NormMethod's running episode, DMControl's physics and task RNG). They are captured
  generically: the ``vars()`` of each layer of each ``DummyVecEnv`` sub-env and of each
  ``VecEnvWrapper``, without the links between layers and the open monitor file, pickled with
  cloudpickle, and restored into the layers of freshly built envs of the same stack.

``SubprocVecEnv`` sub-envs live in other processes: their state is not captured (a resumed run
then restarts their episodes).
"""

from __future__ import annotations

import random
from typing import Any

import numpy as np
import torch as th

__all__ = ["capture_rng", "capture_vec_env", "restore_rng", "restore_vec_env"]

# links between layers (rebuilt by make_env), open files, class-level attribute caches
_SKIP = frozenset({"env", "venv", "envs", "results_writer", "class_attributes"})


def capture_rng(model: Any = None) -> dict[str, Any]:
    """The global random streams' states and, given a model, its own ``random_streams``."""
    state: dict[str, Any] = {"torch": th.get_rng_state(), "numpy": np.random.get_state(), "python": random.getstate()}
    if th.cuda.is_available():
        state["cuda"] = th.cuda.get_rng_state_all()
    if getattr(model, "random_streams", None) is not None:
        state["model"] = model.random_streams.state()
    return state


def restore_rng(state: dict[str, Any], model: Any = None) -> None:
    """Put :func:`capture_rng`'s states back (the model's streams into ``model``, when both have them)."""
    th.set_rng_state(state["torch"])
    np.random.set_state(state["numpy"])
    random.setstate(state["python"])
    if "cuda" in state and th.cuda.is_available():
        th.cuda.set_rng_state_all(state["cuda"])
    if "model" in state and getattr(model, "random_streams", None) is not None:
        model.random_streams.set_state(state["model"])


def _env_layers(env: Any) -> list[Any]:
    layers = [env]
    while hasattr(layers[-1], "env") and layers[-1].env is not layers[-1]:
        layers.append(layers[-1].env)
    return layers


def _vec_layers(venv: Any) -> list[Any]:
    layers = [venv]
    while hasattr(layers[-1], "venv"):
        layers.append(layers[-1].venv)
    return layers


def _state(obj: Any) -> dict[str, Any]:
    return {k: v for k, v in vars(obj).items() if k not in _SKIP}


def capture_vec_env(venv: Any) -> dict[str, Any] | None:
    """Every layer's attributes of ``venv`` (see the module docstring); ``None`` if its sub-envs
    are not in this process."""
    layers = _vec_layers(venv)
    base = layers[-1]
    if not hasattr(base, "envs"):
        return None
    return {
        "vec": [(_kinds(x), _state(x)) for x in layers],
        "envs": [[(_kinds(x), _state(x)) for x in _env_layers(e)] for e in base.envs],
    }


def _kinds(obj: Any) -> list[str]:
    """The class names of ``obj``'s MRO: a layer matches a saved one of a subclass or base class
    (rl-zoo3, once imported, replaces gymnasium's TimeLimit with its PatchedTimeLimit subclass)."""
    return [c.__name__ for c in type(obj).__mro__ if c is not object]


def restore_vec_env(venv: Any, state: dict[str, Any] | None) -> bool:
    """Put a captured state into ``venv``, a fresh env built the same way; False if there was none."""
    if state is None:
        return False
    layers = _vec_layers(venv)
    _restore_layers(layers, state["vec"], "vec env")
    envs = layers[-1].envs
    if len(envs) != len(state["envs"]):
        raise ValueError(f"the saved env state has {len(state['envs'])} sub-envs, this env {len(envs)}")
    for env, saved in zip(envs, state["envs"], strict=True):
        _restore_layers(_env_layers(env), saved, "env")
    return True


def _restore_layers(layers: list[Any], saved: list[tuple[list[str], dict[str, Any]]], what: str) -> None:
    def same(layer: Any, kinds: list[str]) -> bool:
        return type(layer).__name__ in kinds or kinds[0] in _kinds(layer)

    if len(layers) != len(saved) or not all(same(x, kinds) for x, (kinds, _) in zip(layers, saved, strict=True)):
        raise ValueError(
            f"the saved {what} state is of a different wrapper stack: {[k[0] for k, _ in saved]} vs "
            f"{[type(x).__name__ for x in layers]}"
        )
    for layer, (_, attrs) in zip(layers, saved, strict=True):
        layer.__dict__.update(attrs)
