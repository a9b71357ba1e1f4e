"""Environment -> Python-class description (the first ProDVI stage, docs/method.rst, 'Prior generation', item 1).

The description is the source of a Python class whose docstring explains the environment,
its action space and its observation space dimension by dimension, whose ``__init__`` holds
configuration variables (timestep, frame skip, gravity, bodies, joints, actuators) and whose
``do_simulation(self, observation, action)`` is left unimplemented for the LLM.

Three sources, all deterministic (same installed versions -> byte-identical text):

* Gymnasium MuJoCo v5 (Ant, HalfCheetah, Hopper, Humanoid, Walker2d): numbers from the loaded
  ``MjModel``; qpos/qvel labels from the tables in the env class docstring; the extra parts
  (``cinert``, ``cvel``, ``qfrc_actuator``, ``cfrc_ext``) labelled from the model's bodies/dofs.
* DMControl domains (``dog``, ``humanoid``, or task ids such as ``dm_control/dog-run-v0``):
  see :mod:`sb3_prodvi.prior._dmc_describe`.
* Any other ``gymnasium.make``-able env with Box spaces: ``obs[i]`` / ``action[j]`` labels plus
  the user's ``extra_text``.

No torch is imported here (``prior/`` must work without the RL stack).
"""

from __future__ import annotations

import math
import re
import textwrap
from typing import TYPE_CHECKING, Any

import numpy as np

from sb3_prodvi import registry
from sb3_prodvi.prior import _dmc_describe
from sb3_prodvi.prior import _mj_format as fmt
from sb3_prodvi.prior._class_text import EnvDescription, compose_docstring, finish_description, render_class

if TYPE_CHECKING:
    from gymnasium.spaces import Box

__all__ = [
    "EnvDescription",
    "compose_docstring",
    "describe",
    "describe_env",
    "gym_mujoco_base",
    "register_env_source",
    "render_class",
]

GYM_MUJOCO_ENVS = tuple(env_id.removesuffix("-v5") for env_id in registry.task_ids(describer="gym_mujoco"))

# facts of the v5 observation that the docstring tables do not state
_GYM_NOTES = {
    "Hopper": "In the observation the velocities (qvel) are clipped to [-10, 10].",
    "Walker2d": "In the observation the velocities (qvel) are clipped to [-10, 10].",
}


# ----------------------------------------------------------------------------- Gymnasium MuJoCo


def _doc_sections(doc: str) -> dict[str, str]:
    """Split a Gymnasium docstring into its ``## Heading`` sections."""
    doc = textwrap.dedent(doc)
    sections: dict[str, list[str]] = {}
    name = None
    for line in doc.splitlines():
        match = re.match(r"^##\s+(.+?)\s*$", line)
        if match:
            name = match.group(1)
            sections[name] = []
        elif name is not None:
            sections[name].append(line)
    return {k: "\n".join(v).strip() for k, v in sections.items()}


def _table_rows(section: str) -> list[list[str]]:
    """Markdown table rows whose first cell is an integer (the ``Num`` column)."""
    rows = []
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if line.strip().startswith("|") and cells and cells[0].isdigit():
            rows.append(cells)
    return rows


def _row_label(cells: list[str], name: str | None = None) -> str:
    """'<meaning> (name: <xml name>, joint: <type>, unit: <unit>)' from a 7-column doc row."""
    meaning, joint, unit = cells[1], cells[5], cells[6]
    return f"{meaning} (name: {name or cells[4]}, joint: {joint}, unit: {unit})"


def _gym_extra_labels(part: str, model, size: int) -> list[str]:
    """Labels of the model-derived observation parts, from MuJoCo's own array layouts."""
    import mujoco

    bodies = [fmt.body_name(model, b) for b in range(1, model.nbody)]
    if part in ("cfrc_ext", "cvel"):
        # MuJoCo spatial vectors put the rotational half first: (torque|angular, force|linear)
        comps = (
            ["torque x", "torque y", "torque z", "force x", "force y", "force z"]
            if part == "cfrc_ext"
            else [
                "angular velocity x",
                "angular velocity y",
                "angular velocity z",
                "linear velocity x",
                "linear velocity y",
                "linear velocity z",
            ]
        )
        what = "com-based external (contact) force" if part == "cfrc_ext" else "com-based velocity"
        labels = [f"{what} of body '{b}': {c} ({part})" for b in bodies for c in comps]
    elif part == "cinert":
        comps = [
            "inertia xx",
            "inertia yy",
            "inertia zz",
            "inertia xy",
            "inertia xz",
            "inertia yz",
            "mass*com offset x",
            "mass*com offset y",
            "mass*com offset z",
            "mass",
        ]
        labels = [f"com-based inertia of body '{b}': {c} (cinert)" for b in bodies for c in comps]
    elif part == "qfrc_actuator":
        dof_joint = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, int(j)) for j in model.dof_jntid]
        labels = [f"actuator generalized force on dof of joint '{j}' (qfrc_actuator)" for j in dof_joint[-size:]]
    else:
        labels = [f"{part}[{i}]" for i in range(size)]
    if len(labels) != size:
        raise ValueError(f"cannot label observation part {part!r}: {len(labels)} labels for {size} dims")
    return labels


def _box(env_id: str, what: str, space: object) -> Box:
    """``space`` if it is a Box, else a ValueError naming ``what`` (observation or action)."""
    from gymnasium.spaces import Box

    if not isinstance(space, Box):
        raise ValueError(f"{env_id}: {what} space is {space}, but ProDVI needs Box spaces")
    return space


def _describe_gym_mujoco(env_id: str, base: str) -> EnvDescription:
    import gymnasium as gym
    import mujoco

    env = gym.make(env_id)
    try:
        # a Gymnasium MujocoEnv subclass: model, frame_skip, dt and observation_structure are its own
        u: Any = env.unwrapped
        obs_space, act_space = _box(env_id, "observation", env.observation_space), _box(env_id, "action", env.action_space)
        sections = _doc_sections(type(u).__doc__ or "")
        obs_rows = _table_rows(sections.get("Observation Space", ""))
        act_rows = _table_rows(sections.get("Action Space", ""))
        structure = dict(u.observation_structure)
        n_posvel = structure["qpos"] + structure["qvel"]
        if len(obs_rows) != n_posvel:
            raise ValueError(f"{env_id}: docstring table has {len(obs_rows)} rows, qpos+qvel is {n_posvel}")
        obs_labels = [_row_label(r) for r in obs_rows]
        for part, size in structure.items():
            if part not in ("skipped_qpos", "qpos", "qvel") and size:
                obs_labels += _gym_extra_labels(part, u.model, size)
        obs_dim = int(np.prod(obs_space.shape))
        if len(obs_labels) != obs_dim:  # every dimension must be labelled (an explicit check, not an assert)
            raise RuntimeError(f"{env_id}: built {len(obs_labels)} observation labels for {obs_dim} dimensions")
        model = u.model
        low, high = act_space.low, act_space.high
        if len(act_rows) != model.nu:
            raise ValueError(f"{env_id}: docstring action table has {len(act_rows)} rows, model has {model.nu}")
        # the joint each actuator drives comes from the model (the doc tables have typos, e.g. Ant's "angle_4")
        act_joints = [
            mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, int(model.actuator_trnid[a][0])) for a in range(model.nu)
        ]
        act_labels = [
            f"{_row_label(r, j)}, control range [{fmt.num(lo)}, {fmt.num(hi)}]"
            for r, j, lo, hi in zip(act_rows, act_joints, low, high, strict=True)
        ]
        description = sections.get("Description", "")
        if base in _GYM_NOTES:
            description += "\n\n" + _GYM_NOTES[base]
        excluded = structure.get("skipped_qpos", 0)
        entries = "entry" if excluded == 1 else f"{excluded} entries"  # of qpos
        description += (
            f"\n\nAs by default, the observation leaves out the global horizontal position "
            f"of the robot (the first {entries} of qpos)."
        )
        obs_space_text = f"Box(-inf, inf, ({obs_dim},))"
        init = [
            f"self.timestep = {fmt.num(model.opt.timestep)}",
            f"self.frame_skip = {int(u.frame_skip)}",
            f"self.dt = {fmt.num(u.dt)}  # seconds per environment step = timestep * frame_skip",
        ]
        init += fmt.model_init_lines(model)
        return finish_description(env_id, env_id, base, description, obs_space_text, obs_labels, act_labels, low, high, init)
    finally:
        env.close()


# ----------------------------------------------------------------------------- generic Box env


def _class_name(env_id: str) -> str:
    stem = re.sub(r"-v\d+$", "", env_id.split("/")[-1])
    name = "".join(p[:1].upper() + p[1:] for p in re.split(r"[^0-9A-Za-z]+", stem) if p)
    return name if name and not name[0].isdigit() else f"Env{name}"


def _describe_generic(env_id: str, extra_text: str | None) -> EnvDescription:
    import gymnasium as gym

    try:
        env = gym.make(env_id)
    except gym.error.Error as exc:
        raise ValueError(f"unknown environment id {env_id!r}: {exc}") from exc
    try:
        obs_space, act_space = _box(env_id, "observation", env.observation_space), _box(env_id, "action", env.action_space)
        o_low, o_high = obs_space.low.reshape(-1), obs_space.high.reshape(-1)
        low, high = act_space.low.reshape(-1), act_space.high.reshape(-1)
        obs_labels = [
            f"obs[{i}]" + ("" if math.isinf(a) and math.isinf(b) else f", bounds [{fmt.num(a)}, {fmt.num(b)}]")
            for i, (a, b) in enumerate(zip(o_low, o_high, strict=True))
        ]
        act_labels = [
            f"action[{j}], control range [{fmt.num(a)}, {fmt.num(b)}]" for j, (a, b) in enumerate(zip(low, high, strict=True))
        ]
        description = (extra_text or "").strip() or (
            f"The Gymnasium environment {env_id}. No further description was supplied; "
            "the meaning of each dimension is not documented here."
        )
        init = [
            f"self.observation_low = {fmt.num_list(o_low)}",
            f"self.observation_high = {fmt.num_list(o_high)}",
            f"self.action_low = {fmt.num_list(low)}",
            f"self.action_high = {fmt.num_list(high)}",
        ]
        dt = getattr(env.unwrapped, "dt", None)
        if isinstance(dt, (int, float)) and math.isfinite(dt):
            init.insert(0, f"self.dt = {fmt.num(dt)}")
        obs_text = f"Box(-inf, inf, ({len(obs_labels)},))" if obs_space.shape else "Box()"
        folder = env_id.replace("/", "_")
        return finish_description(
            env_id, folder, _class_name(env_id), description, obs_text, obs_labels, act_labels, low, high, init
        )
    finally:
        env.close()


# ----------------------------------------------------------------------------- entry points


def gym_mujoco_base(env_id: str) -> str | None:
    """'Hopper' for 'Hopper-v5' (only v5 of the five Gym MuJoCo tasks), else None."""
    match = re.fullmatch(r"(\w+)-v5", env_id)
    return match.group(1) if match and match.group(1) in GYM_MUJOCO_ENVS else None


def describe(env_id: str, extra_text: str | None = None) -> EnvDescription:
    """Build the :class:`EnvDescription` of ``env_id`` (Gym MuJoCo v5, DMC domain/task or Box env).

    ``extra_text`` is appended to the description (Gym/DMC) or is the description (other envs).
    Raises ``ValueError`` for unknown ids and non-Box spaces.
    """
    if not isinstance(env_id, str) or not env_id.strip():
        raise ValueError(f"env_id must be a non-empty string, got {env_id!r}")
    if _dmc_describe.parse_dmc_id(env_id) is not None:
        desc = _dmc_describe.describe_dmc(env_id)
    elif (base := gym_mujoco_base(env_id)) is not None:
        desc = _describe_gym_mujoco(env_id, base)
    else:
        return _describe_generic(env_id, extra_text)
    if extra_text and extra_text.strip():
        docstring = desc.docstring.replace("\n\nAction Space\n", f"\n\n{extra_text.strip()}\n\nAction Space\n", 1)
        desc = EnvDescription(
            **{**desc.__dict__, "docstring": docstring, "source": render_class(desc.class_name, docstring, desc.init_body)}
        )
    return desc


def register_env_source(env_id: str | None = None, gym_packages=(), entry_point: str | None = None) -> None:
    """Make a user environment known to ``gymnasium.make`` before it is described or trained on.

    Each of ``gym_packages`` is imported (a package registering its ids on import, as Gymnasium's
    ``--gym-packages`` convention has it); ``entry_point`` (``"module:Class"``) registers
    ``env_id`` for that class unless the id is registered already. Raises ``ImportError`` for a
    module that does not import and ``ValueError`` for a malformed entry point.
    """
    import importlib

    import gymnasium as gym

    for module in gym_packages or ():
        importlib.import_module(module)
    if entry_point:
        module, sep, attr = entry_point.partition(":")
        if not (module and sep and attr):
            raise ValueError(f"entry point must look like 'package.module:ClassName', got {entry_point!r}")
        if not hasattr(importlib.import_module(module), attr):  # fail here, clearly, not inside gymnasium.make
            raise ImportError(f"entry point {entry_point!r}: module {module!r} has no attribute {attr!r}")
        if not env_id:
            raise ValueError("an entry point needs the env id to register it under")
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=entry_point)


def describe_env(env_id: str, extra_text: str | None = None) -> str:
    """The Python-class description of ``env_id`` as source text (see :func:`describe`)."""
    return describe(env_id, extra_text).source
