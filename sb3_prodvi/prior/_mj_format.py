"""Deterministic number formatting and MjModel -> ``__init__`` lines for the descriptions.

Every float goes through :func:`num` (rounded to 6 decimals, ``-0.0`` folded to ``0.0``,
infinities as ``math.inf``) so the same model always gives byte-identical text.
"""

from __future__ import annotations

import math

DECIMALS = 6


def rounded(x) -> float:
    """``x`` as a Python float rounded to :data:`DECIMALS` decimals (``-0.0`` -> ``0.0``)."""
    value = float(x)
    if not math.isfinite(value):
        return value
    value = round(value, DECIMALS)
    return 0.0 if value == 0 else value


def num(x) -> str:
    """Python source for one number."""
    value = rounded(x)
    if math.isnan(value):
        return "math.nan"
    if math.isinf(value):
        return "math.inf" if value > 0 else "-math.inf"
    return repr(value)


def num_list(values) -> str:
    """Python source for a flat list of numbers."""
    return "[" + ", ".join(num(v) for v in values) + "]"


def _enum_name(enum_cls, value: int, prefix: str) -> str:
    """'hinge' from mujoco.mjtJoint(3) ('mjJNT_HINGE')."""
    return enum_cls(int(value)).name.removeprefix(prefix).lower()


# number of meaningful geom_size entries per geom type (MuJoCo always stores 3)
_GEOM_SIZE_LEN = {"plane": 3, "sphere": 1, "capsule": 2, "ellipsoid": 3, "cylinder": 2, "box": 3}


def body_name(model, body: int) -> str:
    """The body's name; an unnamed body is named after its first joint ('body_4(ankle_1)') or its id."""
    import mujoco

    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, int(body))
    if name:
        return name
    joints = [j for j in range(model.njnt) if int(model.jnt_bodyid[j]) == int(body)]
    if joints:
        return f"body_{int(body)}({mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, joints[0])})"
    return f"body_{int(body)}"


def actuator_target(model, actuator: int) -> str:
    """What an actuator drives: a joint name, or 'tendon <name>' / '<transmission> <id>'."""
    import mujoco

    kind, target = int(model.actuator_trntype[actuator]), int(model.actuator_trnid[actuator][0])
    if kind == mujoco.mjtTrn.mjTRN_JOINT:
        return mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, target) or f"joint_{target}"
    if kind == mujoco.mjtTrn.mjTRN_TENDON:
        return f"tendon {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_TENDON, target) or target}"
    return f"{_enum_name(mujoco.mjtTrn, kind, 'mjTRN_')} {target}"


def _dict_lines(name: str, entries: list[tuple[str, str]]) -> list[str]:
    """``self.<name> = {...}`` with one entry per line (entries are (key, value-source))."""
    if not entries:
        return [f"self.{name} = {{}}"]
    lines = [f"self.{name} = {{"]
    lines += [f"    {key!r}: {value}," for key, value in entries]
    lines.append("}")
    return lines


def model_init_lines(model) -> list[str]:
    """``__init__`` lines with gravity, bodies, joints and actuators of an ``MjModel``.

    Bodies: parent, position in the parent frame, mass, geoms (type and meaningful sizes;
    capsule/cylinder sizes are radius and half-length). Joints: type, body, range (``None``
    when unlimited), damping, stiffness, armature. Actuators: target joint, gear, control
    range, force range (when limited), gain, activation dynamics.
    """
    import mujoco

    obj = mujoco.mjtObj
    name = lambda kind, i: mujoco.mj_id2name(model, kind, int(i)) or f"{kind.name[6:].lower()}_{int(i)}"  # noqa: E731
    lines = [f"self.gravity = {num_list(model.opt.gravity)}  # m/s^2, world frame"]

    body_geoms: dict[int, list[str]] = {}
    for g in range(model.ngeom):
        gtype = _enum_name(mujoco.mjtGeom, model.geom_type[g], "mjGEOM_")
        size = model.geom_size[g][: _GEOM_SIZE_LEN.get(gtype, 0)]
        text = f"{{'type': {gtype!r}" + (f", 'size': {num_list(size)}" if len(size) else "") + "}"
        body_geoms.setdefault(int(model.geom_bodyid[g]), []).append(text)
    bodies = []
    for b in range(1, model.nbody):  # body 0 is the world
        geoms = "[" + ", ".join(body_geoms.get(b, [])) + "]"
        bodies.append(
            (
                body_name(model, b),
                f"{{'parent': {body_name(model, model.body_parentid[b])!r}, "
                f"'pos': {num_list(model.body_pos[b])}, 'mass': {num(model.body_mass[b])}, "
                f"'geoms': {geoms}}}",
            )
        )
    lines += ["# bodies: parent, position in the parent frame (m), mass (kg), geoms (sizes in m)"]
    lines += _dict_lines("bodies", bodies)

    joints = []
    for j in range(model.njnt):
        dof = int(model.jnt_dofadr[j])
        limited = bool(model.jnt_limited[j])
        rng = num_list(model.jnt_range[j]) if limited else "None"
        joints.append(
            (
                name(obj.mjOBJ_JOINT, j),
                f"{{'type': {_enum_name(mujoco.mjtJoint, model.jnt_type[j], 'mjJNT_')!r}, "
                f"'body': {body_name(model, model.jnt_bodyid[j])!r}, 'range': {rng}, "
                f"'damping': {num(model.dof_damping[dof])}, 'stiffness': {num(model.jnt_stiffness[j])}, "
                f"'armature': {num(model.dof_armature[dof])}}}",
            )
        )
    lines += ["# joints: type, child body, range (rad or m; None = unlimited), damping, stiffness, armature"]
    lines += _dict_lines("joints", joints)

    actuators = []
    for a in range(model.nu):
        target = actuator_target(model, a)
        dyn = _enum_name(mujoco.mjtDyn, model.actuator_dyntype[a], "mjDYN_")
        key = "joint" if model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT else "transmission"
        text = (
            f"{{{key!r}: {target!r}, 'gear': {num(model.actuator_gear[a][0])}, "
            f"'ctrl_range': {num_list(model.actuator_ctrlrange[a])}, "
            f"'gain': {num(model.actuator_gainprm[a][0])}"
        )
        if model.actuator_biastype[a] != mujoco.mjtBias.mjBIAS_NONE:
            text += f", 'bias': {num_list(model.actuator_biasprm[a][:3])}"
        if model.actuator_forcelimited[a]:
            text += f", 'force_range': {num_list(model.actuator_forcerange[a])}"
        if dyn != "none":
            text += f", 'dynamics': {dyn!r}, 'time_constant': {num(model.actuator_dynprm[a][0])}"
        actuators.append((name(obj.mjOBJ_ACTUATOR, a), text + "}"))
    lines += [
        "# actuators: force = gain * control (+ bias[0] + bias[1] * length + bias[2] * velocity if given),",
        "# applied through gear; control is clipped to ctrl_range and, when 'dynamics' is 'filter', replaced",
        "# by an activation that follows it with the given time constant",
    ]
    lines += _dict_lines("actuators", actuators)
    return lines
