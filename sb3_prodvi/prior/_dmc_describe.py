"""DMControl part of the environment descriptions (dog and humanoid domains, others generic).

Flattening convention (shared with the DMC env wrapper): the observation is the
concatenation of the dm_control observation ``OrderedDict`` values **in the dict's key
order**, each value converted with ``np.asarray(v, dtype=float).ravel()`` (C order; a scalar
such as humanoid's ``head_height`` becomes one element).

Labels are built from the physics model (joint, body, sensor and actuator names and the
sensor dimensions) following what each observation key returns in ``dm_control.suite``.
"""

from __future__ import annotations

import re

import numpy as np

from sb3_prodvi.hyperparams import DMC
from sb3_prodvi.prior import _mj_format as fmt
from sb3_prodvi.prior._class_text import EnvDescription, finish_description

_DEFAULT_TASK = {"dog": "run", "humanoid": "run"}
_DOMAIN_TEXT = {
    "dog": (
        "The DeepMind Control Suite dog domain: a realistically modelled quadruped (a Pharaoh "
        "dog) with a free-floating torso, a spine of lumbar, cervical (neck) and caudal (tail) "
        "vertebrae, and four legs, driven by position-free torque-like actuators with first-order "
        "activation dynamics. Tasks (stand, walk, trot, run, fetch) share these dynamics and differ "
        "only in the reward: standing tall and upright, then moving forward at increasing speed."
    ),
    "humanoid": (
        "The DeepMind Control Suite humanoid domain: a 21-joint 3D humanoid (abdomen, hips, knees, "
        "ankles, shoulders, elbows) with a free-floating torso, driven by torque motors. Tasks "
        "(stand, walk, run) share these dynamics and differ only in the reward: keep the head high "
        "and the torso upright, and move the centre of mass horizontally at a target speed."
    ),
}
_XYZ = ("x", "y", "z")


def parse_dmc_id(env_id: str) -> tuple[str, str | None] | None:
    """(domain, task or None) for 'dog', 'humanoid', 'dog-run', 'dm_control/dog-run-v0'; else None."""
    if env_id in _DEFAULT_TASK:
        return env_id, None
    match = re.fullmatch(r"(?:dm_control/)?([a-z_]+)-([a-z_]+?)(?:-v\d+)?", env_id)
    if match is None:
        return None
    domain, task = match.groups()
    if env_id.startswith("dm_control/") or domain in _DEFAULT_TASK:
        return domain, task
    return None


def dmc_domain(env_id: str) -> str | None:
    """The DMC domain of an id ('dog' for 'dm_control/dog-run-v0'), None for non-DMC ids."""
    parsed = parse_dmc_id(env_id)
    return parsed[0] if parsed else None


def _names(model, kind: str, ids) -> list[str]:
    return [model.id2name(int(i), kind) for i in ids]


def _sensor_labels(model, sensor_names, what: str = "sensor") -> list[str]:
    """One label per sensordata element of the named sensors (3-axis sensors get x/y/z)."""
    import mujoco

    labels = []
    for s in sensor_names:
        sid = model.name2id(s, "sensor")
        kind = mujoco.mjtSensor(int(model.sensor_type[sid])).name.removeprefix("mjSENS_").lower()
        dim = int(model.sensor_dim[sid])
        axes = _XYZ if dim == 3 else [str(i) for i in range(dim)]
        labels += [f"{what} '{s}' ({kind}){' ' + ax if dim > 1 else ''}" for ax in axes[:dim]]
    return labels


def _hinge_joints(model) -> list[str]:
    return _names(model, "joint", np.flatnonzero(model.jnt_type == 3))


def _dof_labels(model, dofs, what: str) -> list[str]:
    """Per-dof labels; a free joint's 6 dofs are linear x/y/z then angular x/y/z."""
    labels = []
    for d in dofs:
        j = int(model.dof_jntid[d])
        jname = model.id2name(j, "joint")
        if model.jnt_type[j] == 0:  # free joint
            k = int(d - model.jnt_dofadr[j])
            comp = ("linear velocity " if k < 3 else "angular velocity (local frame) ") + _XYZ[k % 3]
            labels.append(f"{what} of free joint '{jname}': {comp}")
        else:
            labels.append(f"{what} of joint '{jname}'")
    return labels


# observation keys whose labels do not depend on the model
_FIXED_LABELS: dict[str, list[str]] = {
    "torso_pelvis_height": ["height (world z) of body 'torso' (m)", "height (world z) of body 'pelvis' (m)"],
    "z_projection": [
        f"world-z axis component {c} of the frame of body '{b}'"
        for b in ("skull", "torso", "pelvis")
        for c in ("zx", "zy", "zz")
    ],
    "torso_com_velocity": [f"torso linear velocity (sensor 'torso_linvel') in the torso frame, {a} (m/s)" for a in _XYZ],
    "ball_state": (
        [f"ball position relative to the head, head frame {a} (m)" for a in _XYZ]
        + [f"ball velocity relative to the head, head frame {a} (m/s)" for a in _XYZ]
    ),
    "target_position": [f"target position relative to the head, head frame {a} (m)" for a in _XYZ],
    "head_height": ["height (world z) of body 'head' (m)"],
    "extremities": [
        f"position of body '{side}{limb}' relative to the torso, torso frame {a} (m)"
        for side in ("left_", "right_")
        for limb in ("hand", "foot")
        for a in _XYZ
    ],
    "torso_vertical": [f"world-z axis component {c} of the frame of body 'torso'" for c in ("zx", "zy", "zz")],
    "com_velocity": [f"centre-of-mass linear velocity (sensor 'torso_subtreelinvel'), world {a} (m/s)" for a in _XYZ],
}

# observation keys that concatenate named sensors
_SENSOR_KEYS: dict[str, list[str]] = {
    "inertial_sensors": ["accelerometer", "velocimeter", "gyro"],
    "foot_forces": ["foot_L", "foot_R", "hand_L", "hand_R"],
    "touch_sensors": ["palm_L", "palm_R", "sole_L", "sole_R"],
}


def _labels_for_key(domain: str, key: str, physics, size: int) -> list[str]:
    """Labels of one observation key, following the dm_control.suite source of that key."""
    m = physics.model
    if key in _FIXED_LABELS:
        return list(_FIXED_LABELS[key])
    if key in _SENSOR_KEYS:
        return _sensor_labels(m, _SENSOR_KEYS[key])
    if key == "joint_angles":
        joints = _hinge_joints(m) if domain == "dog" else _names(m, "joint", range(1, m.njnt))
        return [f"angle of hinge joint '{j}' (rad)" for j in joints]
    if key in ("joint_velocites", "joint_velocities"):  # dog's key is misspelled upstream
        return [f"angular velocity of hinge joint '{j}' (rad/s)" for j in _hinge_joints(m)]
    if key == "actuator_state":
        owner = {int(m.actuator_actadr[a]): m.id2name(a, "actuator") for a in range(m.nu) if m.actuator_actadr[a] >= 0}
        return [f"activation state of actuator '{owner.get(i, i)}'" for i in range(m.na)]
    if key == "velocity" and size == m.nv:
        return _dof_labels(m, range(m.nv), "velocity")
    if key == "position" and size == m.nq:
        return [f"qpos[{i}]" for i in range(m.nq)]
    return [f"{key}[{i}]" for i in range(size)]


def describe_dmc(env_id: str) -> EnvDescription:
    """The :class:`~sb3_prodvi.prior.describe.EnvDescription` of a DMC domain or task id."""
    from dm_control import suite

    parsed = parse_dmc_id(env_id)
    if parsed is None:
        raise ValueError(f"{env_id!r} is not a DMControl domain or task id (e.g. 'dog', 'dog-run', 'dm_control/dog-run-v0')")
    domain, task = parsed
    task = task or _DEFAULT_TASK.get(domain)
    try:
        env = suite.load(domain, task)
    except ValueError as exc:
        raise ValueError(f"unknown DMControl domain/task {domain!r}/{task!r} (from {env_id!r}): {exc}") from exc
    physics, model = env.physics, env.physics.model
    obs_labels: list[str] = []
    for key, spec in env.observation_spec().items():
        size = int(np.prod(spec.shape))
        labels = _labels_for_key(domain, key, physics, size)
        if len(labels) != size:
            raise ValueError(f"{domain}: {len(labels)} labels for observation key {key!r} of size {size}")
        obs_labels += [f"{label} [{key}]" for label in labels]
    spec = env.action_spec()
    low = np.broadcast_to(spec.minimum, spec.shape).reshape(-1)
    high = np.broadcast_to(spec.maximum, spec.shape).reshape(-1)
    act_names = _names(model, "actuator", range(model.nu))
    if len(act_names) != low.size:
        raise ValueError(f"{domain}: {len(act_names)} actuators but action dimension {low.size}")
    raw = model.ptr if hasattr(model, "ptr") else model
    act_labels = [
        f"control of actuator '{n}' driving {fmt.actuator_target(raw, a)} "
        f"(gain {fmt.num(model.actuator_gainprm[a][0])}, gear {fmt.num(model.actuator_gear[a][0])}), "
        f"control range [{fmt.num(lo)}, {fmt.num(hi)}]"
        for a, (n, lo, hi) in enumerate(zip(act_names, low, high, strict=True))
    ]
    timestep, control_dt = physics.timestep(), env.control_timestep()
    n_sub = round(control_dt / timestep)
    description = _DOMAIN_TEXT.get(domain, f"The DeepMind Control Suite {domain} domain.")
    description += (
        f"\n\nOne agent step applies the action for {DMC.action_repeat} control steps (action repeat), "
        f"each of {n_sub} physics steps, so one step of do_simulation covers "
        f"{fmt.num(control_dt * DMC.action_repeat)} s. The observation is the dm_control observation "
        "dictionary flattened in key order (each entry in C order); the key of each dimension is "
        "given in brackets."
    )
    obs_space = f"Box(-inf, inf, ({len(obs_labels)},))"
    init = [
        f"self.timestep = {fmt.num(timestep)}  # physics step (s)",
        f"self.frame_skip = {n_sub}  # physics steps per control step",
        f"self.action_repeat = {DMC.action_repeat}  # control steps per agent step",
        f"self.dt = {fmt.num(control_dt * DMC.action_repeat)}  # seconds per agent step",
    ]
    init += fmt.model_init_lines(raw)
    class_name = "".join(p.capitalize() for p in domain.split("_")) + "Domain"
    return finish_description(env_id, domain, class_name, description, obs_space, obs_labels, act_labels, low, high, init)
