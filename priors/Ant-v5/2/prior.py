import math
import numpy as np

DT_ENV = 0.05               # timestep 0.01 * frame_skip 5
N_INT = 10
H = DT_ENV / N_INT
G = np.array([0.0, 0.0, -9.81])
NV = 14                     # v (3), omega (3), 8 hinges (obs order hip_1, ankle_1, ..., hip_4, ankle_4)

# legs in observation order: front_left, front_right, back_left, back_right
LEG_DIR = np.array([[0.2, 0.2, 0.0], [-0.2, 0.2, 0.0], [-0.2, -0.2, 0.0], [0.2, -0.2, 0.0]])
S2 = 1.0 / math.sqrt(2.0)
ANKLE_AXIS = np.array([[-S2, S2, 0.0], [S2, S2, 0.0], [-S2, S2, 0.0], [S2, S2, 0.0]])
M_TORSO = 0.327249 + 4 * 0.039158          # torso sphere + four fixed leg links
I_TORSO = 0.4 * 0.327249 * 0.25 ** 2 + 4 * 0.039158 * (0.1414 ** 2 + 0.2828 ** 2 / 12.0)
M_AUX, I_AUX = 0.039158, 0.039158 * (0.4428 ** 2 / 12.0)
M_LOW, I_LOW = 0.067592, 0.067592 * (0.7257 ** 2 / 12.0)
GEAR, DAMP, ARMATURE = 150.0, 1.0, 1.0
Q_LO = np.array([-0.523599, 0.523599, -0.523599, -1.22173, -0.523599, -1.22173, -0.523599, 0.523599])
Q_HI = np.array([0.523599, 1.22173, 0.523599, -0.523599, 0.523599, -0.523599, 0.523599, 1.22173])
ACT_TO_OBS = [2, 3, 4, 5, 6, 7, 0, 1]      # obs-order joint j is driven by action[ACT_TO_OBS[j]]

K_LIMIT, C_LIMIT, TAU_LIM_MAX = 2000.0, 20.0, 2000.0
K_GROUND, C_GROUND, FN_MAX = 2000.0, 30.0, 100.0
MU, V_SLIP = 1.0, 0.05
R_FOOT, R_TORSO = 0.08, 0.25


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


def rodrigues(v, axis, ang):
    """Rotate vectors v (n,3) about unit axes (n,3) by angles (n,)."""
    c, s = np.cos(ang)[:, None], np.sin(ang)[:, None]
    return v * c + np.cross(axis, v) * s + axis * np.sum(axis * v, -1, keepdims=True) * (1 - c)


def omega_cross(r):
    """Matrix S (n,3,3) with S @ w = w x r."""
    z = np.zeros(r.shape[0])
    return np.stack([np.stack([z, r[:, 2], -r[:, 1]], -1),
                     np.stack([-r[:, 2], z, r[:, 0]], -1),
                     np.stack([r[:, 1], -r[:, 0], z], -1)], 1)


def jacobian(p, p0, joints):
    n = p.shape[0]
    Jv, Jw = np.zeros((n, 3, NV)), np.zeros((n, 3, NV))
    Jv[:, :, 0:3] = np.eye(3)
    Jv[:, :, 3:6] = omega_cross(p - p0)
    Jw[:, :, 3:6] = np.eye(3)
    for pivot, axis, col in joints:
        Jv[:, :, 6 + col] = np.cross(axis, p - pivot)
        Jw[:, :, 6 + col] = axis
    return Jv, Jw


def leg_geometry(p0, R, qj):
    """World bodies: list of (mass, inertia, com, joints) and contact points (point, radius, owner)."""
    n = p0.shape[0]
    zw = R[:, :, 2]
    bodies = [(M_TORSO, I_TORSO, p0, [])]
    contacts = [(p0, R_TORSO, 0, [])]
    for i in range(4):
        th, ta = qj[:, 2 * i], qj[:, 2 * i + 1]
        d = np.broadcast_to(LEG_DIR[i], (n, 3))
        d_aux = rodrigues(d, np.broadcast_to(np.array([0.0, 0.0, 1.0]), (n, 3)), th)
        a_loc = rodrigues(np.broadcast_to(ANKLE_AXIS[i], (n, 3)), np.broadcast_to(np.array([0.0, 0.0, 1.0]), (n, 3)), th)
        d_low = rodrigues(2.0 * d_aux, a_loc, ta)
        hip = p0 + np.einsum('nij,nj->ni', R, d)
        knee = hip + np.einsum('nij,nj->ni', R, d_aux)
        tip = knee + np.einsum('nij,nj->ni', R, d_low)
        aw = np.einsum('nij,nj->ni', R, a_loc)
        j_aux = [(hip, zw, 2 * i)]
        j_low = j_aux + [(knee, aw, 2 * i + 1)]
        bodies.append((M_AUX, I_AUX, 0.5 * (hip + knee), j_aux))
        bodies.append((M_LOW, I_LOW, 0.5 * (knee + tip), j_low))
        owner = 3 + 3 * i                     # body index of the lower leg in cfrc_ext order
        contacts.append((tip, R_FOOT, owner, j_low))
        contacts.append((knee, R_FOOT, owner, j_low))
    return bodies, contacts


def dynamics(p0, R, qj, u, tau):
    n = p0.shape[0]
    bodies, contacts = leg_geometry(p0, R, qj)
    M = np.zeros((n, NV, NV))
    F = np.zeros((n, NV))
    com_sum = np.zeros((n, 3)); mass_sum = 0.0
    for m, inertia, c, joints in bodies:
        Jv, Jw = jacobian(c, p0, joints)
        M += m * np.einsum('nki,nkj->nij', Jv, Jv) + inertia * np.einsum('nki,nkj->nij', Jw, Jw)
        F += np.einsum('nki,k->ni', Jv, m * G)
        com_sum += m * c; mass_sum += m
    com = com_sum / mass_sum
    M[:, 6:, 6:] += ARMATURE * np.eye(8)[None]
    qd = u[:, 6:]
    F[:, 6:] += tau - DAMP * qd
    over = np.minimum(qj - Q_LO, 0.0) + np.maximum(qj - Q_HI, 0.0)
    t_lim = -K_LIMIT * over - C_LIMIT * qd * ((over * qd) > 0.0)
    F[:, 6:] += np.clip(t_lim, -TAU_LIM_MAX, TAU_LIM_MAX) * (over != 0.0)
    wrench = np.zeros((n, 13, 6))           # cfrc_ext per body: torque, force
    for p, r, owner, joints in contacts:
        Jv, _ = jacobian(p, p0, joints)
        v = np.einsum('nki,ni->nk', Jv, u)
        depth = np.clip(r - p[:, 2], 0.0, 0.1)
        fn = np.clip(K_GROUND * depth - C_GROUND * v[:, 2], 0.0, FN_MAX) * (depth > 0.0)
        vt = v[:, 0:2]
        ft = -MU * fn[:, None] * vt / np.sqrt(np.sum(vt * vt, -1, keepdims=True) + V_SLIP ** 2)
        f = np.concatenate([ft, fn[:, None]], -1)
        F += np.einsum('nki,nk->ni', Jv, f)
        wrench[:, owner, 0:3] += np.cross(p - com, f)
        wrench[:, owner, 3:6] += f
    udot = np.linalg.solve(M, F[..., None])[..., 0]
    return np.clip(udot, -1e4, 1e4), wrench


def do_simulation(observation, action):
    obs = np.asarray(observation, dtype=float)
    act = np.asarray(action, dtype=float)
    shape = obs.shape
    o = obs.reshape(-1, 105)
    a = np.broadcast_to(act, shape[:-1] + (8,)).reshape(-1, 8)
    n = o.shape[0]
    p0 = np.zeros((n, 3)); p0[:, 2] = o[:, 0]
    quat = normalize_quat(o[:, 1:5])
    qj = o[:, 5:13].copy()
    R = quat_to_mat(quat)
    u = np.zeros((n, NV))
    u[:, 0:3] = o[:, 13:16]
    u[:, 3:6] = np.einsum('nij,nj->ni', R, o[:, 16:19])   # local -> world angular velocity
    u[:, 6:] = o[:, 19:27]
    tau = GEAR * np.clip(a, -1.0, 1.0)[:, ACT_TO_OBS]
    wrench = np.zeros((n, 13, 6))
    for _ in range(N_INT):
        R = quat_to_mat(quat)
        udot, wrench = dynamics(p0, R, qj, u, tau)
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
    R = quat_to_mat(quat)
    out = np.zeros_like(o)
    out[:, 0] = p0[:, 2]
    out[:, 1:5] = quat
    out[:, 5:13] = qj
    out[:, 13:16] = u[:, 0:3]
    out[:, 16:19] = np.einsum('nji,nj->ni', R, u[:, 3:6])  # world -> local
    out[:, 19:27] = u[:, 6:]
    out[:, 27:105] = np.clip(wrench, -1.0, 1.0).reshape(n, 78)
    out = np.nan_to_num(out, nan=0.0, posinf=100.0, neginf=-100.0)
    return out.reshape(shape)
