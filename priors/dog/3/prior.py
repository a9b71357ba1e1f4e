import math
import numpy as np

DT, G, M = 0.03, 9.81, 10.2
TAU_A = 0.05
DECAY_A = math.exp(-DT / TAU_A)
MEAN_A = (TAU_A / DT) * (1.0 - DECAY_A)          # weight of the old activation in the step-mean torque
I_BODY = np.array([0.2, 0.7, 0.55])
COM = np.array([-0.08, 0.0, 0.03])
K_LEG, B_LEG, F_CAP, MU = 8.0e3, 150.0, 800.0, 1.0
SHARE_REAR, SHARE_NECK = 0.4, 0.25
N_BODY = 3
GAIN = np.array([60, 40, 40, 20, 20, 14, .5, .5, 10, 10, 40, 30, 20, 2, 10, 10, 40, 30, 20, 2,
                 10, 3, 30, 30, 30, 30, 30, 20, 10, 2, 30, 30, 30, 30, 30, 20, 10, 2], float)

# ---- joint table: (stiffness, damping, inertia, lo, hi) -------------------------------------------
SP = "ebtebtebteb"
SPR = {"e": 0.427606, "b": 0.366519, "t": 0.285065}
NECK = {"e": (-0.305433, 1.069014), "b": (-0.610865, 0.610865), "t": (-0.407238, 0.407238)}
HIND = [(5, .5, .03, -.349066, .349066), (5, .5, .03, -.523599, 1.570796), (5, .5, .035, -2.268928, 1.047198),
        (.1, .5, .008, -2.094395, .174533), (.1, .3, 1e-3, -1.745329, .349066), (2, .02, 1.1e-4, -.261799, 1.22173)]
FORE = [(10, 1.5, .012, -.261799, .610865), (10, 1.5, .012, -.261799, .349066), (10, 1.5, .012, -.523599, .523599),
        (5, 1, .006, -.523599, .261799), (5, 1, .006, -.698132, 1.047198), (.1, .3, .002, -1.745329, .523599),
        (.1, .2, 3e-4, -1.919862, .174533), (1, .02, 1.2e-4, -.261799, 1.745329)]
TAIL_B = [.403203, .347395, .278256, .281157, .264653, .265984, .256025, .254404, .251124, .248129, .250955,
          .244316, .241788, .229092, .22721, .217458, .213124, .207091, .203151, .200735, .200094]
rows = [(45.0 if c != "e" else 30.0, 3.0, 0.06, -SPR[c], SPR[c]) for c in SP] + HIND + HIND
rows += [(b / 5.0, b, 1e-4 + 1.5e-3 * (1 - i / 21.0) ** 2, -.261799, .261799) for i, b in enumerate(TAIL_B)]
rows += [(4.0, 3.0, 0.03, NECK[c][0], NECK[c][1]) for c in SP]
rows += [(2.0, 0.2, 2e-3, -.261799, .523599), (2.0, 0.2, 3e-4, -.261799, .349066)] + FORE + FORE
JT = np.array(rows, float)
K_J, B_J, I_J, LO, HI = JT.T

# actuator -> joint moment arms (tendon coefficients taken as 1)
A_MAP = np.zeros((38, 73))
for a, js in {0: [0, 3, 6, 9], 1: [1, 4, 7, 10], 2: [2, 5, 8], 3: [44, 47, 50, 53], 4: [45, 48, 51, 54],
              5: [46, 49, 52], 6: range(23, 44, 2), 7: range(24, 43, 2)}.items():
    A_MAP[a, list(js)] = 1.0
for a, j in list(zip(range(8, 20), range(11, 23))) + [(20, 55), (21, 56)] + list(zip(range(22, 38), range(57, 73))):
    A_MAP[a, j] = 1.0


def _expm(Mt):
    nrm = float(np.max(np.sum(np.abs(Mt), axis=-1)))
    s = max(0, int(math.ceil(math.log2(max(nrm, 1e-12)))) + 1)
    X = Mt / (2.0 ** s)
    E = np.broadcast_to(np.eye(Mt.shape[-1]), Mt.shape).copy()
    term = E.copy()
    for k in range(1, 14):
        term = term @ X / k
        E = E + term
    for _ in range(s):
        E = E @ E
    return E


# exact discretisation of I q'' + b q' + k q = tau over DT (per joint)
_Aug = np.zeros((73, 3, 3))
_Aug[:, 0, 1] = 1.0
_Aug[:, 1, 0] = -K_J / I_J
_Aug[:, 1, 1] = -B_J / I_J
_Aug[:, 1, 2] = 1.0 / I_J
_E = _expm(_Aug * DT)
PHI, GAM = _E[:, :2, :2], _E[:, :2, 2]

LEGS = [dict(j=[13, 14, 15], att=(-0.018, 0.047, -0.0126), seg=[(-.023, -.167), (-.179, -.138), (-.015, -.12)],
             load=[(14, 0.12), (15, 0.08)], fr="p", f=169, t=183, tip=0.032),
        dict(j=[19, 20, 21], att=(-0.018, -0.047, -0.0126), seg=[(-.023, -.167), (-.179, -.138), (-.015, -.12)],
             load=[(20, 0.12), (21, 0.08)], fr="p", f=172, t=184, tip=0.032),
        dict(j=[59, 61, 62, 63], att=(0.08, 0.02, 0.14), seg=[(.075, -.13), (-.05, -.145), (.003, -.19), (.02, -.06)],
             load=[(62, 0.06), (63, 0.04)], fr="t", f=175, t=181, tip=0.0286),
        dict(j=[67, 69, 70, 71], att=(0.08, -0.02, 0.14), seg=[(.075, -.13), (-.05, -.145), (.003, -.19), (.02, -.06)],
             load=[(70, 0.06), (71, 0.04)], fr="t", f=178, t=182, tip=0.0286)]
R_FOOT = 0.02
LUMBAR_AX = [("y" if c == "e" else "z" if c == "b" else "x") for c in SP]
NECK_AX = LUMBAR_AX + ["y"]
NECK_J = list(range(44, 55)) + [55]


def _unit(v):
    n = np.sqrt(np.sum(v * v, axis=-1, keepdims=True))
    d = np.zeros_like(v); d[..., 2] = 1.0
    return np.where(n > 1e-6, v / np.maximum(n, 1e-6), d)


def _cross(a, b):
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1], a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


def _rot(ax, ang):
    c, s = np.cos(ang), np.sin(ang)
    o, z = np.ones_like(ang), np.zeros_like(ang)
    if ax == "x":
        m = [[o, z, z], [z, c, -s], [z, s, c]]
    elif ax == "y":
        m = [[c, z, s], [z, o, z], [-s, z, c]]
    else:
        m = [[c, -s, z], [s, c, z], [z, z, o]]
    return np.stack([np.stack(r, -1) for r in m], -2)


def _chain_rot(q, joints, axes):
    R = _rot("x", np.zeros(q.shape[:-1]))
    for j, ax in zip(joints, axes):
        R = R @ _rot(ax, q[..., j])
    return R


def _rotate_vec(u, w, h):
    """Exact rotation of a body-frame world-fixed vector: u' = exp(-[w]h) u."""
    th = -w * h
    ang = np.sqrt(np.sum(th * th, axis=-1, keepdims=True))
    k = th / np.maximum(ang, 1e-9)
    c, s = np.cos(ang), np.sin(ang)
    return _unit(u * c + _cross(k, u) * s + k * np.sum(k * u, axis=-1, keepdims=True) * (1 - c))


def _legs(q, qd, u_t, u_p, h_t, h_p, v, w):
    """Virtual leg forces, lever arms, no-slip velocities and pitch angles."""
    res = []
    for L in LEGS:
        u, hb = (u_p, h_p) if L["fr"] == "p" else (u_t, h_t)
        x = np.full(q.shape[:-1], L["att"][0]); z = np.full(q.shape[:-1], L["att"][2])
        phi = np.zeros_like(x); pts = []
        for k, (sx, sz) in enumerate(L["seg"]):
            pts.append((x, z))
            phi = phi + q[..., L["j"][k]]
            x, z = x + sx * np.cos(phi) + sz * np.sin(phi), z - sx * np.sin(phi) + sz * np.cos(phi)
        d = np.stack([x - L["att"][0], np.zeros_like(x), z - L["att"][2]], -1)
        h_foot = hb + np.sum(u * np.array(L["att"]), -1) + np.sum(u * d, -1)
        rel_x = sum((z - zj) * qd[..., j] for (xj, zj), j in zip(pts, L["j"]))
        rel_h = sum((u[..., 0] * (z - zj) - u[..., 2] * (x - xj)) * qd[..., j] for (xj, zj), j in zip(pts, L["j"]))
        r = np.stack([x, np.full_like(x, L["att"][1]), z], -1) + (np.array([-0.349, 0, 0.061]) if L["fr"] == "p" else 0.0)
        comp = R_FOOT - h_foot
        comp_rate = -(np.sum(u_t * v, -1) + np.sum(_cross(u_t, w) * r, -1) + rel_h)
        F = np.where(comp > 0, np.clip(K_LEG * comp + B_LEG * comp_rate, 0.0, F_CAP), 0.0)
        res.append(dict(F=F, r=r - COM, v_ns=-rel_x, phi=phi, L=L))
    for hb, rad, r in ((h_t, 0.11, np.zeros(3)), (h_p, 0.08, np.array([-0.349, 0, 0.061]))):
        comp = rad - hb
        F = np.where(comp > 0, np.clip(K_LEG * comp - B_LEG * np.sum(u_t * v, -1), 0.0, F_CAP), 0.0)
        res.append(dict(F=F, r=np.broadcast_to(r - COM, v.shape), v_ns=np.zeros_like(F), phi=None, L=None))
    return res


def do_simulation(observation, action):
    o = np.clip(np.asarray(observation, float), -1e3, 1e3)
    u_cmd = np.clip(np.asarray(action, float), -1.0, 1.0)
    q0, qd0, act0 = o[..., 0:73], o[..., 73:146], o[..., 185:223]
    h_t, h_p = o[..., 146], o[..., 147]
    u_s, u_t, u_p = _unit(o[..., 148:151]), _unit(o[..., 151:154]), _unit(o[..., 154:157])
    v, gyro = o[..., 157:160], o[..., 166:169]
    # Step 1-2: activation and step-mean motor torque
    act1 = u_cmd + (act0 - u_cmd) * DECAY_A
    tau = (GAIN * (u_cmd + (act0 - u_cmd) * MEAN_A)) @ A_MAP
    # Step 5: stance load from the legs at the start of the step
    legs0 = _legs(q0, qd0, u_t, u_p, h_t, h_p, v, gyro)
    for c in legs0[:4]:
        for j, lever in c["L"]["load"]:
            tau[..., j] = tau[..., j] - c["F"] * lever
    # Step 3-4: exact joint response and limits
    q1 = PHI[:, 0, 0] * q0 + PHI[:, 0, 1] * qd0 + GAM[:, 0] * tau
    qd1 = PHI[:, 1, 0] * q0 + PHI[:, 1, 1] * qd0 + GAM[:, 1] * tau
    over, under = q1 > HI, q1 < LO
    q1 = np.where(over, HI + 0.1 * np.minimum(q1 - HI, 0.5), np.where(under, LO - 0.1 * np.minimum(LO - q1, 0.5), q1))
    qd1 = np.where(over, np.minimum(qd1, 0.0), np.where(under, np.maximum(qd1, 0.0), qd1))
    qd1 = np.clip(qd1, -80.0, 80.0)

    def rel_rates(qd):
        wl = np.stack([qd[..., [2, 5, 8]].sum(-1), qd[..., [0, 3, 6, 9]].sum(-1), qd[..., [1, 4, 7, 10]].sum(-1)], -1)
        wn = np.stack([qd[..., [46, 49, 52]].sum(-1), qd[..., [44, 47, 50, 53, 55]].sum(-1),
                       qd[..., [45, 48, 51, 54]].sum(-1)], -1)
        return wl, wn

    wl0, wn0 = rel_rates(qd0)
    Om = gyro + SHARE_REAR * wl0 + SHARE_NECK * wn0
    R_l0, R_n0 = _chain_rot(q0, range(11), LUMBAR_AX), _chain_rot(q0, NECK_J, NECK_AX)
    r_tp = lambda R: np.array([-0.1235, 0, 0.093]) + np.einsum("...ij,j->...i", R, np.array([-0.225, 0, -0.032]))
    kin_p0 = np.einsum("...ji,...j->...i", R_l0, u_t)
    kin_s0 = np.einsum("...ji,...j->...i", R_n0, u_t)
    off0 = np.sum(u_t * r_tp(R_l0), -1)
    h_t0 = h_t
    # Steps 6-10: centroidal sub-steps
    hs = DT / N_BODY
    v0 = v.copy()
    spec = np.zeros_like(v); touch = [0.0] * 4
    w_t = gyro
    for i in range(N_BODY):
        s = (i + 0.5) / N_BODY
        qi, qdi = q0 + s * (q1 - q0), qd0 + s * (qd1 - qd0)
        legs = _legs(qi, qdi, u_t, u_p, h_t, h_p, v, w_t)
        Fz = sum(c["F"] for c in legs)
        Fb = Fz[..., None] * u_t
        # Step 8: friction-limited no-slip momentum exchange
        w_ns = sum(c["F"] * c["v_ns"] for c in legs[:4]) / np.maximum(Fz, 1e-6)
        dv_lim = MU * Fz * hs / M
        dvx = np.clip(w_ns - v[..., 0], -dv_lim, dv_lim) * (Fz > 0)
        dvy = np.clip(-v[..., 1], -dv_lim, dv_lim) * (Fz > 0)
        Ff = np.stack([dvx, dvy, np.zeros_like(dvx)], -1) * (M / hs)
        Fb = Fb + Ff
        torque = sum(_cross(c["r"], c["F"][..., None] * u_t) for c in legs) + _cross(COM * 0 + np.array([0, 0, -0.35]), Ff)
        Om = np.clip(Om + hs * (torque - _cross(Om, I_BODY * Om)) / I_BODY, -30, 30)
        wl, wn = rel_rates(qdi)
        w_t = Om - SHARE_REAR * wl - SHARE_NECK * wn
        a_b = Fb / M - G * u_t - _cross(w_t, v)
        v = np.clip(v + hs * a_b, -20, 20)
        spec = spec + (Fb / M) / N_BODY
        h_t = h_t + hs * np.sum(u_t * v, -1)
        u_t = _rotate_vec(u_t, w_t, hs)
        for k in range(4):
            touch[k] = touch[k] + legs[k]["F"] / N_BODY
        last = legs
    wl1, wn1 = rel_rates(qd1)
    gyro1 = np.clip(Om - SHARE_REAR * wl1 - SHARE_NECK * wn1, -30, 30)
    # Steps 11-12: composed orientations and pelvis height
    R_l1, R_n1 = _chain_rot(q1, range(11), LUMBAR_AX), _chain_rot(q1, NECK_J, NECK_AX)
    u_p1 = _unit(u_p + np.einsum("...ji,...j->...i", R_l1, u_t) - kin_p0)
    u_s1 = _unit(u_s + np.einsum("...ji,...j->...i", R_n1, u_t) - kin_s0)
    h_p1 = h_p + (h_t - h_t0) + (np.sum(u_t * r_tp(R_l1), -1) - off0)
    out = o.copy()
    out[..., 0:73], out[..., 73:146] = q1, qd1
    out[..., 146], out[..., 147] = np.clip(h_t, -5, 5), np.clip(h_p1, -5, 5)
    out[..., 148:151], out[..., 151:154], out[..., 154:157] = u_s1, u_t, u_p1
    out[..., 157:160] = v
    out[..., 160:163] = spec
    out[..., 163:166] = o[..., 163:166] + (v - v0)
    out[..., 166:169] = gyro1
    # Step 14: lagged force and touch sensors
    lag = 1.0 - math.exp(-DT / 0.02)
    for k, c in enumerate(last[:4]):
        L = c["L"]
        u = u_p1 if L["fr"] == "p" else u_t
        fb = (L["tip"] * G - c["F"])[..., None] * u
        cp, sp = np.cos(c["phi"]), np.sin(c["phi"])
        target = np.stack([cp * fb[..., 0] - sp * fb[..., 2], fb[..., 1], sp * fb[..., 0] + cp * fb[..., 2]], -1)
        out[..., L["f"]:L["f"] + 3] = o[..., L["f"]:L["f"] + 3] + lag * (target - o[..., L["f"]:L["f"] + 3])
        out[..., L["t"]] = o[..., L["t"]] + lag * (touch[k] - o[..., L["t"]])
    out[..., 185:223] = act1
    return np.nan_to_num(out, nan=0.0, posinf=1e3, neginf=-1e3)
