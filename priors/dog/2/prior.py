import math
import numpy as np

H = 0.005           # physics step
N_SUB = 6           # physics steps per agent step (2 x 3)
G = 9.81
M_TOT = 10.2        # total dog mass (sum of body masses)
I_BODY = np.array([0.12, 0.5, 0.5])     # whole-body inertia about the COM, torso axes
COM = np.array([-0.085, 0.0, 0.03])     # COM in torso frame
R_TP = np.array([-0.349, 0.0, 0.061])   # torso -> pelvis offset in torso frame
ALPHA_ACT = 1.0 - H / 0.05              # explicit Euler filter factor per physics step
K_GROUND, C_GROUND, N_MAX = 2.0e4, 200.0, 400.0
MU, C_SLIP, R_FOOT = 1.0, 50.0, 0.02

GAINS = np.array([60, 40, 40, 20, 20, 14, 0.5, 0.5, 10, 10, 40, 30, 20, 2, 10, 10, 40, 30, 20, 2,
                  10, 3, 30, 30, 30, 30, 30, 20, 10, 2, 30, 30, 30, 30, 30, 20, 10, 2], dtype=float)


def _joint_tables():
    K = np.zeros(73); B = np.zeros(73); I = np.zeros(73); LO = np.zeros(73); HI = np.zeros(73)
    # lumbar: extend / bend / twist pattern
    for i, kind in enumerate("ebtebtebteb"):
        K[i] = 30.0 if kind == "e" else 45.0
        B[i] = 3.0
        I[i] = 0.05 if kind == "t" else 0.08
        r = {"e": 0.427606, "b": 0.366519, "t": 0.285065}[kind]
        LO[i], HI[i] = -r, r
    hk = [5, 5, 5, 0.1, 0.1, 2]; hb = [0.5, 0.5, 0.5, 0.5, 0.3, 0.02]
    hi_ = [0.02, 0.03, 0.035, 0.01, 0.0012, 0.00012]
    hr = [(-0.349066, 0.349066), (-0.523599, 1.570796), (-2.268928, 1.047198),
          (-2.094395, 0.174533), (-1.745329, 0.349066), (-0.261799, 1.22173)]
    for s in (11, 17):
        for j in range(6):
            K[s + j], B[s + j], I[s + j] = hk[j], hb[j], hi_[j]
            LO[s + j], HI[s + j] = hr[j]
    cd = [0.403203, 0.347395, 0.278256, 0.281157, 0.264653, 0.265984, 0.256025, 0.254404, 0.251124,
          0.248129, 0.250955, 0.244316, 0.241788, 0.229092, 0.22721, 0.217458, 0.213124, 0.207091,
          0.203151, 0.200735, 0.200094]
    for j in range(21):
        B[23 + j] = cd[j]; K[23 + j] = cd[j] / 5.0
        I[23 + j] = 1e-4 + 2e-3 * (1.0 - j / 21.0) ** 3
        LO[23 + j], HI[23 + j] = -0.261799, 0.261799
    for j, kind in enumerate("ebtebtebteb"):
        K[44 + j], B[44 + j] = 4.0, 3.0
        I[44 + j] = 0.05 - 0.035 * j / 10.0
        LO[44 + j], HI[44 + j] = {"e": (-0.305433, 1.069014), "b": (-0.610865, 0.610865),
                                  "t": (-0.407238, 0.407238)}[kind]
    K[55], B[55], I[55], LO[55], HI[55] = 2.0, 0.2, 2.1e-3, -0.261799, 0.523599
    K[56], B[56], I[56], LO[56], HI[56] = 2.0, 0.2, 3e-4, -0.261799, 0.349066
    fk = [10, 10, 10, 5, 5, 0.1, 0.1, 1]; fb = [1.5, 1.5, 1.5, 1, 1, 0.3, 0.2, 0.02]
    fi = [0.01, 0.015, 0.015, 0.005, 0.007, 0.003, 3e-4, 1.1e-4]
    fr = [(-0.261799, 0.610865), (-0.261799, 0.349066), (-0.523599, 0.523599), (-0.523599, 0.261799),
          (-0.698132, 1.047198), (-1.745329, 0.523599), (-1.919862, 0.174533), (-0.261799, 1.745329)]
    for s in (57, 65):
        for j in range(8):
            K[s + j], B[s + j], I[s + j] = fk[j], fb[j], fi[j]
            LO[s + j], HI[s + j] = fr[j]
    return K, B, I, LO, HI


def _actuator_matrix():
    A = np.zeros((38, 73))
    groups = {0: [0, 3, 6, 9], 1: [1, 4, 7, 10], 2: [2, 5, 8], 3: [44, 47, 50, 53], 4: [45, 48, 51, 54],
              5: [46, 49, 52], 6: list(range(23, 44, 2)), 7: list(range(24, 43, 2))}
    for a, js in groups.items():
        A[a, js] = 1.0 / len(js)          # tendon: length = mean of joint angles
    direct = list(zip(range(8, 14), range(11, 17))) + list(zip(range(14, 20), range(17, 23))) + \
        [(20, 55), (21, 56)] + list(zip(range(22, 30), range(57, 65))) + list(zip(range(30, 38), range(65, 73)))
    for a, j in direct:
        A[a, j] = 1.0
    return A


K_J, B_J, I_J, LO_J, HI_J = _joint_tables()
A_MAP = _actuator_matrix()

# limbs: pitch joints, attachment (x, y, z) in own frame, sagittal segments, distal masses,
# frame ('p' pelvis or 't' torso), force-sensor index, touch index, propulsion joints, tip mass
LIMBS = [
    dict(j=[13, 14, 15], att=(-0.018, 0.047, -0.0126), seg=[(-0.023, -0.167), (-0.179, -0.138), (-0.015, -0.120)],
         m=[0.98, 0.32, 0.12], frame="p", f=169, t=183, prop=[13], tip=0.032),
    dict(j=[19, 20, 21], att=(-0.018, -0.047, -0.0126), seg=[(-0.023, -0.167), (-0.179, -0.138), (-0.015, -0.120)],
         m=[0.98, 0.32, 0.12], frame="p", f=172, t=184, prop=[19], tip=0.032),
    dict(j=[59, 61, 62, 63], att=(0.08, 0.053, 0.14), seg=[(0.075, -0.13), (-0.05, -0.145), (0.003, -0.19), (0.02, -0.06)],
         m=[0.58, 0.40, 0.22, 0.058], frame="t", f=175, t=181, prop=[59, 61], tip=0.0286),
    dict(j=[67, 69, 70, 71], att=(0.08, -0.053, 0.14), seg=[(0.075, -0.13), (-0.05, -0.145), (0.003, -0.19), (0.02, -0.06)],
         m=[0.58, 0.40, 0.22, 0.058], frame="t", f=178, t=182, prop=[67, 69], tip=0.0286),
]


def _unit(u):
    n = np.sqrt(np.sum(u * u, axis=-1, keepdims=True))
    fallback = np.zeros_like(u); fallback[..., 2] = 1.0
    return np.where(n > 1e-6, u / np.maximum(n, 1e-6), fallback)


def _cross(a, b):
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                     a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


def _chain(q, limb):
    """Planar (x, z) chain in the limb's frame: joint positions, end point, final pitch."""
    x, z = np.full(q.shape[:-1], limb["att"][0]), np.full(q.shape[:-1], limb["att"][2])
    phi = np.zeros(q.shape[:-1])
    joints = []
    for k, (sx, sz) in enumerate(limb["seg"]):
        joints.append((x, z))
        phi = phi + q[..., limb["j"][k]]
        c, s = np.cos(phi), np.sin(phi)
        x, z = x + sx * c + sz * s, z - sx * s + sz * c
    return joints, (x, z), phi


def _limb_step(q, qd, u_limb, h_frame, u_t, v, w):
    """Ground contact for every limb: normal/tangential forces, joint loads, lever arms."""
    tau = np.zeros_like(q)
    inertia_add = np.zeros_like(q)
    out = []
    vz_body = np.sum(u_t * v, axis=-1)
    for limb in LIMBS:
        u = u_limb[limb["frame"]]
        hb = h_frame[limb["frame"]]
        joints, (xe, ze), phi = _chain(q, limb)
        ay = limb["att"][1]
        h_foot = hb + u[..., 0] * (xe - limb["att"][0]) + u[..., 2] * (ze - limb["att"][2]) + \
            u[..., 0] * limb["att"][0] + u[..., 1] * ay + u[..., 2] * limb["att"][2]
        r = np.stack([xe, np.full_like(xe, ay), ze], axis=-1)
        if limb["frame"] == "p":
            r = r + R_TP
        dh = []
        vz_joint = np.zeros_like(xe)
        for k, (xj, zj) in enumerate(joints):
            dx, dz = xe - xj, ze - zj
            d = u[..., 0] * dz - u[..., 2] * dx            # d h_foot / d q_j
            dh.append(d)
            jj = limb["j"][k]
            vz_joint = vz_joint + d * qd[..., jj]
            tau[..., jj] += -limb["m"][k] * G * 0.5 * d     # gravity on the distal part
        vz_foot = vz_body + np.sum(_cross(u_t, w) * r, axis=-1) + vz_joint
        pen = R_FOOT - h_foot
        N = np.where(pen > 0, K_GROUND * pen - C_GROUND * vz_foot, 0.0)
        N = np.clip(N, 0.0, N_MAX)
        s = np.clip(N / 25.0, 0.0, 1.0)
        for k in range(len(joints)):
            jj = limb["j"][k]
            tau[..., jj] += N * dh[k]                       # virtual work of the ground force
            inertia_add[..., jj] += 0.1 * s
        out.append(dict(N=N, r=r - COM, phi=phi, limb=limb, s=s))
    return tau, inertia_add, out


def _tangential(out, act, u, v):
    ex = np.zeros_like(u); ex[..., 0] = 1.0
    e_fwd = _unit(ex - u[..., :1] * u)
    v_h = v - np.sum(u * v, axis=-1, keepdims=True) * u
    forces = []
    for c in out:
        limb, N = c["limb"], c["N"]
        tq = sum(GAINS[A_MAP[:, j].argmax()] * act[..., A_MAP[:, j].argmax()] for j in limb["prop"])
        ft = (tq / 0.4 * (N > 0))[..., None] * e_fwd - C_SLIP * (N / (N + 1.0))[..., None] * v_h
        mag = np.sqrt(np.sum(ft * ft, axis=-1))
        scale = np.minimum(1.0, MU * N / np.maximum(mag, 1e-9))
        forces.append(N[..., None] * u + ft * scale[..., None])
    return forces


def _rotate_up(u, w, h):
    return _unit(u + h * _cross(u, w))


def do_simulation(observation, action):
    obs = np.clip(np.asarray(observation, dtype=float), -1e3, 1e3)
    ctrl = np.clip(np.asarray(action, dtype=float), -1.0, 1.0)
    q, qd = obs[..., 0:73].copy(), obs[..., 73:146].copy()
    h_t, h_p = obs[..., 146].copy(), obs[..., 147].copy()
    u_s, u_t, u_p = _unit(obs[..., 148:151]), _unit(obs[..., 151:154]), _unit(obs[..., 154:157])
    v, w = obs[..., 157:160].copy(), obs[..., 166:169].copy()
    act = obs[..., 185:223].copy()
    v0 = v.copy()
    acc_sum = np.zeros_like(v)
    N_sum = np.zeros(obs.shape[:-1] + (4,))
    last_forces, last_out = None, None
    lumb_x, lumb_y, lumb_z = [2, 5, 8], [0, 3, 6, 9], [1, 4, 7, 10]
    cerv_x, cerv_y, cerv_z = [46, 49, 52], [44, 47, 50, 53, 55], [45, 48, 51, 54]
    for _ in range(N_SUB):
        # actuator torques (force uses the current activation, then the filter advances)
        tau_act = (GAINS * act) @ A_MAP
        act = ctrl + ALPHA_ACT * (act - ctrl)
        # ground contact and limb loads
        tau_c, i_add, out = _limb_step(q, qd, {"p": u_p, "t": u_t}, {"p": h_p, "t": h_t}, u_t, v, w)
        forces = _tangential(out, act, u_t, v)
        # joints: implicit spring/damper integration
        inertia = I_J + i_add
        tau_ext = tau_act + tau_c
        qd = (qd + H * (tau_ext - K_J * q) / inertia) / (1.0 + H * B_J / inertia + H * H * K_J / inertia)
        qd = np.clip(qd, -60.0, 60.0)
        q = q + H * qd
        over, under = q > HI_J, q < LO_J
        q = np.where(over, HI_J + 0.75 * (q - HI_J), np.where(under, LO_J + 0.75 * (q - LO_J), q))
        qd = np.where(over, np.minimum(qd, 0.0), np.where(under, np.maximum(qd, 0.0), qd))
        # whole body: forces and torques in torso axes
        F = sum(forces)
        torque = sum(_cross(c["r"], f) for c, f in zip(out, forces))
        tau_joint = tau_act - K_J * q - B_J * qd
        react = np.stack([tau_joint[..., 2] + tau_joint[..., 46], tau_joint[..., 0] + tau_joint[..., 44],
                          tau_joint[..., 1] + tau_joint[..., 45]], axis=-1)
        torque = torque - 0.5 * react
        Iw = I_BODY * w
        w = np.clip(w + H * (torque - _cross(w, Iw)) / I_BODY, -30.0, 30.0)
        a_b = F / M_TOT - G * u_t - _cross(w, v)
        v = np.clip(v + H * a_b, -20.0, 20.0)
        acc_sum = acc_sum + F / M_TOT
        N_sum = N_sum + np.stack([c["N"] for c in out], axis=-1)
        # kinematics: heights and up vectors
        f_old = np.sum(0.5 * (u_t + u_p) * R_TP, axis=-1)
        h_t = h_t + H * np.sum(u_t * v, axis=-1)
        w_p = w + np.stack([qd[..., lumb_x].sum(-1), qd[..., lumb_y].sum(-1), qd[..., lumb_z].sum(-1)], axis=-1)
        w_s = w + np.stack([qd[..., cerv_x].sum(-1), qd[..., cerv_y].sum(-1), qd[..., cerv_z].sum(-1)], axis=-1)
        u_t = _rotate_up(u_t, w, H)
        u_p = _rotate_up(u_p, w_p, H)
        u_s = _rotate_up(u_s, w_s, H)
        h_p = h_p + (H * np.sum(u_t * v, axis=-1)) + (np.sum(0.5 * (u_t + u_p) * R_TP, axis=-1) - f_old)
        last_forces, last_out = forces, out
    nxt = obs.copy()
    nxt[..., 0:73], nxt[..., 73:146] = q, qd
    nxt[..., 146], nxt[..., 147] = np.clip(h_t, -5, 5), np.clip(h_p, -5, 5)
    nxt[..., 148:151], nxt[..., 151:154], nxt[..., 154:157] = u_s, u_t, u_p
    nxt[..., 157:160] = v
    nxt[..., 160:163] = 0.8 * acc_sum / N_SUB + 0.2 * obs[..., 160:163]
    nxt[..., 163:166] = obs[..., 163:166] + (v - v0)
    nxt[..., 166:169] = w
    for c, f in zip(last_out, last_forces):
        limb, phi = c["limb"], c["phi"]
        u = u_p if limb["frame"] == "p" else u_t
        fb = limb["tip"] * G * u - f
        cph, sph = np.cos(phi), np.sin(phi)
        i0 = limb["f"]
        nxt[..., i0] = cph * fb[..., 0] - sph * fb[..., 2]
        nxt[..., i0 + 1] = fb[..., 1]
        nxt[..., i0 + 2] = sph * fb[..., 0] + cph * fb[..., 2]
    touch = N_sum / N_SUB
    nxt[..., 183], nxt[..., 184] = touch[..., 0], touch[..., 1]     # soles: hind feet
    nxt[..., 181], nxt[..., 182] = touch[..., 2], touch[..., 3]     # palms: fore hands
    nxt[..., 185:223] = act
    return np.nan_to_num(nxt, nan=0.0, posinf=1e3, neginf=-1e3)
