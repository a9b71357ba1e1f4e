import math
import numpy as np

H = 0.003                  # physics timestep
N_SUB = 5                  # frame_skip -> dt = 0.015
G = np.array([0.0, 0.0, -9.81])
NJ = 17
NV = 6 + NJ
OBS_DIM, ACT_DIM = 348, 17


def _u(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


X, Y, Z = np.eye(3)
# dof order: abdomen_z, abdomen_y, abdomen_x, r_hip_x, r_hip_z, r_hip_y, r_knee, l_hip_x, l_hip_z,
#            l_hip_y, l_knee, r_sh1, r_sh2, r_elbow, l_sh1, l_sh2, l_elbow
# body: (parent, pos in parent, COM in own frame, mass, inertia (isotropic), [(dof, axis)], contacts)
BODIES = [
    (-1, (0, 0, 0), (0, 0, 0.02), 8.907462, 0.10, [], [((0, 0, 0.19), 0.09), ((0, 0, 0), 0.07)]),   # torso
    (0, (-0.01, 0, -0.26), (0, 0, 0), 2.261947, 0.008, [(0, Z), (1, Y)], [((0, 0, 0), 0.06)]),      # lwaist
    (1, (0, 0, -0.165), (0, 0, 0), 6.616194, 0.04, [(2, X)], [((0, 0, 0), 0.09)]),                   # pelvis
    (2, (0, -0.1, -0.04), (0, 0.005, -0.2), 4.751751, 0.085, [(3, X), (4, Z), (5, Y)], []),          # r thigh
    (3, (0, 0.01, -0.403), (0, 0, -0.22), 2.755696, 0.037, [(6, -Y)], [((0, 0, 0), 0.05)]),          # r shin
    (4, (0, 0, -0.45), (0, 0, 0), 1.767146, 0.004, [], [((0, 0, 0), 0.075)]),                        # r foot
    (2, (0, 0.1, -0.04), (0, -0.005, -0.2), 4.751751, 0.085, [(7, -X), (8, -Z), (9, Y)], []),        # l thigh
    (6, (0, -0.01, -0.403), (0, 0, -0.22), 2.755696, 0.037, [(10, -Y)], [((0, 0, 0), 0.05)]),        # l shin
    (7, (0, 0, -0.45), (0, 0, 0), 1.767146, 0.004, [], [((0, 0, 0), 0.075)]),                        # l foot
    (0, (0, -0.17, 0.06), (0.08, -0.08, -0.08), 1.66108, 0.018,
     [(11, _u((2, 1, 1))), (12, _u((0, -1, 1)))], []),                                               # r upper arm
    (9, (0.18, -0.18, -0.18), (0.09, 0.09, 0.09), 1.22954, 0.012,
     [(13, _u((0, -1, 1)))], [((0.18, 0.18, 0.18), 0.04)]),                                          # r lower arm
    (0, (0, 0.17, 0.06), (0.08, 0.08, -0.08), 1.66108, 0.018,
     [(14, _u((2, -1, 1))), (15, _u((0, 1, 1)))], []),                                               # l upper arm
    (11, (0.18, 0.18, -0.18), (0.09, -0.09, 0.09), 1.22954, 0.012,
     [(16, _u((0, -1, -1)))], [((0.18, -0.18, 0.18), 0.04)]),                                        # l lower arm
]
NB = len(BODIES)
MASSES = np.array([b[3] for b in BODIES])
M_TOT = MASSES.sum()
GEAR = np.array([100, 100, 100, 100, 100, 300, 200, 100, 100, 300, 200, 25, 25, 25, 25, 25, 25], float)
ACT_OF_DOF = [1, 0, 2] + list(range(3, 17))
STIFF = np.array([20, 10, 10, 10, 10, 20, 0, 10, 10, 20, 1, 1, 1, 0, 1, 1, 0], float)
DAMP = np.array([5, 5, 5, 5, 5, 5, 1, 5, 5, 5, 1, 1, 1, 1, 1, 1, 1], float)
ARM = np.array([0.02, 0.02, 0.02, 0.01, 0.01, 0.008, 0.006, 0.01, 0.01, 0.01, 0.006,
                0.0068, 0.0051, 0.0028, 0.0068, 0.0051, 0.0028])
Q_LO = np.array([-0.785398, -1.308997, -0.610865, -0.436332, -1.047198, -1.919862, -2.792527,
                 -0.436332, -1.047198, -1.919862, -2.792527, -1.48353, -1.48353, -1.570796,
                 -1.047198, -1.047198, -1.570796])
Q_HI = np.array([0.785398, 0.523599, 0.610865, 0.087266, 0.610865, 0.349066, -0.034907,
                 0.087266, 0.610865, 0.349066, -0.034907, 1.047198, 1.047198, 0.872665,
                 1.48353, 1.48353, 0.872665])
K_LIMIT, C_LIMIT, TAU_LIM_MAX = 1000.0, 5.0, 1500.0
K_GROUND, C_GROUND, FN_MAX = 30000.0, 400.0, 5000.0
MU, V_SLIP = 1.0, 0.1


def quat_to_mat(q):
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], 1)


def normalize_quat(q):
    nrm = np.linalg.norm(q, axis=-1, keepdims=True)
    ident = np.zeros_like(q); ident[:, 0] = 1.0
    return np.where(nrm > 1e-6, q / np.maximum(nrm, 1e-6), ident)


def axis_rot(axis, ang):
    """Rotation matrices (n,3,3) about a fixed unit axis by angles (n,)."""
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    c, s = np.cos(ang)[:, None, None], np.sin(ang)[:, None, None]
    return np.eye(3)[None] + s * K[None] + (1 - c) * (K @ K)[None]


def omega_cross(r):
    z = np.zeros(r.shape[0])
    return np.stack([np.stack([z, r[:, 2], -r[:, 1]], -1),
                     np.stack([-r[:, 2], z, r[:, 0]], -1),
                     np.stack([r[:, 1], -r[:, 0], z], -1)], 1)


def kinematics(p0, R0, qj):
    """Per body: origin, rotation, COM and the list of (pivot, world axis, dof) of its chain."""
    org, rot, com, chain = [], [], [], []
    for par, pos, c, m, i, joints, _ in BODIES:
        if par < 0:
            o, Rb, ch = p0, R0, []
        else:
            o = org[par] + np.einsum('nij,j->ni', rot[par], np.asarray(pos, float))
            Rb, ch = rot[par], list(chain[par])
        for dof, ax in joints:
            ch.append((o, np.einsum('nij,j->ni', Rb, ax), dof))
            Rb = Rb @ axis_rot(ax, qj[:, dof])
        org.append(o); rot.append(Rb); chain.append(ch)
        com.append(o + np.einsum('nij,j->ni', Rb, np.asarray(c, float)))
    return org, rot, com, chain


def jacobian(p, p0, ch):
    n = p.shape[0]
    Jv, Jw = np.zeros((n, 3, NV)), np.zeros((n, 3, NV))
    Jv[:, :, 0:3] = np.eye(3)
    Jv[:, :, 3:6] = omega_cross(p - p0)
    Jw[:, :, 3:6] = np.eye(3)
    for pivot, ax, dof in ch:
        Jv[:, :, 6 + dof] = np.cross(ax, p - pivot)
        Jw[:, :, 6 + dof] = ax
    return Jv, Jw


def dynamics(p0, R0, qj, u, tau):
    n = p0.shape[0]
    org, rot, com, chain = kinematics(p0, R0, qj)
    c_all = sum(MASSES[b] * com[b] for b in range(NB)) / M_TOT
    M = np.zeros((n, NV, NV))
    F = np.zeros((n, NV))
    wrench = np.zeros((n, NB, 6))
    for b, (par, pos, c, m, inert, joints, contacts) in enumerate(BODIES):
        Jv, Jw = jacobian(com[b], p0, chain[b])
        M += m * np.einsum('nki,nkj->nij', Jv, Jv) + inert * np.einsum('nki,nkj->nij', Jw, Jw)
        F += np.einsum('nki,k->ni', Jv, m * G)
        for pt, r in contacts:
            p = org[b] + np.einsum('nij,j->ni', rot[b], np.asarray(pt, float))
            Jc, _ = jacobian(p, p0, chain[b])
            v = np.einsum('nki,ni->nk', Jc, u)
            depth = np.clip(r - p[:, 2], 0.0, 0.1)
            fn = np.clip(K_GROUND * depth - C_GROUND * v[:, 2], 0.0, FN_MAX) * (depth > 0.0)
            vt = v[:, 0:2]
            ft = -MU * fn[:, None] * vt / np.sqrt(np.sum(vt * vt, -1, keepdims=True) + V_SLIP ** 2)
            f = np.concatenate([ft, fn[:, None]], -1)
            F += np.einsum('nki,nk->ni', Jc, f)
            wrench[:, b, 0:3] += np.cross(p - c_all, f)
            wrench[:, b, 3:6] += f
    M[:, 6:, 6:] += np.diag(ARM)[None]
    qd = u[:, 6:]
    F[:, 6:] += tau - STIFF * qj - DAMP * qd
    over = np.minimum(qj - Q_LO, 0.0) + np.maximum(qj - Q_HI, 0.0)
    t_lim = -K_LIMIT * over - C_LIMIT * qd * ((over * qd) > 0.0)
    F[:, 6:] += np.clip(t_lim, -TAU_LIM_MAX, TAU_LIM_MAX) * (over != 0.0)
    udot = np.linalg.solve(M, F[..., None])[..., 0]
    return np.clip(udot, -1e4, 1e4), wrench


def com_quantities(p0, R0, qj, u):
    """cinert (n,13,10) and cvel (n,13,6) about the whole-body COM."""
    org, rot, com, chain = kinematics(p0, R0, qj)
    c_all = sum(MASSES[b] * com[b] for b in range(NB)) / M_TOT
    n = p0.shape[0]
    cinert, cvel = np.zeros((n, NB, 10)), np.zeros((n, NB, 6))
    for b, (par, pos, c, m, inert, joints, contacts) in enumerate(BODIES):
        d = com[b] - c_all
        dd = np.sum(d * d, -1)
        cinert[:, b, 0] = inert + m * (dd - d[:, 0] ** 2)
        cinert[:, b, 1] = inert + m * (dd - d[:, 1] ** 2)
        cinert[:, b, 2] = inert + m * (dd - d[:, 2] ** 2)
        cinert[:, b, 3] = -m * d[:, 0] * d[:, 1]
        cinert[:, b, 4] = -m * d[:, 0] * d[:, 2]
        cinert[:, b, 5] = -m * d[:, 1] * d[:, 2]
        cinert[:, b, 6:9] = m * d
        cinert[:, b, 9] = m
        Jv, Jw = jacobian(c_all, p0, chain[b])     # body-fixed point at c
        cvel[:, b, 0:3] = np.einsum('nki,ni->nk', Jw, u)
        cvel[:, b, 3:6] = np.einsum('nki,ni->nk', Jv, u)
    return cinert, cvel


def do_simulation(observation, action):
    obs = np.asarray(observation, dtype=float)
    act = np.asarray(action, dtype=float)
    shape = obs.shape
    o = obs.reshape(-1, OBS_DIM)
    a = np.broadcast_to(act, shape[:-1] + (ACT_DIM,)).reshape(-1, ACT_DIM)
    n = o.shape[0]
    p0 = np.zeros((n, 3)); p0[:, 2] = o[:, 0]
    quat = normalize_quat(o[:, 1:5])
    qj = o[:, 5:22].copy()
    R0 = quat_to_mat(quat)
    u = np.zeros((n, NV))
    u[:, 0:3] = o[:, 22:25]
    u[:, 3:6] = np.einsum('nij,nj->ni', R0, o[:, 25:28])    # local -> world
    u[:, 6:] = o[:, 28:45]
    tau = GEAR * np.clip(a, -0.4, 0.4)[:, ACT_OF_DOF]
    wrench = np.zeros((n, NB, 6))
    for _ in range(N_SUB):
        R0 = quat_to_mat(quat)
        udot, wrench = dynamics(p0, R0, qj, u, tau)
        u = np.clip(u + H * udot, -100.0, 100.0)
        p0 = p0 + H * u[:, 0:3]
        w = u[:, 3:6]
        dq = 0.5 * np.stack([
            -w[:, 0] * quat[:, 1] - w[:, 1] * quat[:, 2] - w[:, 2] * quat[:, 3],
            w[:, 0] * quat[:, 0] + w[:, 1] * quat[:, 3] - w[:, 2] * quat[:, 2],
            -w[:, 0] * quat[:, 3] + w[:, 1] * quat[:, 0] + w[:, 2] * quat[:, 1],
            w[:, 0] * quat[:, 2] - w[:, 1] * quat[:, 1] + w[:, 2] * quat[:, 0]], -1)
        quat = normalize_quat(quat + H * dq)
        qj = qj + H * u[:, 6:]
    R0 = quat_to_mat(quat)
    cinert, cvel = com_quantities(p0, R0, qj, u)
    out = np.zeros_like(o)
    out[:, 0] = p0[:, 2]
    out[:, 1:5] = quat
    out[:, 5:22] = qj
    out[:, 22:25] = u[:, 0:3]
    out[:, 25:28] = np.einsum('nji,nj->ni', R0, u[:, 3:6])  # world -> local
    out[:, 28:45] = u[:, 6:]
    out[:, 45:175] = cinert.reshape(n, 130)
    out[:, 175:253] = cvel.reshape(n, 78)
    out[:, 253:270] = tau
    out[:, 270:348] = wrench.reshape(n, 78)
    out = np.nan_to_num(np.clip(out, -1e4, 1e4), nan=0.0)
    return out.reshape(shape)
