import math
import numpy as np

H, N_SUB, G, M_TOT = 0.005, 10, 9.81, 40.84
A_IDX = np.array([1, 0, 2, 3, 4, 5, 6, 8, 7, 9, 10, 11, 12, 14, 13, 15, 16, 17, 18, 19, 20])
GEAR = np.array([40, 40, 40, 40, 40, 120, 80, 20, 20, 40, 40, 120, 80, 20, 20, 20, 20, 40, 20, 20, 40], float)
K_J = np.array([20, 10, 10, 10, 10, 20, 1, 6, 3, 10, 10, 20, 1, 6, 3, 1, 1, 0, 1, 1, 0], float)
B_J = np.array([5, 5, 5, 5, 5, 5, 0.2, 0.2, 0.2, 5, 5, 5, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2])
I_J = np.array([0.25, 2.0, 2.0, 1.2, 0.06, 1.2, 0.3, 0.02, 0.02, 1.2, 0.06, 1.2, 0.3, 0.02, 0.02,
                0.15, 0.15, 0.04, 0.15, 0.15, 0.04])
LO = np.array([-0.785398, -1.308997, -0.610865, -0.436332, -1.047198, -1.919862, -2.792527, -0.872665, -0.872665,
               -0.436332, -1.047198, -2.094395, -2.792527, -0.872665, -0.872665,
               -1.48353, -1.48353, -1.570796, -1.047198, -1.047198, -1.570796])
HI = np.array([0.785398, 0.523599, 0.610865, 0.087266, 0.610865, 0.349066, 0.034907, 0.872665, 0.872665,
               0.087266, 0.610865, 0.349066, 0.034907, 0.872665, 0.872665,
               1.047198, 1.047198, 0.872665, 1.48353, 1.48353, 0.872665])
I_WHOLE = np.array([6.0, 6.0, 1.0])
I_UPPER = 1.0
K_C, C_C, C_T, MU, N_MAX = 5.0e4, 1500.0, 1000.0, 1.0, 3000.0
RADII = np.array([0.05, 0.05, 0.04, 0.04, 0.09, 0.07, 0.09])   # r_foot, l_foot, r_hand, l_hand, head, torso, pelvis

AX = {"x": (1, 0, 0), "y": (0, 1, 0), "z": (0, 0, 1), "-x": (-1, 0, 0), "-y": (0, -1, 0), "-z": (0, 0, -1)}
LEGS = [dict(j=(3, 4, 5, 6), ax=("x", "z", "y", "-y"), y=-0.1, ys=0.01),
        dict(j=(9, 10, 11, 12), ax=("-x", "-z", "y", "-y"), y=0.1, ys=-0.01)]
ARMS = [dict(j=(15, 16, 17), ax=((2, 1, 1), (0, -1, 1), (0, -1, 1)), y=-0.17, s=-1.0),
        dict(j=(18, 19, 20), ax=((2, -1, 1), (0, 1, 1), (0, -1, -1)), y=0.17, s=1.0)]


def _axis(a):
    a = np.array(AX[a] if isinstance(a, str) else a, float)
    return a / np.linalg.norm(a)


def _rot(axis, ang):
    a = _axis(axis)
    Kx = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    c, s = np.cos(ang)[..., None, None], np.sin(ang)[..., None, None]
    return np.eye(3) * c + (1 - c) * np.outer(a, a) + s * Kx


def _mv(R, v):
    return np.einsum("...ij,...j->...i", R, np.broadcast_to(np.asarray(v, float), R.shape[:-1]))


def _fk(q):
    """Torso-frame positions of right/left foot, right/left hand and the mass-weighted COM."""
    R_lw = _rot("z", q[..., 0]) @ _rot("y", q[..., 1])
    p_lw = np.broadcast_to(np.array([-0.01, 0.0, -0.26]), q.shape[:-1] + (3,))
    p_pel = p_lw + _mv(R_lw, [0, 0, -0.165])
    R_pel = R_lw @ _rot("x", q[..., 2])
    msum = 5.854 * np.zeros_like(p_lw) + 3.054 * np.array([0, 0, 0.19]) + 2.262 * p_lw + 6.616 * p_pel
    feet, hands = [], []
    for L in LEGS:
        j = L["j"]
        p_th = p_pel + _mv(R_pel, [0, L["y"], -0.04])
        R_th = R_pel @ _rot(L["ax"][0], q[..., j[0]]) @ _rot(L["ax"][1], q[..., j[1]]) @ _rot(L["ax"][2], q[..., j[2]])
        p_sh = p_th + _mv(R_th, [0, L["ys"], -0.403])
        R_sh = R_th @ _rot(L["ax"][3], q[..., j[3]])
        p_ft = p_sh + _mv(R_sh, [0, 0, -0.39])
        msum = msum + 4.752 * (p_th + _mv(R_th, [0, 0, -0.2])) + 2.756 * (p_sh + _mv(R_sh, [0, 0, -0.2])) \
            + 1.131 * (p_ft + _mv(R_sh, [0.04, 0, -0.03]))
        feet.append(p_ft)
    for A in ARMS:
        j, s = A["j"], A["s"]
        p_ua = np.broadcast_to(np.array([0.0, A["y"], 0.06]), q.shape[:-1] + (3,))
        R_ua = _rot(A["ax"][0], q[..., j[0]]) @ _rot(A["ax"][1], q[..., j[1]])
        p_la = p_ua + _mv(R_ua, [0.18, s * 0.18, -0.18])
        R_la = R_ua @ _rot(A["ax"][2], q[..., j[2]])
        p_hd = p_la + _mv(R_la, [0.18, -s * 0.18, 0.18])
        msum = msum + 1.661 * (p_ua + _mv(R_ua, [0.09, s * 0.09, -0.09])) + \
            0.961 * (p_la + _mv(R_la, [0.09, -s * 0.09, 0.09])) + 0.268 * p_hd
        hands.append(p_hd)
    return np.stack(feet + hands, axis=-2), msum / M_TOT, p_pel


def _jacobians(q):
    base, com, p_pel = _fk(q)
    Jp = np.zeros(base.shape + (21,))
    Jc = np.zeros(com.shape + (21,))
    eps = 1e-3
    for j in range(21):
        dq = q.copy(); dq[..., j] += eps
        pts, c, _ = _fk(dq)
        Jp[..., j] = (pts - base) / eps
        Jc[..., j] = (c - com) / eps
    return base, com, p_pel, Jp, Jc


def _unit(u):
    n = np.sqrt(np.sum(u * u, axis=-1, keepdims=True))
    fb = np.zeros_like(u); fb[..., 2] = 1.0
    return np.where(n > 1e-6, u / np.maximum(n, 1e-6), fb)


def _cross(a, b):
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1], a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


def _tilt(u):
    """World-to-torso rotation Rt with Rt e_z = u and no yaw (heading is unobserved)."""
    kx, ky, c = -u[..., 1], u[..., 0], u[..., 2]
    Z = np.zeros_like(c)
    Kx = np.stack([np.stack([Z, Z, ky], -1), np.stack([Z, Z, -kx], -1), np.stack([-ky, kx, Z], -1)], -2)
    return np.eye(3) + Kx + (Kx @ Kx) / np.maximum(1.0 + c, 1e-2)[..., None, None]


def do_simulation(observation, action):
    obs = np.clip(np.asarray(observation, float), -1e3, 1e3)
    a = np.clip(np.asarray(action, float), -1.0, 1.0)
    q0, qd = obs[..., 0:21].copy(), obs[..., 46:67].copy()
    q = q0.copy()
    u = _unit(obs[..., 34:37])
    z_t = obs[..., 21] - 0.19 * u[..., 2]
    v_com, v_root, w = obs[..., 37:40].copy(), obs[..., 40:43].copy(), obs[..., 43:46].copy()
    tau_m = np.zeros_like(q); tau_m[..., A_IDX] = GEAR * a
    kin0, c, p_pel, Jp, Jc = _jacobians(q0)
    # contact points in torso frame: extremities from the observation, head/torso/pelvis fixed
    ext = obs[..., 22:34]
    pts = np.stack([ext[..., 9:12], ext[..., 3:6], ext[..., 6:9], ext[..., 0:3],
                    np.broadcast_to(np.array([0, 0, 0.19]), u.shape), np.zeros_like(u), p_pel], axis=-2)
    Jall = np.concatenate([Jp, np.zeros(Jp.shape[:-3] + (3, 3, 21))], axis=-3)   # (..., 7, 3, 21)
    Rt = _tilt(u); R = np.swapaxes(Rt, -1, -2)
    m_int = _mv(R, _cross(w, c) + np.einsum("...ij,...j->...i", Jc, qd))
    for _ in range(N_SUB):
        Jq = np.einsum("...pij,...j->...pi", Jall, qd)                         # joint part of point vel
        vb = _cross(w[..., None, :], pts)                                       # rotation part
        z = z_t[..., None] + np.einsum("...i,...pi->...p", u, pts)
        vz_body = v_root[..., None, 2] + np.einsum("...i,...pi->...p", u, vb)
        vz_full = vz_body + np.einsum("...i,...pi->...p", u, Jq)
        pen = RADII - z
        act = pen > 0
        N_body = np.where(act, np.clip(K_C * pen - C_C * vz_full, 0.0, N_MAX), 0.0)
        N_joint = np.where(act, np.clip(K_C * pen - C_C * vz_body, 0.0, N_MAX), 0.0)
        vw = v_root[..., None, :] + np.einsum("...ij,...pj->...pi", R, vb + Jq)
        ft = -C_T * vw[..., :2]
        mag = np.sqrt(np.sum(ft * ft, axis=-1))
        ft = ft * np.minimum(1.0, MU * N_body / np.maximum(mag, 1e-9))[..., None]
        Fw = np.concatenate([ft, N_body[..., None]], axis=-1)
        Fw_j = np.concatenate([ft, N_joint[..., None]], axis=-1)
        Fb = np.einsum("...ij,...pj->...pi", Rt, Fw)
        Fb_j = np.einsum("...ij,...pj->...pi", Rt, Fw_j)
        # joints
        tau_c = np.einsum("...pij,...pi->...j", Jall, Fb_j)
        dzdq = np.einsum("...i,...pij->...pj", u, Jall)
        b_c = C_C * np.sum(act[..., None] * dzdq ** 2, axis=-2)
        qd = (qd + H * (tau_m + tau_c - K_J * q) / I_J) / (1.0 + H * (B_J + b_c) / I_J + H * H * K_J / I_J)
        qd = np.clip(qd, -100.0, 100.0)
        dq = H * qd
        q = q + dq
        over, under = q > HI, q < LO
        q = np.where(over, HI + 0.75 * (q - HI), np.where(under, LO + 0.75 * (q - LO), q))
        qd = np.where(over, np.minimum(qd, 0.0), np.where(under, np.maximum(qd, 0.0), qd))
        pts = pts + np.einsum("...pij,...j->...pi", Jall, dq)
        c = c + np.einsum("...ij,...j->...i", Jc, dq)
        # whole body
        dv_com = H * (np.array([0.0, 0.0, -G]) + np.sum(Fw, axis=-2) / M_TOT)
        v_com = np.clip(v_com + dv_com, -50, 50)
        torque = np.sum(_cross(pts - c[..., None, :], Fb), axis=-2)
        tau_abd = tau_m[..., 0:3] - K_J[0:3] * q[..., 0:3] - B_J[0:3] * qd[..., 0:3]
        react = np.stack([tau_abd[..., 2], tau_abd[..., 1], tau_abd[..., 0]], axis=-1)
        w = np.clip(w + H * torque / I_WHOLE - H * react / I_UPPER, -50, 50)
        u = _unit(u + H * _cross(u, w))
        Rt = _tilt(u); R = np.swapaxes(Rt, -1, -2)
        m_new = _mv(R, _cross(w, c) + np.einsum("...ij,...j->...i", Jc, qd))
        v_root = np.clip(v_root + dv_com - (m_new - m_int), -50, 50)
        m_int = m_new
        z_t = z_t + H * v_root[..., 2]
    kin1, _, _ = _fk(q)
    dk = kin1 - kin0                      # rows: r_foot, l_foot, r_hand, l_hand
    nxt = obs.copy()
    nxt[..., 0:21] = q
    nxt[..., 21] = np.clip(z_t + 0.19 * u[..., 2], -10, 10)
    nxt[..., 22:25] = ext[..., 0:3] + dk[..., 3, :]
    nxt[..., 25:28] = ext[..., 3:6] + dk[..., 1, :]
    nxt[..., 28:31] = ext[..., 6:9] + dk[..., 2, :]
    nxt[..., 31:34] = ext[..., 9:12] + dk[..., 0, :]
    nxt[..., 34:37] = u
    nxt[..., 37:40], nxt[..., 40:43], nxt[..., 43:46] = v_com, v_root, w
    nxt[..., 46:67] = qd
    return np.nan_to_num(nxt, nan=0.0, posinf=1e3, neginf=-1e3)
