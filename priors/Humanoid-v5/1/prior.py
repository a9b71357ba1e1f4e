import math

import numpy as np

# ---- configuration (from the Humanoid class) ---------------------------------------------
DT = 0.003 * 5  # timestep * frame_skip: one environment step (0.015 s)
GRAVITY = 9.81
CTRL_LIMIT = 0.4

# body masses in the order of the cinert / cvel / cfrc_ext blocks
BODIES = ("torso", "lwaist", "pelvis", "right_thigh", "right_shin", "right_foot", "left_thigh", "left_shin",
          "left_foot", "right_upper_arm", "right_lower_arm", "left_upper_arm", "left_lower_arm")
MASS = (8.907462, 2.261947, 6.616194, 4.751751, 2.755696, 1.767146, 4.751751, 2.755696, 1.767146,
        1.66108, 1.22954, 1.66108, 1.22954)
M_TOTAL = sum(MASS)  # 40.8 kg

# the 17 hinges in observation order (qpos 5-21, qvel 28-44, qfrc_actuator 253-269)
JOINTS = ("abdomen_z", "abdomen_y", "abdomen_x", "right_hip_x", "right_hip_z", "right_hip_y", "right_knee",
          "left_hip_x", "left_hip_z", "left_hip_y", "left_knee", "right_shoulder1", "right_shoulder2",
          "right_elbow", "left_shoulder1", "left_shoulder2", "left_elbow")
# actuators are ordered abdomen_y, abdomen_z, abdomen_x, then as the joints
ACT_OF_JOINT = (1, 0, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16)
GEAR = (100.0, 100.0, 100.0, 100.0, 100.0, 300.0, 200.0, 100.0, 100.0, 300.0, 200.0,
        25.0, 25.0, 25.0, 25.0, 25.0, 25.0)
DAMPING = (5.0, 5.0, 5.0, 5.0, 5.0, 5.0, 1.0, 5.0, 5.0, 5.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0)
STIFFNESS = (20.0, 10.0, 10.0, 10.0, 10.0, 20.0, 0.0, 10.0, 10.0, 20.0, 1.0, 1.0, 1.0, 0.0, 1.0, 1.0, 0.0)
ARMATURE = (0.02, 0.02, 0.02, 0.01, 0.01, 0.008, 0.006, 0.01, 0.01, 0.01, 0.006,
            0.0068, 0.0051, 0.0028, 0.0068, 0.0051, 0.0028)
JOINT_LOW = (-0.785398, -1.308997, -0.610865, -0.436332, -1.047198, -1.919862, -2.792527,
             -0.436332, -1.047198, -1.919862, -2.792527, -1.48353, -1.48353, -1.570796,
             -1.047198, -1.047198, -1.570796)
JOINT_HIGH = (0.785398, 0.523599, 0.610865, 0.087266, 0.610865, 0.349066, -0.034907,
              0.087266, 0.610865, 0.349066, -0.034907, 1.047198, 1.047198, 0.872665,
              1.48353, 1.48353, 0.872665)
# effective (reduced) inertia of the two sides of each hinge, kg m^2: the part of the body moved by the
# joint turning against the rest, both free; the upper body against the legs for the abdomen, a whole
# leg for the hips, shin + foot for the knees, arm and forearm for shoulders and elbows
LINK_INERTIA = (0.15, 0.15, 0.2, 0.2, 0.1, 0.2, 0.15, 0.2, 0.1, 0.2, 0.15,
                0.06, 0.05, 0.05, 0.06, 0.05, 0.05)
# hinge axes in the torso frame at the zero pose (the sign conventions of the compiled model)
S6, S3, S2 = math.sqrt(2.0 / 3.0), math.sqrt(1.0 / 6.0), math.sqrt(0.5)
AXIS = ((0, 0, 1), (0, 1, 0), (1, 0, 0), (1, 0, 0), (0, 0, 1), (0, 1, 0), (0, -1, 0),
        (-1, 0, 0), (0, 0, -1), (0, 1, 0), (0, -1, 0),
        (S6, S3, S3), (0, -S2, S2), (0, -S2, S2), (S6, -S3, S3), (0, S2, S2), (0, -S2, -S2))
# kinematic tree of the cinert / cvel bodies: parent body (-1 = the torso is the root) and the hinges
# between a body and its parent
PARENT = (-1, 0, 1, 2, 3, 4, 2, 6, 7, 0, 9, 0, 11)
HINGES = ((), (0, 1), (2,), (3, 4, 5), (6,), (), (7, 8, 9), (10,), (), (11, 12), (13,), (14, 15), (16,))


def _spin_map():
    """(17, 13 * 3) matrix: row j holds axis_j in the slots of every body below hinge j."""
    table = np.zeros((17, 13, 3))
    for b in range(13):
        c = b
        while c > 0:
            for j in HINGES[c]:
                table[j, b] = AXIS[j]
            c = PARENT[c]
    return table.reshape(17, 39)


SPIN_MAP = _spin_map()
# hinges whose torque reacts directly on the upper body: the abdomen (against the legs) and the shoulders
REACTING = (0, 1, 2, 11, 12, 14, 15)

K_LIMIT, C_LIMIT = 2000.0, 10.0  # soft joint limits (N m / rad, N m s / rad)
I_UPPER = 0.4  # effective inertia of the upper body (torso, head, arms) turning against the legs, kg m^2
TOPPLE = 8.0  # g / h for the body pivoting over its feet (h ~ 1.2 m), 1/s^2
FOOT_RADIUS = 0.075
FOOT_SPHERE_UP = 0.1  # in the standard humanoid model the foot sphere sits 0.1 m above the foot body origin
FLOOR_CATCH = 0.2  # share of the penetrating velocity removed by the floor within one step
MAX_LIFT = 20.0
FRICTION_DECAY = 0.3  # share of the horizontal velocity removed per step with both feet down
SPIN_DECAY = 0.1
FOOT_LOAD = 0.5 * M_TOTAL * GRAVITY  # normal force on a planted foot when both carry the body
CFRC_KEEP = 0.3  # share of the previous contact force that persists over one step
FOOT_BLOCKS = (5, 8)  # right_foot, left_foot in the cfrc_ext block


def hinge_update(q, qd, tau, inertia, damping, stiffness, low, high):
    """Steps 2-3: spring, damping, soft limits (all implicit in the new rate) and semi-implicit Euler."""
    excess = q - np.minimum(np.maximum(q, low), high)
    outside = excess != 0.0
    k = stiffness + outside * K_LIMIT
    c = damping + outside * C_LIMIT
    force = tau - stiffness * q - K_LIMIT * excess
    qd_new = (qd + DT * force / inertia) / (1.0 + DT * c / inertia + DT * DT * k / inertia)
    return q + DT * qd_new, qd_new


def leg_foot(ay, hip_y, knee, side):
    """Step 5: foot centre in the torso frame from the sagittal joint angles (hip_y about +y, knee -y)."""
    a1 = ay + hip_y
    a2 = a1 - knee
    px = -0.01 - 0.205 * np.sin(ay) - 0.403 * np.sin(a1) - 0.45 * np.sin(a2)
    pz = -0.26 - 0.205 * np.cos(ay) - 0.403 * np.cos(a1) - 0.45 * np.cos(a2) + FOOT_SPHERE_UP
    return px, side * 0.1, pz


def do_simulation(observation, action):
    obs = np.asarray(observation, dtype=np.float64)
    act = np.clip(np.asarray(action, dtype=np.float64), -CTRL_LIMIT, CTRL_LIMIT)
    out = np.empty_like(obs)
    lead = obs.shape[:-1]
    # the 45 position and velocity dimensions as one row each: o[i] is observation[..., i]
    o = np.ascontiguousarray(np.moveaxis(obs[..., :45], -1, 0))
    st = np.empty_like(o)
    col = (17,) + (1,) * len(lead)

    # Step 1: actuator forces; the qfrc_actuator block is exactly gear * control in joint order
    force = act[..., list(ACT_OF_JOINT)] * np.asarray(GEAR)
    out[..., 253:270] = force
    tau = np.ascontiguousarray(np.moveaxis(force, -1, 0))

    # Steps 2-3: the 17 hinges at once
    inertia = np.reshape(np.add(ARMATURE, LINK_INERTIA), col)
    q, qd = o[5:22], o[28:45]
    st[5:22], st[28:45] = hinge_update(q, qd, tau, inertia, np.reshape(DAMPING, col),
                                       np.reshape(STIFFNESS, col), np.reshape(JOINT_LOW, col),
                                       np.reshape(JOINT_HIGH, col))
    dqd = st[28:45] - qd  # change of each joint rate in this step
    qn = st[5:22]

    # Step 4: torso orientation (normalised quaternion) and the world up vector in the torso frame
    w, x, y, z = o[1], o[2], o[3], o[4]
    norm = np.sqrt(w * w + x * x + y * y + z * z)
    inv = 1.0 / np.maximum(norm, 1e-6)
    w = np.where(norm < 1e-6, 1.0, w * inv)
    x, y, z = x * inv, y * inv, z * inv
    ux = 2.0 * (x * z - w * y)
    uy = 2.0 * (y * z + w * x)
    uz = 1.0 - 2.0 * (x * x + y * y)

    # Step 5: feet and floor contact (the feet are the only parts touching the floor while upright)
    height, vz = o[0], o[24]
    vz_free = vz - DT * GRAVITY
    lift = 0.0
    weights = []
    for hip_y, knee, side in ((5, 6, -1.0), (9, 10, 1.0)):
        px, py, pz = leg_foot(qn[1], qn[hip_y], qn[knee], side)
        foot_z = height + ux * px + uy * py + uz * pz - FOOT_RADIUS
        foot_next = foot_z + DT * vz_free
        weights.append(np.minimum(np.maximum(0.5 - foot_next / 0.04, 0.0), 1.0))
        lift = np.maximum(lift, -foot_next / DT)
    stance = 0.5 * (weights[0] + weights[1])

    # Step 6: torso translation
    vz_new = vz_free + FLOOR_CATCH * np.minimum(lift, MAX_LIFT)
    fric = FRICTION_DECAY * stance
    st[22] = o[22] * (1.0 - fric)
    st[23] = o[23] * (1.0 - fric)
    st[24] = vz_new
    st[0] = height + DT * vz_new

    # Step 7: torso rotation: reaction of the hinges attached to it and toppling over the feet
    ax = ay_ = az = 0.0
    for j in REACTING:
        f = LINK_INERTIA[j] * dqd[j] / DT
        ax, ay_, az = ax + f * AXIS[j][0], ay_ + f * AXIS[j][1], az + f * AXIS[j][2]
    gain = -1.0 / I_UPPER
    topple = TOPPLE * stance
    keep = 1.0 - SPIN_DECAY * stance
    wx = (o[25] + DT * (gain * ax + topple * uy)) * keep
    wy = (o[26] + DT * (gain * ay_ - topple * ux)) * keep
    wz = (o[27] + DT * gain * az) * keep
    dwx, dwy, dwz = wx - o[25], wy - o[26], wz - o[27]
    st[25], st[26], st[27] = wx, wy, wz

    # quaternion: q' = q * exp(omega dt / 2), body-frame rate, renormalised
    hx, hy, hz = 0.5 * DT * wx, 0.5 * DT * wy, 0.5 * DT * wz
    ang = np.sqrt(hx * hx + hy * hy + hz * hz)
    s = np.where(ang > 1e-12, np.sin(ang) / np.maximum(ang, 1e-12), 1.0)
    dw, ddx, ddy, ddz = np.cos(ang), s * hx, s * hy, s * hz
    nw = w * dw - x * ddx - y * ddy - z * ddz
    nx = w * ddx + x * dw + y * ddz - z * ddy
    ny = w * ddy - x * ddz + y * dw + z * ddx
    nz = w * ddz + x * ddy - y * ddx + z * dw
    inv = 1.0 / np.maximum(np.sqrt(nw * nw + nx * nx + ny * ny + nz * nz), 1e-12)
    st[1], st[2], st[3], st[4] = nw * inv, nx * inv, ny * inv, nz * inv
    out[..., :45] = np.moveaxis(st, 0, -1)

    # rotation matrix (torso frame -> world) for the com-based quantities
    r00, r01, r02 = 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)
    r10, r11, r12 = 2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)
    r20, r21, r22 = ux, uy, uz

    # Step 8: cinert: body inertias and masses barely change in one step; the mass entry is constant
    out[..., 45:175] = obs[..., 45:175]
    out[..., 54:175:10] = MASS

    # Step 9: cvel. Angular part: the change of each body's angular velocity, the change of the torso
    # rate plus the changes of the hinge rates between the torso and the body, turned into the world
    # frame. Linear part (the velocity of the point at the whole-body centre of mass, moving with the
    # body): the change of the torso velocity plus the change of the torso rotation times the lever from
    # the torso to the centre of mass (from cinert); the hinges lie close to the centre of mass, so their
    # rates move that point only little.
    local = (np.moveaxis(dqd, 0, -1) @ SPIN_MAP).reshape(lead + (13, 3))  # hinge part, torso frame
    lx = local[..., 0] + dwx[..., None]
    ly = local[..., 1] + dwy[..., None]
    lz = local[..., 2] + dwz[..., None]
    src = obs[..., 175:253].reshape(lead + (13, 6))
    dst = out[..., 175:253]
    dst.shape = lead + (13, 6)  # a view: fails loudly instead of silently copying
    for i, (ra, rb, rc) in enumerate(((r00, r01, r02), (r10, r11, r12), (r20, r21, r22))):
        dst[..., i] = src[..., i] + lx * ra[..., None] + ly * rb[..., None] + lz * rc[..., None]
    gx = r00 * dwx + r01 * dwy + r02 * dwz  # the torso's own change, world frame
    gy = r10 * dwx + r11 * dwy + r12 * dwz
    gz = r20 * dwx + r21 * dwy + r22 * dwz
    cx, cy, cz = -obs[..., 51] / MASS[0], -obs[..., 52] / MASS[0], -obs[..., 53] / MASS[0]
    dst[..., 3] = src[..., 3] + (st[22] - o[22] + (gy * cz - gz * cy))[..., None]
    dst[..., 4] = src[..., 4] + (st[23] - o[23] + (gz * cx - gx * cz))[..., None]
    dst[..., 5] = src[..., 5] + (vz_new - vz + (gx * cy - gy * cx))[..., None]

    # Step 10: cfrc_ext: contact wrenches decay; the planted feet carry the body weight
    out[..., 270:348] = CFRC_KEEP * obs[..., 270:348]
    fresh = 1.0 - CFRC_KEEP
    for foot, b in enumerate(FOOT_BLOCKS):
        out[..., 270 + 6 * b + 5] += fresh * FOOT_LOAD * weights[foot]
    return out
