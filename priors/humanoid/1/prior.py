import math

import numpy as np

# ---- configuration (from the HumanoidDomain class) -------------------------------------
DT = 0.005 * 5 * 2  # physics timestep * physics steps per control step * action repeat = 0.05 s
GRAVITY = 9.81

# joint order of observation[0:21] (joint_angles) and observation[46:67] (joint velocities)
JOINTS = ("abdomen_z", "abdomen_y", "abdomen_x", "right_hip_x", "right_hip_z", "right_hip_y",
          "right_knee", "right_ankle_y", "right_ankle_x", "left_hip_x", "left_hip_z", "left_hip_y",
          "left_knee", "left_ankle_y", "left_ankle_x", "right_shoulder1", "right_shoulder2",
          "right_elbow", "left_shoulder1", "left_shoulder2", "left_elbow")
# action index driving each joint (the actuator order differs from the joint order)
ACTUATOR_OF_JOINT = (1, 0, 2, 3, 4, 5, 6, 8, 7, 9, 10, 11, 12, 14, 13, 15, 16, 17, 18, 19, 20)
GEAR = (40.0, 40.0, 40.0, 40.0, 40.0, 120.0, 80.0, 20.0, 20.0, 40.0, 40.0, 120.0, 80.0, 20.0, 20.0,
        20.0, 20.0, 40.0, 20.0, 20.0, 40.0)
STIFFNESS = (20.0, 10.0, 10.0, 10.0, 10.0, 20.0, 1.0, 6.0, 3.0, 10.0, 10.0, 20.0, 1.0, 6.0, 3.0,
             1.0, 1.0, 0.0, 1.0, 1.0, 0.0)
RANGE_LOW = (-0.785398, -1.308997, -0.610865, -0.436332, -1.047198, -1.919862, -2.792527, -0.872665,
             -0.872665, -0.436332, -1.047198, -2.094395, -2.792527, -0.872665, -0.872665, -1.48353,
             -1.48353, -1.570796, -1.047198, -1.047198, -1.570796)
RANGE_HIGH = (0.785398, 0.523599, 0.610865, 0.087266, 0.610865, 0.349066, 0.034907, 0.872665, 0.872665,
              0.087266, 0.610865, 0.349066, 0.034907, 0.872665, 0.872665, 1.047198, 1.047198, 0.872665,
              1.48353, 1.48353, 0.872665)
LIMIT_SLACK = 0.2  # soft joint limits: the angle may overshoot its range a little (rad)

# Effective damping (N m s/rad) and inertia (kg m^2) of each hinge over one 0.05 s step. The
# description's damping (5 at abdomen/hips, 0.2 at knees, ankles and arms) is augmented by the
# drag of the body the joint moves (the rest of the humanoid, the floor, the soft joint limits),
# which for the light, lightly damped distal joints dominates; the inertia is the armature (0.01)
# plus the bodies moved by the joint, seen from the joint.
EFF_DAMPING = (9.0, 12.0, 12.0, 16.0, 8.0, 14.0, 5.5, 1.0, 1.0, 16.0, 8.0, 14.0, 5.5, 1.0, 1.0,
               2.5, 3.0, 2.5, 2.5, 3.0, 2.5)
EFF_INERTIA = (0.4, 0.5, 0.4, 0.6, 0.4, 0.6, 0.2, 0.02, 0.02, 0.6, 0.4, 0.6, 0.2, 0.02, 0.02,
               0.06, 0.06, 0.04, 0.06, 0.06, 0.04)
# the joint limits add stiffness beyond the description's springs (N m/rad, added to STIFFNESS)
LIMIT_STIFFNESS = (10.0, 30.0, 20.0, 90.0, 10.0, 40.0, 25.0, 10.0, 13.0, 90.0, 10.0, 40.0, 25.0,
                   10.0, 13.0, 5.0, 5.0, 15.0, 3.0, 5.0, 15.0)

# ---- kinematic tree in the torso frame at the reference pose (prior knowledge of humanoid.xml)
# hinge axes (unit vectors) in the torso frame
AXIS = {
    "abdomen_z": (0.0, 0.0, 1.0), "abdomen_y": (0.0, 1.0, 0.0), "abdomen_x": (1.0, 0.0, 0.0),
    "right_hip_x": (1.0, 0.0, 0.0), "right_hip_z": (0.0, 0.0, 1.0), "right_hip_y": (0.0, 1.0, 0.0),
    "right_knee": (0.0, -1.0, 0.0),
    "left_hip_x": (-1.0, 0.0, 0.0), "left_hip_z": (0.0, 0.0, -1.0), "left_hip_y": (0.0, 1.0, 0.0),
    "left_knee": (0.0, -1.0, 0.0),
    "right_shoulder1": (2.0 / math.sqrt(6.0), 1.0 / math.sqrt(6.0), 1.0 / math.sqrt(6.0)),
    "right_shoulder2": (0.0, -1.0 / math.sqrt(2.0), 1.0 / math.sqrt(2.0)),
    "right_elbow": (0.0, -1.0 / math.sqrt(2.0), 1.0 / math.sqrt(2.0)),
    "left_shoulder1": (2.0 / math.sqrt(6.0), -1.0 / math.sqrt(6.0), 1.0 / math.sqrt(6.0)),
    "left_shoulder2": (0.0, 1.0 / math.sqrt(2.0), 1.0 / math.sqrt(2.0)),
    "left_elbow": (0.0, -1.0 / math.sqrt(2.0), -1.0 / math.sqrt(2.0)),
}
ABDOMEN_ZY_ANCHOR = (-0.01, 0.0, -0.195)  # lower_waist joints
ABDOMEN_X_OFFSET = (0.0, 0.0, -0.13)  # abdomen_x anchor relative to the abdomen_z/y anchor
HIP_OFFSET = {"right": (0.0, -0.1, -0.14), "left": (0.0, 0.1, -0.14)}  # hip relative to abdomen_x
KNEE_OFFSET = {"right": (0.0, 0.01, -0.383), "left": (0.0, -0.01, -0.383)}  # knee relative to hip
FOOT_OFFSET = (0.0, 0.0, -0.41)  # foot body relative to the knee anchor
SHOULDER_ANCHOR = {"right": (0.0, -0.17, 0.06), "left": (0.0, 0.17, 0.06)}
ELBOW_OFFSET = {"right": (0.18, -0.18, -0.18), "left": (0.18, 0.18, -0.18)}  # elbow rel. shoulder
HAND_OFFSET = {"right": (0.18, 0.18, 0.18), "left": (0.18, -0.18, 0.18)}  # hand rel. elbow

HEAD_OFFSET = 0.19  # head centre above the torso centre along the torso z axis
# contact points (torso frame position or observation slice) and their radii (m)
HEAD_RADIUS, TORSO_RADIUS, PELVIS_RADIUS, HAND_RADIUS, FOOT_RADIUS = 0.09, 0.07, 0.09, 0.04, 0.027
PELVIS_POS = (-0.01, 0.0, -0.425)
CONTACT_BAND = 0.05  # the contact weight rises from 0 to 1 over this gap above the floor (m)

# free body: per-step retention of the root velocities while lying on the floor (friction,
# flailing limbs pushing on the floor); in the air the momentum is kept
LIN_RETAIN_CONTACT = 0.55
ANG_RETAIN_CONTACT = 0.3
COM_RETAIN_CONTACT = 0.85
TOPPLE_LENGTH = 1.0  # an upright humanoid balanced on its feet falls like a pendulum of ~1 m


def _clip(x, low, high):
    return np.minimum(np.maximum(x, low), high)


def _column(values, like):
    """Per-joint constants as a float32 column that broadcasts against the (21, ...) joint rows."""
    return np.asarray(values, dtype=np.float32).reshape((len(values),) + (1,) * (like.ndim - 1))


def joint_velocities(angles, rates, action):
    """Steps 1-3: motor torque, springs and damping; exact exponential relaxation over DT.

    angles, rates: (21, ...) rows in joint order; action: (21, ...) rows in actuator order.
    """
    control = np.clip(action[list(ACTUATOR_OF_JOINT)], -1.0, 1.0)  # each joint's own actuator
    gear = _column(GEAR, angles)
    stiffness = _column([k + kl for k, kl in zip(STIFFNESS, LIMIT_STIFFNESS)], angles)
    damping = _column(EFF_DAMPING, angles)
    decay = _column([math.exp(-DT * b / i) for b, i in zip(EFF_DAMPING, EFF_INERTIA)], angles)
    drive = gear * control - stiffness * angles  # torque without the damping term
    return rates * decay + (drive / damping) * (1.0 - decay)


def joint_angles(angles, new_rates):
    """Step 4: angle' = angle + DT * rate', held within the (soft) joint range."""
    low = _column([lo - LIMIT_SLACK for lo in RANGE_LOW], angles)
    high = _column([hi + LIMIT_SLACK for hi in RANGE_HIGH], angles)
    return np.minimum(np.maximum(angles + DT * new_rates, low), high)


def rotate(axis, c, s, v):
    """Rodrigues rotation of the vector v (tuple of arrays) about a fixed unit axis, given the
    cosine c and sine s of the angle; a rotation about a coordinate axis needs only a 2-D turn."""
    ux, uy, uz = axis
    vx, vy, vz = v
    if ux == 0.0 and uy == 0.0:  # about +-z
        s = s * uz
        return (vx * c - vy * s, vx * s + vy * c, vz)
    if ux == 0.0 and uz == 0.0:  # about +-y
        s = s * uy
        return (vx * c + vz * s, vy, vz * c - vx * s)
    if uy == 0.0 and uz == 0.0:  # about +-x
        s = s * ux
        return (vx, vy * c - vz * s, vy * s + vz * c)
    dot = (ux * vx + uy * vy + uz * vz) * (1.0 - c)
    cx, cy, cz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
    return (vx * c + cx * s + ux * dot, vy * c + cy * s + uy * dot, vz * c + cz * s + uz * dot)


def _add(v, offset):
    return (v[0] + offset[0], v[1] + offset[1], v[2] + offset[2])


def limb_positions(q, like):
    """Step 5: forward kinematics of hands and feet in the torso frame from the joint angles."""
    zero = np.zeros_like(like)
    idx = {name: i for i, name in enumerate(JOINTS)}
    cos_q, sin_q = np.cos(q), np.sin(q)  # all joints at once

    def turn(name, p):
        return rotate(AXIS[name], cos_q[idx[name]], sin_q[idx[name]], p)

    out = {}
    for side in ("right", "left"):
        p = _add((zero, zero, zero), FOOT_OFFSET)
        p = turn(f"{side}_knee", p)
        p = _add(p, KNEE_OFFSET[side])
        for name in ("hip_y", "hip_z", "hip_x"):  # innermost joint first
            p = turn(f"{side}_{name}", p)
        p = _add(p, HIP_OFFSET[side])
        p = turn("abdomen_x", p)
        p = _add(p, ABDOMEN_X_OFFSET)
        p = turn("abdomen_y", p)
        p = turn("abdomen_z", p)
        out[f"{side}_foot"] = _add(p, ABDOMEN_ZY_ANCHOR)
        h = _add((zero, zero, zero), HAND_OFFSET[side])
        h = turn(f"{side}_elbow", h)
        h = _add(h, ELBOW_OFFSET[side])
        h = turn(f"{side}_shoulder2", h)
        h = turn(f"{side}_shoulder1", h)
        out[f"{side}_hand"] = _add(h, SHOULDER_ANCHOR[side])
    return out


def rotate_up_vector(up, omega):
    """Step 8: the world-up vector seen in the torso frame turns by -omega * DT (Rodrigues)."""
    wx, wy, wz = (-DT * omega[0], -DT * omega[1], -DT * omega[2])
    theta2 = wx * wx + wy * wy + wz * wz
    theta = np.sqrt(theta2)
    small = theta < 1e-6
    safe = np.where(small, 1.0, theta)
    sinc = np.where(small, 1.0 - theta2 / 6.0, np.sin(safe) / safe)
    cosc = np.where(small, 0.5 - theta2 / 24.0, (1.0 - np.cos(safe)) / (safe * safe))
    ux, uy, uz = up
    cx, cy, cz = wy * uz - wz * uy, wz * ux - wx * uz, wx * uy - wy * ux
    dot = wx * ux + wy * uy + wz * uz
    return (ux + sinc * cx + cosc * (wx * dot - theta2 * ux),
            uy + sinc * cy + cosc * (wy * dot - theta2 * uy),
            uz + sinc * cz + cosc * (wz * dot - theta2 * uz))


def clearance(torso_z, up, limbs):
    """Step 6: the smallest gap between a body part and the floor, the feet's gap, the rest's gap."""
    ux, uy, uz = up

    def height(p):
        return torso_z + ux * p[0] + uy * p[1] + uz * p[2]

    gaps = [torso_z + HEAD_OFFSET * uz - HEAD_RADIUS, torso_z - TORSO_RADIUS,
            height(PELVIS_POS) - PELVIS_RADIUS]
    gaps += [height(limbs[k]) - HAND_RADIUS for k in ("left_hand", "right_hand")]
    feet = np.minimum(height(limbs["left_foot"]), height(limbs["right_foot"])) - FOOT_RADIUS
    body = gaps[0]
    for g in gaps[1:]:
        body = np.minimum(body, g)
    return np.minimum(body, feet), feet, body


def do_simulation(observation, action):
    """Next humanoid observation, (67,) or (N, 67), from the observation and action, (21,) or (N, 21)."""
    obs = np.asarray(observation, dtype=np.float64)
    # float32 arithmetic (ample for a coarse prior, about twice as fast); one row per dimension
    act = np.asarray(action, dtype=np.float32)
    o = np.ascontiguousarray(np.moveaxis(obs, -1, 0), dtype=np.float32)
    angles, rates = o[0:21], o[46:67]  # (21, ...) blocks in joint order
    head = o[21]
    ext = {"left_hand": (o[22], o[23], o[24]), "left_foot": (o[25], o[26], o[27]),
           "right_hand": (o[28], o[29], o[30]), "right_foot": (o[31], o[32], o[33])}
    up = (o[34], o[35], o[36])
    com = (o[37], o[38], o[39])
    lin = (o[40], o[41], o[42])
    omega = (o[43], o[44], o[45])

    new_rates = joint_velocities(angles, rates, np.moveaxis(act, -1, 0))  # Steps 1-3
    new_angles = joint_angles(angles, new_rates)  # Step 4
    # Step 5: forward kinematics before and after the step, evaluated together in one stacked pass
    both = np.stack((angles, new_angles), axis=1)  # (21, 2, ...)
    fk = limb_positions(both, both[0])
    new_ext = {k: tuple(ext[k][i] + fk[k][i][1] - fk[k][i][0] for i in range(3)) for k in ext}

    torso_z = head - HEAD_OFFSET * up[2]  # Step 6: contact state now
    gap, feet_gap, _ = clearance(torso_z, up, ext)
    weight = _clip(1.0 - gap / CONTACT_BAND, 0.0, 1.0)
    on_feet = _clip(1.0 - feet_gap / CONTACT_BAND, 0.0, 1.0) * _clip(up[2], 0.0, 1.0)

    # Step 7: linear momentum: gravity; floor friction and the floor's push while in contact
    lin_keep = 1.0 + weight * (LIN_RETAIN_CONTACT - 1.0)
    com_keep = 1.0 + weight * (COM_RETAIN_CONTACT - 1.0)
    vz_free = lin[2] - DT * GRAVITY
    vz_new = vz_free + weight * (np.maximum(vz_free, 0.0) * LIN_RETAIN_CONTACT - vz_free)
    cz_free = com[2] - DT * GRAVITY
    cz_new = cz_free + weight * (np.maximum(cz_free, 0.0) * COM_RETAIN_CONTACT - cz_free)
    new_lin = (lin[0] * lin_keep, lin[1] * lin_keep, vz_new)
    new_com = (com[0] * com_keep, com[1] * com_keep, cz_new)

    # Step 8: angular momentum: toppling about the feet when balanced, floor drag when lying
    ang_keep = 1.0 + weight * (ANG_RETAIN_CONTACT - 1.0)
    topple = on_feet * DT * GRAVITY / TOPPLE_LENGTH
    new_omega = (omega[0] * ang_keep + topple * up[1], omega[1] * ang_keep - topple * up[0],
                 omega[2] * ang_keep)
    mean_omega = tuple(0.5 * (omega[i] + new_omega[i]) for i in range(3))
    new_up = rotate_up_vector(up, mean_omega)

    # Step 9: head height from the torso's vertical motion and tilt (the floor acts through vz, Step 7)
    new_torso_z = torso_z + DT * 0.5 * (lin[2] + vz_new)
    new_head = new_torso_z + HEAD_OFFSET * new_up[2]

    out = np.empty(o.shape, dtype=np.float64)  # Step 10: same layout as the input observation
    out[0:21] = new_angles
    out[46:67] = new_rates
    out[21] = new_head
    for base, key in ((22, "left_hand"), (25, "left_foot"), (28, "right_hand"), (31, "right_foot")):
        out[base], out[base + 1], out[base + 2] = new_ext[key]
    out[34], out[35], out[36] = new_up
    out[37], out[38], out[39] = new_com
    out[40], out[41], out[42] = new_lin
    out[43], out[44], out[45] = new_omega
    return np.moveaxis(out, 0, -1)
