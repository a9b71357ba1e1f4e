import math

import numpy as np

# ---- configuration (from the Ant class) -------------------------------------------------
DT = 0.01 * 5  # timestep * frame_skip: one environment step (0.05 s)
GRAVITY = 9.81
GEAR = 150.0
DAMPING = 1.0
ARMATURE = 1.0

M_TORSO = 0.327249
M_HIP = 0.039158  # front_left_leg / aux_i capsules (each)
M_FOOT = 0.067592  # body_4 / body_7 / body_10 / body_13
M_TOTAL = M_TORSO + 4.0 * (2.0 * M_HIP + M_FOOT)  # 0.911 kg

# joint order in the observation (obs 5-12 and 19-26): hip_1, ankle_1, hip_2, ankle_2, hip_3, ankle_3,
# hip_4, ankle_4; the actuator order is hip_4, ankle_4, hip_1, ankle_1, hip_2, ankle_2, hip_3, ankle_3
ACT_OF_JOINT = (2, 3, 4, 5, 6, 7, 0, 1)
JOINT_LOW = (-0.523599, 0.523599, -0.523599, -1.22173, -0.523599, -1.22173, -0.523599, 0.523599)
JOINT_HIGH = (0.523599, 1.22173, 0.523599, -0.523599, 0.523599, -0.523599, 0.523599, 1.22173)
# a positive ankle angle lowers the foot tip for legs 1 and 4 and raises it for legs 2 and 3
ANKLE_SIGN = (1.0, -1.0, -1.0, 1.0)
FOOT_LENGTH, FOOT_RADIUS = 0.565686, 0.08  # 2 * 0.282843 (capsule half-length), capsule radius
HIP_REACH = 0.565685  # torso centre to the ankle, horizontal: two links of 0.2 * sqrt(2)
S2 = math.sqrt(0.5)
# horizontal direction of each leg in the torso frame (front left, front right, back left, back right)
LEG_DIR = ((S2, S2), (-S2, S2), (-S2, -S2), (S2, -S2))
# hinge axes in the torso frame: hips (0, 0, 1); ankles horizontal, perpendicular to the leg
ANKLE_AXIS = ((-S2, S2), (S2, S2), (-S2, S2), (S2, S2))

# effective inertias (kg m^2)
I_HIP_LEG = 2 * M_HIP * 0.28 ** 2 / 3 + 2 * M_HIP * 0.28 ** 2 + M_FOOT * 0.56 ** 2  # whole leg about the hip
I_ANKLE_LEG = M_FOOT * FOOT_LENGTH ** 2 / 3.0  # foot about the ankle
LEG_INERTIA = (I_HIP_LEG, I_ANKLE_LEG)
I_BODY = 0.4 * M_TORSO * 0.25 ** 2 + 4.0 * (2 * M_HIP + M_FOOT) * 0.45 ** 2  # whole ant about its centre

K_LIMIT, C_LIMIT = 400.0, 20.0  # soft joint limits (N m / rad, N m s / rad)
FLOOR_CATCH = 0.4  # share of the penetrating velocity the (soft) floor removes within one step
MAX_LIFT = 20.0  # m/s, bound on the velocity change from one floor impact
FRICTION_DECAY = 0.35  # share of the horizontal velocity removed per step with all feet down
SPIN_DECAY = 0.35  # share of the torso angular velocity removed per step with all feet down
UPRIGHT = 40.0  # legs in stance push a tilted torso back towards level (1/s^2)
REACTION = 0.6  # share of the leg's angular momentum change that shows up on the torso
CFRC_KEEP = 0.1  # contact forces are short spikes: little of the old value survives a step
CFRC_LIMIT = 1.0  # the environment clips the contact forces to contact_force_range (-1, 1)
CFRC_FOOT_Z = 0.1  # mean clipped normal force of a planted foot
CFRC_FOOT_TORQUE = 0.05
FOOT_BODIES = (3, 6, 9, 12)  # body_4, body_7, body_10, body_13 among the 13 cfrc_ext bodies


def hinge_update(q, qd, tau, inertia, low, high):
    """Steps 2-4 for one hinge: damping, soft limit (implicit) and semi-implicit Euler."""
    excess = q - np.minimum(np.maximum(q, low), high)  # distance beyond the range (0 inside)
    outside = excess != 0.0
    denominator = (1.0 + DT * DAMPING / inertia) + outside * (DT * C_LIMIT / inertia + DT * DT * K_LIMIT / inertia)
    qd_new = (qd + DT * (tau - K_LIMIT * excess) / inertia) / denominator
    return q + DT * qd_new, qd_new


def do_simulation(observation, action):
    # work on one row per observation dimension: o[i] is observation[..., i]
    o = np.ascontiguousarray(np.moveaxis(np.asarray(observation, dtype=np.float64), -1, 0))
    a = np.moveaxis(np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0), -1, 0)
    out = np.empty_like(o)
    # Steps 1-4: the eight hinges at once (one row per hinge, constants broadcast along the batch)
    col = (8,) + (1,) * (o.ndim - 1)
    inertia = np.reshape(ARMATURE + np.array(LEG_INERTIA * 4), col)
    low, high = np.reshape(JOINT_LOW, col), np.reshape(JOINT_HIGH, col)
    tau = GEAR * a[list(ACT_OF_JOINT)]
    qd = o[19:27]
    out[5:13], out[19:27] = hinge_update(o[5:13], qd, tau, inertia, low, high)
    qdd = (out[19:27] - qd) / DT

    # Step 5: torso orientation, normalised quaternion
    w, x, y, z = o[1], o[2], o[3], o[4]
    norm = np.sqrt(w * w + x * x + y * y + z * z)
    degenerate = norm < 1e-6
    inv = 1.0 / np.maximum(norm, 1e-6)
    w = np.where(degenerate, 1.0, w * inv)
    x, y, z = x * inv, y * inv, z * inv
    # world up vector in the torso frame (uz = 1 when the torso is level)
    ux = 2.0 * (x * z - w * y)
    uy = 2.0 * (y * z + w * x)
    uz = 1.0 - 2.0 * (x * x + y * y)

    # Step 6: foot heights and floor contact
    height, vz = o[0], o[15]
    vz_free = vz - DT * GRAVITY  # ballistic update of the torso
    weights = []
    lift = 0.0  # vertical velocity the floor has to add so that no foot ends up below it
    for leg in range(4):
        sign = ANKLE_SIGN[leg]
        angle = np.clip(sign * out[6 + 2 * leg], -1.5, 1.5)
        drop = FOOT_LENGTH * np.sin(angle)  # foot tip below the ankle
        tip_rate = -uz * FOOT_LENGTH * np.cos(angle) * sign * out[20 + 2 * leg]  # tip speed vs torso
        foot_z = (height + HIP_REACH * (ux * LEG_DIR[leg][0] + uy * LEG_DIR[leg][1])
                  - uz * drop - FOOT_RADIUS)
        foot_next = foot_z + DT * (vz_free + tip_rate)
        weights.append(np.minimum(np.maximum(0.5 - foot_next / 0.08, 0.0), 1.0))  # smooth contact ramp
        lift = np.maximum(lift, -foot_next / DT)
    stance = 0.25 * (weights[0] + weights[1] + weights[2] + weights[3])
    torso_next = height - 0.25 + DT * vz_free
    torso_touch = torso_next < 0.0
    lift = np.maximum(lift, -torso_next / DT)
    f_torso = np.where(torso_touch, M_TOTAL * lift / DT, 0.0)

    # Step 7: torso translation: the floor removes the penetrating part of the motion (inelastic)
    vz_new = vz_free + FLOOR_CATCH * np.minimum(lift, MAX_LIFT)
    fric = FRICTION_DECAY * np.minimum(stance + torso_touch, 1.0)
    # hip swings of planted legs push the body along the tangential direction of each leg
    push_x = 0.0
    push_y = 0.0
    for leg in range(4):
        tangential = -0.125 * HIP_REACH * out[19 + 2 * leg] * weights[leg]
        push_x = push_x - tangential * LEG_DIR[leg][1]
        push_y = push_y + tangential * LEG_DIR[leg][0]
    out[13] = o[13] * (1.0 - fric) - fric * push_x
    out[14] = o[14] * (1.0 - fric) - fric * push_y
    out[15] = vz_new
    out[0] = height + DT * vz_new

    # Step 8: torso rotation (body-frame angular velocity), reaction of the legs + uprighting
    rx = ry = rz = 0.0
    for leg in range(4):
        rz = rz + LEG_INERTIA[0] * qdd[2 * leg]
        rx = rx + LEG_INERTIA[1] * qdd[2 * leg + 1] * ANKLE_AXIS[leg][0]
        ry = ry + LEG_INERTIA[1] * qdd[2 * leg + 1] * ANKLE_AXIS[leg][1]
    gain = -REACTION / I_BODY
    keep = 1.0 - SPIN_DECAY * stance
    up = UPRIGHT * stance
    wx = (o[16] + DT * (gain * rx - up * uy)) * keep
    wy = (o[17] + DT * (gain * ry + up * ux)) * keep
    wz = (o[18] + DT * gain * rz) * keep
    out[16], out[17], out[18] = wx, wy, wz

    # quaternion: q' = q * exp(omega dt / 2) with the body-frame rate, then renormalised
    hx, hy, hz = 0.5 * DT * wx, 0.5 * DT * wy, 0.5 * DT * wz
    ang = np.sqrt(hx * hx + hy * hy + hz * hz)
    s = np.sin(ang) / np.maximum(ang, 1e-12)
    s = np.where(ang > 1e-12, s, 1.0)
    dw, dx, dy, dz = np.cos(ang), s * hx, s * hy, s * hz
    nw = w * dw - x * dx - y * dy - z * dz
    nx = w * dx + x * dw + y * dz - z * dy
    ny = w * dy - x * dz + y * dw + z * dx
    nz = w * dz + x * dy - y * dx + z * dw
    inv = 1.0 / np.maximum(np.sqrt(nw * nw + nx * nx + ny * ny + nz * nz), 1e-12)
    out[1], out[2], out[3], out[4] = nw * inv, nx * inv, ny * inv, nz * inv

    # Step 9: contact forces (cfrc_ext, 13 bodies x 6, torque xyz then force xyz), clipped to (-1, 1)
    np.multiply(o[27:105], CFRC_KEEP, out=out[27:105])
    np.clip(out[27:105], -CFRC_LIMIT, CFRC_LIMIT, out=out[27:105])
    fresh = 1.0 - CFRC_KEEP
    for leg, b in enumerate(FOOT_BODIES):
        base = 27 + 6 * b
        wgt = fresh * weights[leg]
        out[base + 0] += CFRC_FOOT_TORQUE * LEG_DIR[leg][1] * wgt
        out[base + 1] -= CFRC_FOOT_TORQUE * LEG_DIR[leg][0] * wgt
        out[base + 5] += CFRC_FOOT_Z * wgt
    out[27 + 5] += fresh * np.minimum(f_torso, CFRC_LIMIT)
    return np.moveaxis(out, 0, -1)
