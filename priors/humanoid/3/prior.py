import math
import numpy as np

DT, G, M = 0.05, 9.81, 40.84
PERM = np.array([1, 0, 2, 3, 4, 5, 6, 8, 7, 9, 10, 11, 12, 14, 13, 15, 16, 17, 18, 19, 20])
GEAR = np.array([40, 40, 40, 40, 40, 120, 80, 20, 20, 40, 40, 120, 80, 20, 20, 20, 20, 40, 20, 20, 40], float)
STIFF = np.array([20, 10, 10, 10, 10, 20, 1, 6, 3, 10, 10, 20, 1, 6, 3, 1, 1, 0, 1, 1, 0], float)
DAMP = np.array([5, 5, 5, 5, 5, 5, .2, .2, .2, 5, 5, 5, .2, .2, .2, .2, .2, .2, .2, .2, .2])
B_LOAD = np.array([3, 3, 3, 3, 3, 3, 3, .5, .5, 3, 3, 3, 3, .5, .5, .5, .5, .5, .5, .5, .5])
INERT = np.array([.3, 1.5, 1.5, 1.0, .08, 1.0, .25, .03, .03, 1.0, .08, 1.0, .25, .03, .03, .12, .12, .04, .12, .12, .04])
LO = np.array([-.785398, -1.308997, -.610865, -.436332, -1.047198, -1.919862, -2.792527, -.872665, -.872665,
               -.436332, -1.047198, -2.094395, -2.792527, -.872665, -.872665, -1.48353, -1.48353, -1.570796,
               -1.047198, -1.047198, -1.570796])
HI = np.array([.785398, .523599, .610865, .087266, .610865, .349066, .034907, .872665, .872665, .087266, .610865,
               .349066, .034907, .872665, .872665, 1.047198, 1.047198, .872665, 1.48353, 1.48353, .872665])
I_COM = np.array([3.5, 3.5, 0.6])
I_UPPER = 1.2
F_MAX = 4.0 * M * G
MU = 1.0
SOLE = 0.08                    # foot body origin height when the sole touches (guess)
BODY_PTS = [((0.0, 0.0, 0.0), 0.07), ((0.0, 0.0, 0.19), 0.09)]   # torso, head (+ pelvis from FK)


def _R(axis, ang):
    a = np.asarray(axis, float); a = a / np.linalg.norm(a)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    c, s = np.cos(ang)[..., None, None], np.sin(ang)[..., None, None]
    return np.eye(3) + s * K + (1 - c) * (K @ K)


def _mv(Rm, v):
    v = np.asarray(v, float)
    if v.ndim == 1:
        return Rm @ v
    return np.einsum("...ij,...j->...i", Rm, v)


X, Y, Z = (1, 0, 0), (0, 1, 0), (0, 0, 1)


def _fk(q):
    shp = q.shape[:-1]
    R_lw = _R(Z, q[..., 0]) @ _R(Y, q[..., 1])
    p_lw = np.broadcast_to(np.array([-0.01, 0.0, -0.26]), shp + (3,))
    p_pel = p_lw + _mv(R_lw, [0, 0, -0.165])
    R_pel = R_lw @ _R(X, q[..., 2])
    out = {"pel": p_pel}
    msum = 3.054 * np.array([0, 0, 0.19]) + 2.262 * p_lw + 6.616 * p_pel
    for name, side, j in (("r", -1.0, 3), ("l", 1.0, 9)):
        hip = p_pel + _mv(R_pel, [0, 0.1 * side, -0.04])
        R_th = R_pel @ _R((-side, 0, 0), q[..., j]) @ _R((0, 0, -side), q[..., j + 1]) @ _R(Y, q[..., j + 2])
        knee = hip + _mv(R_th, [0, 0, -0.403])
        R_sh = R_th @ _R((0, -1, 0), q[..., j + 3])
        foot = knee + _mv(R_sh, [0, 0, -0.39])
        out[name + "hip"], out[name + "knee"], out[name + "foot"] = hip, knee, foot
        msum = msum + 4.752 * 0.5 * (hip + knee) + 2.756 * 0.5 * (knee + foot) + 1.131 * foot
    for name, side, j in (("r", -1.0, 15), ("l", 1.0, 18)):
        sh = np.broadcast_to(np.array([0.0, 0.17 * side, 0.06]), shp + (3,))
        R_ua = _R((0, -side, 0) if side > 0 else Y, q[..., j]) @ _R(X, q[..., j + 1])
        elbow = sh + _mv(R_ua, [0.18, 0.18 * side, -0.18])
        R_la = R_ua @ _R((0, -1, -side), q[..., j + 2])
        hand = elbow + _mv(R_la, [0.18, -0.18 * side, 0.18])
        out[name + "hand"] = hand
        msum = msum + 1.661 * 0.5 * (sh + elbow) + 0.961 * 0.5 * (elbow + hand) + 0.268 * hand
    out["com"] = msum / M
    return out


def _unit(v):
    n = np.sqrt(np.sum(v * v, -1, keepdims=True))
    d = np.zeros_like(v); d[..., 2] = 1.0
    return np.where(n > 1e-6, v / np.maximum(n, 1e-6), d)


def _cross(a, b):
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1], a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], -1)


def _tilt(u):
    """World-from-torso rotation R_y(beta) R_x(gamma) from the vertical; heading taken as zero."""
    beta = np.arctan2(-u[..., 0], u[..., 2])
    gamma = np.arctan2(u[..., 1], np.sqrt(u[..., 0] ** 2 + u[..., 2] ** 2))
    return _R(Y, beta) @ _R(X, gamma)


def _joint_half_step(q, qd, tau_ext, h):
    b = DAMP + B_LOAD
    T = INERT / b
    vstar = (tau_ext - STIFF * q) / b
    e = np.exp(-h / T)
    q_new = q + vstar * h + (qd - vstar) * T * (1 - e)
    qd_new = vstar + (qd - vstar) * e
    over, under = q_new > HI, q_new < LO
    qd_new = np.where(over, np.minimum(qd_new, 0), np.where(under, np.maximum(qd_new, 0), qd_new))
    return np.clip(q_new, LO, HI), np.clip(qd_new, -60, 60)


def do_simulation(observation, action):
    o = np.clip(np.asarray(observation, float), -1e3, 1e3)
    a = np.clip(np.asarray(action, float), -1, 1)
    q0, qd0 = o[..., 0:21], o[..., 46:67]
    u0 = _unit(o[..., 34:37])
    z_t = o[..., 21] - 0.19 * u0[..., 2]
    v_com, vr0, w0 = o[..., 37:40], o[..., 40:43], o[..., 43:46]
    ext = o[..., 22:34]
    feet0 = {"l": ext[..., 3:6], "r": ext[..., 9:12]}
    R0 = _tilt(u0)
    kin0 = _fk(q0)
    # Step 1-2: motor torques and stance loads
    tau_m = np.zeros_like(q0); tau_m[..., PERM] = GEAR * a
    stance = {s: (z_t + np.sum(u0 * feet0[s], -1)) < SOLE for s in "lr"}
    n_st = stance["l"].astype(float) + stance["r"].astype(float)
    tau = tau_m.copy()
    for s, jh in (("r", 5), ("l", 11)):
        F = np.where(stance[s], M * G / np.maximum(n_st, 1.0), 0.0)
        dx_h = _mv(R0, feet0[s] - (kin0[s + "foot"] - kin0[s + "hip"]) * 0 - kin0[s + "hip"])[..., 0]
        dx_k = _mv(R0, kin0[s + "foot"] - kin0[s + "knee"])[..., 0]
        tau[..., jh] += -F * dx_h
        tau[..., jh + 1] += F * dx_k
    # Step 3: first-order joint response in two half steps
    q, qd = _joint_half_step(q0, qd0, tau, DT / 2)
    q1, qd1 = _joint_half_step(q, qd, tau, DT / 2)
    kin1 = _fk(q1)
    # Step 4: extremities
    d = {k: kin1[k] - kin0[k] for k in ("lhand", "lfoot", "rhand", "rfoot")}
    feet1 = {"l": feet0["l"] + d["lfoot"], "r": feet0["r"] + d["rfoot"]}
    c0, c1 = kin0["com"], kin1["com"]
    # support point (torso frame)
    wl, wr = stance["l"].astype(float), stance["r"].astype(float)
    any_st = n_st > 0
    den = np.maximum(n_st, 1.0)[..., None]
    ps0 = (wl[..., None] * feet0["l"] + wr[..., None] * feet0["r"]) / den
    ps1 = (wl[..., None] * feet1["l"] + wr[..., None] * feet1["r"]) / den
    # Step 9: angular velocity (inverted pendulum about the support, internal reactions)
    r_b = c0 - ps0
    r_w = _mv(R0, r_b)
    tau_w = _cross(r_w, np.broadcast_to(np.array([0, 0, -M * G]), r_w.shape))
    tau_b = np.einsum("...ji,...j->...i", R0, tau_w)
    I_piv = I_COM + M * (np.sum(r_b * r_b, -1, keepdims=True) - r_b * r_b)
    hip_t = lambda s, j: np.stack([-s * (tau_m[..., j] - STIFF[j] * q0[..., j]), tau_m[..., j + 2] - STIFF[j + 2] * q0[..., j + 2],
                                   -s * (tau_m[..., j + 1] - STIFF[j + 1] * q0[..., j + 1])], -1)
    hip_react = wr[..., None] * hip_t(-1.0, 3) + wl[..., None] * hip_t(1.0, 9)
    abd = tau_m[..., 0:3] - STIFF[0:3] * q0[..., 0:3] - DAMP[0:3] * qd0[..., 0:3]
    abd_react = np.stack([abd[..., 2], abd[..., 1], abd[..., 0]], -1)
    alpha = np.where(any_st[..., None], (tau_b - hip_react) / I_piv, 0.0) - abd_react / I_UPPER
    w1 = np.clip(w0 + DT * alpha, -40, 40)
    wm = 0.5 * (w0 + w1)
    # Step 10: orientation
    th = -wm * DT
    ang = np.sqrt(np.sum(th * th, -1, keepdims=True))
    k = th / np.maximum(ang, 1e-9)
    u1 = _unit(u0 * np.cos(ang) + _cross(k, u0) * np.sin(ang) + k * np.sum(k * u0, -1, keepdims=True) * (1 - np.cos(ang)))
    R1 = _tilt(u1)
    # Step 7-8: COM velocity with unilateral stance supports
    rel0, rel1 = _mv(R0, c0 - ps0), _mv(R1, c1 - ps1)
    v_kin = (rel1 - rel0) / DT
    vz_free = v_com[..., 2] - G * DT
    vz_st = np.minimum(np.maximum(v_kin[..., 2], vz_free), v_com[..., 2] + (F_MAX / M - G) * DT)
    vz = np.where(any_st, vz_st, vz_free)
    dvh = v_kin[..., :2] - v_com[..., :2]
    lim = MU * G * DT
    mag = np.sqrt(np.sum(dvh * dvh, -1, keepdims=True))
    dvh = dvh * np.minimum(1.0, lim / np.maximum(mag, 1e-9))
    vh = v_com[..., :2] + np.where(any_st[..., None], dvh, 0.0)
    v1 = np.concatenate([vh, vz[..., None]], -1)
    # Step 11-12: root velocity, height, floor contact of the body
    vr1 = v1 - _mv(R1, _cross(w1, c1) + (c1 - c0) / DT)
    z1 = z_t + DT * 0.5 * (vr0[..., 2] + vr1[..., 2])
    pts = [(np.broadcast_to(np.array(p), u1.shape), r) for p, r in BODY_PTS] + [(kin1["pel"], 0.09)]
    on_floor = np.zeros(z1.shape, bool)
    for p, r in pts:
        gap = (r - 0.01) - (z1 + np.sum(u1 * p, -1))
        on_floor |= gap > 0
        z1 = z1 + np.maximum(gap, 0.0)
    for s in "lr":
        gap = (SOLE - 0.03) - (z1 + np.sum(u1 * feet1[s], -1))
        z1 = z1 + np.where(stance[s], np.maximum(gap, 0.0), 0.0)
    damp = math.exp(-DT / 0.15)
    fl = on_floor[..., None]
    v1 = np.where(fl, np.concatenate([v1[..., :2] * damp, np.maximum(v1[..., 2:], 0.0)], -1), v1)
    w1 = np.where(fl, w1 * damp, w1)
    vr1 = np.where(fl, v1 - _mv(R1, _cross(w1, c1) + (c1 - c0) / DT), vr1)
    out = o.copy()
    out[..., 0:21] = q1
    out[..., 21] = np.clip(z1 + 0.19 * u1[..., 2], -10, 10)
    out[..., 22:25] = ext[..., 0:3] + d["lhand"]
    out[..., 25:28] = feet1["l"]
    out[..., 28:31] = ext[..., 6:9] + d["rhand"]
    out[..., 31:34] = feet1["r"]
    out[..., 34:37] = u1
    out[..., 37:40] = np.clip(v1, -50, 50)
    out[..., 40:43] = np.clip(vr1, -50, 50)
    out[..., 43:46] = w1
    out[..., 46:67] = qd1
    return np.nan_to_num(out, nan=0.0, posinf=1e3, neginf=-1e3)
