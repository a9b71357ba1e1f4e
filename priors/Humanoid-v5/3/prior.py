import math
import numpy as np

H_SUB = 0.003          # physics timestep
N_SUB = 5              # frame_skip -> dt = 0.015 s
G_VEC = np.array([0.0, 0.0, -9.81])
MU = 1.0
TAU_CONTACT = 0.03
TAU_LIMIT = 0.02
VMAX = 50.0
S3 = 1.0 / math.sqrt(3.0)


def _unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def _rod(m, length, radius, d):
    d = _unit(d)
    return m * length ** 2 / 12.0 * (np.eye(3) - np.outer(d, d)) + m * radius ** 2 / 4.0 * np.eye(3)


# bodies: (parent, pos in parent frame, mass, COM in own frame, inertia in own frame,
#          hinges [(joint index in observation order, axis in own frame)], contacts [(offset, radius)])
BODIES = [
    (-1, (0, 0, 0), 8.907462, (0, 0, 0), np.diag([0.106, 0.089, 0.053]), [], [((0, 0, 0.19), 0.09)]),   # torso
    (0, (-0.01, 0, -0.26), 2.261947, (0, 0, 0), _rod(2.261947, 0.24, 0.06, (0, 1, 0)),
     [(0, (0, 0, 1)), (1, (0, 1, 0))], []),                                                            # lwaist
    (1, (0, 0, -0.165), 6.616194, (0, 0, 0), _rod(6.616194, 0.32, 0.09, (0, 1, 0)),
     [(2, (1, 0, 0))], [((0, 0, 0), 0.09)]),                                                           # pelvis
    (2, (0, -0.1, -0.04), 4.751751, (0, 0.005, -0.2), _rod(4.751751, 0.46, 0.06, (0, 0, 1)),
     [(3, (1, 0, 0)), (4, (0, 0, 1)), (5, (0, 1, 0))], []),                                             # right_thigh
    (3, (0, 0.01, -0.403), 2.755696, (0, 0, -0.225), _rod(2.755696, 0.40, 0.049, (0, 0, 1)),
     [(6, (0, -1, 0))], [((0, 0, 0), 0.05)]),                                                          # right_shin
    (4, (0, 0, -0.45), 1.767146, (0, 0, 0), 0.4 * 1.767146 * 0.075 ** 2 * np.eye(3), [], [((0, 0, 0), 0.075)]),
    (2, (0, 0.1, -0.04), 4.751751, (0, -0.005, -0.2), _rod(4.751751, 0.46, 0.06, (0, 0, 1)),
     [(7, (-1, 0, 0)), (8, (0, 0, -1)), (9, (0, 1, 0))], []),                                           # left_thigh
    (6, (0, -0.01, -0.403), 2.755696, (0, 0, -0.225), _rod(2.755696, 0.40, 0.049, (0, 0, 1)),
     [(10, (0, -1, 0))], [((0, 0, 0), 0.05)]),                                                         # left_shin
    (7, (0, 0, -0.45), 1.767146, (0, 0, 0), 0.4 * 1.767146 * 0.075 ** 2 * np.eye(3), [], [((0, 0, 0), 0.075)]),
    (0, (0, -0.17, 0.06), 1.66108, (0.09, -0.09, -0.09), _rod(1.66108, 0.36, 0.04, (1, -1, -1)),
     [(11, (2, 1, 1)), (12, (0, -1, 1))], []),                                                         # right_upper_arm
    (9, (0.18, -0.18, -0.18), 1.22954, (0.09, 0.09, 0.09), _rod(1.22954, 0.34, 0.031, (1, 1, 1)),
     [(13, (0, -1, 1))], [((0.16, 0.16, 0.16), 0.04)]),                                                # right_lower_arm
    (0, (0, 0.17, 0.06), 1.66108, (0.09, 0.09, -0.09), _rod(1.66108, 0.36, 0.04, (1, 1, -1)),
     [(14, (2, -1, 1)), (15, (0, 1, 1))], []),                                                         # left_upper_arm
    (11, (0.18, 0.18, -0.18), 1.22954, (0.09, -0.09, 0.09), _rod(1.22954, 0.34, 0.031, (1, -1, 1)),
     [(16, (0, -1, -1))], [((0.16, -0.16, 0.16), 0.04)]),                                              # left_lower_arm
]
# joints in observation order: (low, high, damping, stiffness, armature, gear, action index)
JOINTS = [
    (-0.785398, 0.785398, 5.0, 20.0, 0.02, 100.0, 1),     # abdomen_z
    (-1.308997, 0.523599, 5.0, 10.0, 0.02, 100.0, 0),     # abdomen_y
    (-0.610865, 0.610865, 5.0, 10.0, 0.02, 100.0, 2),     # abdomen_x
    (-0.436332, 0.087266, 5.0, 10.0, 0.01, 100.0, 3),     # right_hip_x
    (-1.047198, 0.610865, 5.0, 10.0, 0.01, 100.0, 4),     # right_hip_z
    (-1.919862, 0.349066, 5.0, 20.0, 0.008, 300.0, 5),    # right_hip_y
    (-2.792527, -0.034907, 1.0, 0.0, 0.006, 200.0, 6),    # right_knee
    (-0.436332, 0.087266, 5.0, 10.0, 0.01, 100.0, 7),     # left_hip_x
    (-1.047198, 0.610865, 5.0, 10.0, 0.01, 100.0, 8),     # left_hip_z
    (-1.919862, 0.349066, 5.0, 20.0, 0.01, 300.0, 9),     # left_hip_y
    (-2.792527, -0.034907, 1.0, 1.0, 0.006, 200.0, 10),   # left_knee
    (-1.48353, 1.047198, 1.0, 1.0, 0.0068, 25.0, 11),     # right_shoulder1
    (-1.48353, 1.047198, 1.0, 1.0, 0.0051, 25.0, 12),     # right_shoulder2
    (-1.570796, 0.872665, 1.0, 0.0, 0.0028, 25.0, 13),    # right_elbow
    (-1.047198, 1.48353, 1.0, 1.0, 0.0068, 25.0, 14),     # left_shoulder1
    (-1.047198, 1.48353, 1.0, 1.0, 0.0051, 25.0, 15),     # left_shoulder2
    (-1.570796, 0.872665, 1.0, 0.0, 0.0028, 25.0, 16),    # left_elbow
]
NB, NJ = len(BODIES), len(JOINTS)
MASS = [b[2] for b in BODIES]
M_TOT = float(sum(MASS))
ANC = []
for _b in range(NB):
    _par = BODIES[_b][0]
    ANC.append((ANC[_par] if _par >= 0 else []) + [j for (j, _a) in BODIES[_b][5]])
SUB = [[b for b in range(NB) if j in ANC[b]] for j in range(NJ)]
CONTACTS = [(b, np.array(off, dtype=float), r) for b in range(NB) for (off, r) in BODIES[b][6]]


def _mv(m, v):
    return np.einsum('...ij,...j->...i', m, v)


def _dot(a, b):
    return np.sum(a * b, axis=-1)


def _axis_rot(axis, th):
    a = _unit(axis)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    c, s = np.cos(th)[..., None, None], np.sin(th)[..., None, None]
    return c * np.eye(3) + s * k + (1 - c) * np.outer(a, a)


def quat_to_mat(qw, qx, qy, qz):
    n = np.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    ok = n > 1e-8
    n = np.where(ok, n, 1.0)
    qw, qx, qy, qz = np.where(ok, qw / n, 1.0), qx / n * ok, qy / n * ok, qz / n * ok
    r = np.stack([
        np.stack([1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)], -1),
        np.stack([2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)], -1),
        np.stack([2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)], -1),
    ], -2)
    return r, (qw, qx, qy, qz)


def _pinert(m, r):
    return m * (_dot(r, r)[..., None, None] * np.eye(3) - r[..., :, None] * r[..., None, :])


def build(z, quat, q):
    """Step 2: world pose of every body, joint axes/pivots and the momentum maps."""
    r0, quat_n = quat_to_mat(*quat)
    p0 = np.stack([np.zeros_like(z), np.zeros_like(z), z], -1)
    rb, pb, cb, ib = [None] * NB, [None] * NB, [None] * NB, [None] * NB
    ax, piv = [None] * NJ, [None] * NJ
    for b, (par, pos, m, com, inert, hinges, _c) in enumerate(BODIES):
        if par < 0:
            rot, p = r0, p0
        else:
            rot, p = rb[par], pb[par] + _mv(rb[par], np.array(pos, dtype=float))
        for (j, a) in hinges:
            ax[j] = _mv(rot, _unit(a))
            piv[j] = p
            rot = np.einsum('...ij,...jk->...ik', rot, _axis_rot(a, q[j]))
        rb[b], pb[b] = rot, p
        cb[b] = p + _mv(rot, np.array(com, dtype=float))
        ib[b] = np.einsum('...ij,jk,...lk->...il', rot, inert, rot)
    c = sum(MASS[b] * cb[b] for b in range(NB)) / M_TOT
    i_tot = sum(ib[b] + _pinert(MASS[b], cb[b] - c) for b in range(NB))
    jc, hv, ired, gsub = [], [], [], []
    for j in range(NJ):
        a, pj = ax[j], piv[j]
        jc.append(sum(MASS[b] * np.cross(a, cb[b] - pj) for b in SUB[j]) / M_TOT)
        hv.append(sum(_mv(ib[b], a) + MASS[b] * np.cross(cb[b] - c, np.cross(a, cb[b] - pj)) for b in SUB[j]))

        def _inert(bs):
            return sum(_dot(a, _mv(ib[b], a)) + MASS[b] * _dot(np.cross(a, cb[b] - pj), np.cross(a, cb[b] - pj))
                       for b in bs)
        i_d = _inert(SUB[j])
        i_p = _inert([b for b in range(NB) if b not in SUB[j]])
        ired.append(i_d * i_p / (i_d + i_p))
        gsub.append(_dot(a, sum(np.cross(cb[b] - pj, MASS[b] * G_VEC) for b in SUB[j])))
    pts = [pb[b] + _mv(rb[b], off) for (b, off, _r) in CONTACTS]
    return dict(R=r0, quat=quat_n, p0=p0, rb=rb, cb=cb, ib=ib, ax=ax, piv=piv, c=c, i_tot=i_tot,
                i_inv=np.linalg.inv(i_tot), jc=np.stack(jc, -2), h=np.stack(hv, -2), ired=ired, gsub=gsub,
                pts=pts)


def _jsum(qd, mat):
    return np.einsum('...j,...jk->...k', np.stack(qd, -1), mat)


def momenta(T, v0, w, qd):
    vc = v0 + np.cross(w, T['c'] - T['p0']) + _jsum(qd, T['jc'])
    ang = _mv(T['i_tot'], w) + _jsum(qd, T['h'])
    return vc, ang


def torso_velocity(T, vc, ang, qd):
    w = _mv(T['i_inv'], ang - _jsum(qd, T['h']))
    v0 = vc - np.cross(w, T['c'] - T['p0']) - _jsum(qd, T['jc'])
    return v0, w


def substep(T, z, q, v0, w, qd, tau):
    vc, ang = momenta(T, v0, w, qd)
    heights = [T['pts'][k][..., 2] - CONTACTS[k][2] for k in range(len(CONTACTS))]
    wgt = [np.clip((0.01 - hk) / 0.02, 0.0, 1.0) for hk in heights]
    # steps 3-4: joints as spring-damper-motor elements with the reduced inertia, then limits
    qd_new, i_eff = [], []
    for j, (lo, hi, damp, stiff, arm, _gear, _ai) in enumerate(JOINTS):
        ie = arm + T['ired'][j]
        g_s, g_r = np.zeros_like(z), np.zeros_like(z)
        for k, (b, _o, _r) in enumerate(CONTACTS):
            if b in SUB[j]:
                g_s = np.maximum(g_s, wgt[k])
            else:
                g_r = np.maximum(g_r, wgt[k])
        t = tau[j] - stiff * q[j] + (1 - g_s) * g_r * T['gsub'][j]
        v = (qd[j] + H_SUB * t / ie) / (1.0 + H_SUB * damp / ie + H_SUB ** 2 * stiff / ie)
        vmin = np.where(q[j] >= lo, (lo - q[j]) / H_SUB, np.minimum((lo - q[j]) / TAU_LIMIT, 10.0))
        vmax = np.where(q[j] <= hi, (hi - q[j]) / H_SUB, np.maximum((hi - q[j]) / TAU_LIMIT, -10.0))
        qd_new.append(np.clip(np.minimum(np.maximum(v, vmin), vmax), -VMAX, VMAX))
        i_eff.append(ie)
    qd = qd_new
    # step 6: gravity on the COM
    vc = vc + G_VEC * H_SUB
    # step 7: projected Gauss-Seidel frictional contact impulses
    acc = [np.zeros(z.shape + (3,)) for _ in CONTACTS]
    for _it in range(3):
        for k, (b, _off, _r) in enumerate(CONTACTS):
            p = T['pts'][k]
            active = (heights[k] < 0.002)[..., None]
            v0, w = torso_velocity(T, vc, ang, qd)
            d = p - T['c']
            jac = [(j, np.cross(T['ax'][j], p - T['piv'][j])) for j in ANC[b]]
            vp = v0 + np.cross(w, p - T['p0']) + sum(qd[j][..., None] * jj for (j, jj) in jac)
            kd = []
            for e in range(3):
                ev = np.eye(3)[e]
                dxe = np.cross(d, ev)
                kd.append(1.0 / M_TOT + _dot(dxe, _mv(T['i_inv'], dxe)) + sum(jj[..., e] ** 2 / i_eff[j] for (j, jj) in jac))
            v_t = np.clip(-heights[k] / TAU_CONTACT, 0.0, 1.0)
            pn = np.maximum(acc[k][..., 2] + (v_t - vp[..., 2]) / kd[2], 0.0)
            px = acc[k][..., 0] - vp[..., 0] / kd[0]
            py = acc[k][..., 1] - vp[..., 1] / kd[1]
            scale = np.minimum(1.0, MU * pn / np.maximum(np.sqrt(px * px + py * py), 1e-9))
            new = np.stack([px * scale, py * scale, pn], -1) * active
            dp = new - acc[k]
            acc[k] = new
            vc = vc + dp / M_TOT
            ang = ang + np.cross(d, dp)
            for (j, jj) in jac:
                qd[j] = qd[j] + _dot(jj, dp) / i_eff[j]
    vc = np.clip(vc, -VMAX, VMAX)
    qd = [np.clip(v, -VMAX, VMAX) for v in qd]
    v0, w = torso_velocity(T, vc, ang, qd)
    w = np.clip(w, -VMAX, VMAX)
    forces = [(T['pts'][k] - CONTACTS[k][2] * np.array([0.0, 0.0, 1.0]), acc[k] / H_SUB) for k in range(len(CONTACTS))]
    # step 8: integrate the pose, then re-express the carried momenta in the new posture
    z = z + H_SUB * np.clip(v0[..., 2], -VMAX, VMAX)
    wb = _mv(np.swapaxes(T['R'], -1, -2), w)
    ang_n = np.sqrt(_dot(wb, wb)) * H_SUB
    ks = np.where(ang_n > 1e-9, np.sin(0.5 * ang_n) / np.maximum(ang_n, 1e-9), 0.5) * H_SUB
    d0, d1, d2, d3 = np.cos(0.5 * ang_n), ks * wb[..., 0], ks * wb[..., 1], ks * wb[..., 2]
    qw, qx, qy, qz = T['quat']
    quat = (qw * d0 - qx * d1 - qy * d2 - qz * d3, qw * d1 + qx * d0 + qy * d3 - qz * d2,
            qw * d2 - qx * d3 + qy * d0 + qz * d1, qw * d3 + qx * d2 - qy * d1 + qz * d0)
    q = [q[j] + H_SUB * qd[j] for j in range(NJ)]
    T2 = build(z, quat, q)
    v0, w = torso_velocity(T2, vc, ang, qd)
    return T2, z, q, np.clip(v0, -VMAX, VMAX), np.clip(w, -VMAX, VMAX), qd, forces


def do_simulation(observation, action):
    obs = np.nan_to_num(np.asarray(observation, dtype=float))
    act = np.clip(np.asarray(action, dtype=float), -0.4, 0.4)
    # step 1: torques in joint (observation) order
    tau = [JOINTS[j][5] * act[..., JOINTS[j][6]] for j in range(NJ)]
    z = obs[..., 0]
    quat = (obs[..., 1], obs[..., 2], obs[..., 3], obs[..., 4])
    q = [obs[..., 5 + j] for j in range(NJ)]
    v0 = obs[..., 22:25]
    r0, _qn = quat_to_mat(*quat)
    w = _mv(r0, obs[..., 25:28])             # free-joint angular velocity is in the torso frame
    qd = [obs[..., 28 + j] for j in range(NJ)]
    T = build(z, quat, q)
    for _ in range(N_SUB):
        T, z, q, v0, w, qd, forces = substep(T, z, q, v0, w, qd, tau)
    quat = T['quat']
    out = np.zeros_like(obs)
    out[..., 0] = z
    for i in range(4):
        out[..., 1 + i] = quat[i]
    for j in range(NJ):
        out[..., 5 + j] = q[j]
        out[..., 28 + j] = qd[j]
        out[..., 253 + j] = tau[j]                          # qfrc_actuator
    out[..., 22:25] = v0
    out[..., 25:28] = _mv(np.swapaxes(T['R'], -1, -2), w)
    # step 9: com-based quantities about the whole-body COM
    c = T['c']
    for b in range(NB):
        r = T['cb'][b] - c
        ic = T['ib'][b] + _pinert(MASS[b], r)
        base = 45 + 10 * b
        out[..., base + 0], out[..., base + 1], out[..., base + 2] = ic[..., 0, 0], ic[..., 1, 1], ic[..., 2, 2]
        out[..., base + 3], out[..., base + 4], out[..., base + 5] = ic[..., 0, 1], ic[..., 0, 2], ic[..., 1, 2]
        out[..., base + 6:base + 9] = MASS[b] * r
        out[..., base + 9] = MASS[b]
        wb_ = w + sum(qd[j][..., None] * T['ax'][j] for j in ANC[b])
        vb = v0 + np.cross(w, T['cb'][b] - T['p0']) + sum(qd[j][..., None] * np.cross(T['ax'][j], T['cb'][b] - T['piv'][j])
                                                         for j in ANC[b])
        out[..., 175 + 6 * b:178 + 6 * b] = np.clip(wb_, -1e3, 1e3)
        out[..., 178 + 6 * b:181 + 6 * b] = np.clip(vb + np.cross(wb_, c - T['cb'][b]), -1e3, 1e3)
    for k, (b, _off, _r) in enumerate(CONTACTS):
        cp, f = forces[k]
        out[..., 270 + 6 * b:273 + 6 * b] += np.clip(np.cross(cp - c, f), -1e4, 1e4)
        out[..., 273 + 6 * b:276 + 6 * b] += np.clip(f, -1e4, 1e4)
    return out
