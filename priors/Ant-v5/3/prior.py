import math
import numpy as np

H_SUB = 0.01           # physics timestep
N_SUB = 5              # frame_skip -> dt = 0.05 s
G_VEC = np.array([0.0, 0.0, -9.81])
MU = 1.0               # ground friction
TAU_CONTACT = 0.03     # s, penetration push-out time constant
TAU_LIMIT = 0.02       # s, joint-limit push-back time constant
GEAR = 150.0
DAMP = 1.0
ARM = 1.0
VMAX = 50.0            # internal safety bound on velocities

M_TORSO = 0.327249
M_SEG = 0.039158       # fixed leg segment and aux segment
M_LOW = 0.067592       # lower leg
R_TORSO = 0.25
R_LEG = 0.08
L_SEG = 0.282843
L_LOW = 0.565686
# leg diagonals in the torso frame (legs 1..4 = front_left, front_right, back, right_back)
U = np.array([[1.0, 1.0, 0.0], [-1.0, 1.0, 0.0], [-1.0, -1.0, 0.0], [1.0, -1.0, 0.0]]) / math.sqrt(2.0)
ANKLE_SIGN = [1.0, -1.0, -1.0, 1.0]                 # ankle ranges are positive for legs 1, 4
HIP_RANGE = (-0.523599, 0.523599)
ANKLE_RANGE = [(0.523599, 1.22173), (-1.22173, -0.523599), (-1.22173, -0.523599), (0.523599, 1.22173)]
ACT_HIP = [2, 4, 6, 0]                               # action index of hip_1..hip_4 (ankle = +1)
EZ = np.array([0.0, 0.0, 1.0])


def _rod_inertia(m, length, d):
    """Inertia tensor of a thin rod of mass m along unit vector d (..., 3)."""
    eye = np.eye(3)
    return m * length ** 2 / 12.0 * (eye - d[..., :, None] * d[..., None, :])


def _point_inertia(m, r):
    eye = np.eye(3)
    return m * (np.sum(r * r, axis=-1)[..., None, None] * eye - r[..., :, None] * r[..., None, :])


# torso composite (sphere + four rigidly attached first segments), torso frame
M0 = M_TORSO + 4 * M_SEG
I0_BODY = 0.4 * M_TORSO * R_TORSO ** 2 * np.eye(3)
for _u in U:
    I0_BODY = I0_BODY + _rod_inertia(M_SEG, L_SEG, _u) + _point_inertia(M_SEG, 0.5 * L_SEG * _u)
M_TOT = M0 + 4 * (M_SEG + M_LOW)


def quat_to_mat(qw, qx, qy, qz):
    n = np.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    ok = n > 1e-8
    n = np.where(ok, n, 1.0)
    qw, qx, qy, qz = np.where(ok, qw / n, 1.0), np.where(ok, qx / n, 0.0), qy / n * ok, qz / n * ok
    r = np.stack([
        np.stack([1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)], -1),
        np.stack([2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)], -1),
        np.stack([2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)], -1),
    ], -2)
    return r, (qw, qx, qy, qz)


def _mv(m, v):
    return np.einsum('...ij,...j->...i', m, v)


def _dot(a, b):
    return np.sum(a * b, axis=-1)


def build(z, quat, q):
    """Step 2: kinematics, bodies, joint axes and momentum maps of the current posture."""
    rmat, quat_n = quat_to_mat(*quat)
    p0 = np.stack([np.zeros_like(z), np.zeros_like(z), z], -1)
    bodies = [(M0, p0, np.einsum('...ij,jk,...lk->...il', rmat, I0_BODY, rmat), [])]
    joints, tips, lower_body = [], [], []
    for leg in range(4):
        qh, qa = q[2 * leg], q[2 * leg + 1]
        ch, sh = np.cos(qh), np.sin(qh)
        ux, uy = U[leg, 0], U[leg, 1]
        up = np.stack([ch * ux - sh * uy, sh * ux + ch * uy, np.zeros_like(qh)], -1)      # yawed direction
        th = ANKLE_SIGN[leg] * qa
        d = np.cos(th)[..., None] * up - np.sin(th)[..., None] * EZ                        # lower-leg direction
        p_h = 2 * 0.1 * np.sqrt(2.0) * U[leg]
        p_a = p_h + L_SEG * up
        hip_w = p0 + _mv(rmat, np.broadcast_to(p_h, up.shape))
        ank_w = p0 + _mv(rmat, p_a)
        up_w, d_w = _mv(rmat, up), _mv(rmat, d)
        ax_h = rmat[..., :, 2]
        ax_a = ANKLE_SIGN[leg] * np.cross(ax_h, up_w)
        b_aux = len(bodies)
        bodies.append((M_SEG, hip_w + 0.5 * L_SEG * up_w, _rod_inertia(M_SEG, L_SEG, up_w), [2 * leg]))
        bodies.append((M_LOW, ank_w + 0.5 * L_LOW * d_w, _rod_inertia(M_LOW, L_LOW, d_w), [2 * leg, 2 * leg + 1]))
        joints.append((ax_h, hip_w, [b_aux, b_aux + 1]))
        joints.append((ax_a, ank_w, [b_aux + 1]))
        tips.append(ank_w + L_LOW * d_w)
        lower_body.append(b_aux + 1)
    c = sum(m * cb for (m, cb, _i, _a) in bodies) / M_TOT
    i_tot = sum(ib + _point_inertia(m, cb - c) for (m, cb, ib, _a) in bodies)
    i_inv = np.linalg.inv(i_tot)
    jc, hv, ired, gsub = [], [], [], []
    for j, (ax, pj, sub) in enumerate(joints):
        jc.append(sum(bodies[b][0] * np.cross(ax, bodies[b][1] - pj) for b in sub) / M_TOT)
        hv.append(sum(_mv(bodies[b][2], ax) + bodies[b][0] * np.cross(bodies[b][1] - c, np.cross(ax, bodies[b][1] - pj))
                      for b in sub))

        def _inert(bs):
            return sum(_dot(ax, _mv(bodies[b][2], ax)) + bodies[b][0] * _dot(np.cross(ax, bodies[b][1] - pj),
                                                                            np.cross(ax, bodies[b][1] - pj)) for b in bs)
        i_d = _inert(sub)
        i_p = _inert([b for b in range(len(bodies)) if b not in sub])
        ired.append(i_d * i_p / (i_d + i_p))
        gsub.append(_dot(ax, sum(np.cross(bodies[b][1] - pj, bodies[b][0] * G_VEC) for b in sub)))
    return dict(R=rmat, quat=quat_n, p0=p0, c=c, i_inv=i_inv, joints=joints, jc=jc, h=hv, ired=ired,
                gsub=gsub, tips=tips, lower_body=lower_body)


def momenta(T, v0, w, qd):
    vc = v0 + np.cross(w, T['c'] - T['p0']) + sum(qd[j][..., None] * T['jc'][j] for j in range(8))
    i_tot = np.linalg.inv(T['i_inv'])
    ang = _mv(i_tot, w) + sum(qd[j][..., None] * T['h'][j] for j in range(8))
    return vc, ang


def torso_velocity(T, vc, ang, qd):
    w = _mv(T['i_inv'], ang - sum(qd[j][..., None] * T['h'][j] for j in range(8)))
    v0 = vc - np.cross(w, T['c'] - T['p0']) - sum(qd[j][..., None] * T['jc'][j] for j in range(8))
    return v0, w


def substep(z, quat, q, v0, w, qd, tau):
    T = build(z, quat, q)
    vc, ang = momenta(T, v0, w, qd)
    # contacts: four foot tips (radius 0.08) and the torso sphere
    cps = [(T['tips'][leg], R_LEG, [2 * leg, 2 * leg + 1], T['lower_body'][leg]) for leg in range(4)]
    cps.append((T['p0'], R_TORSO, [], 0))
    heights = [p[..., 2] - r for (p, r, _a, _b) in cps]
    wgt = [np.clip((0.01 - hgt) / 0.02, 0.0, 1.0) for hgt in heights]

    # steps 3-4: per-joint rotor dynamics with joint limits
    qd_new, i_eff = [], []
    for j in range(8):
        leg = j // 2
        ie = ARM + T['ired'][j]
        g_own = wgt[leg]
        g_rest = np.max(np.stack([wgt[k] for k in range(5) if k != leg]), axis=0)
        t = tau[j] + (1 - g_own) * g_rest * T['gsub'][j]
        v = (qd[j] + H_SUB * t / ie) / (1.0 + H_SUB * DAMP / ie)
        lo, hi = HIP_RANGE if j % 2 == 0 else ANKLE_RANGE[leg]
        vmin = np.where(q[j] >= lo, (lo - q[j]) / H_SUB, np.minimum((lo - q[j]) / TAU_LIMIT, 10.0))
        vmax = np.where(q[j] <= hi, (hi - q[j]) / H_SUB, np.maximum((hi - q[j]) / TAU_LIMIT, -10.0))
        qd_new.append(np.clip(np.minimum(np.maximum(v, vmin), vmax), -VMAX, VMAX))
        i_eff.append(ie)
    qd = qd_new

    # step 6: gravity on the COM
    vc = vc + G_VEC * H_SUB

    # step 7: projected Gauss-Seidel contact impulses
    acc = [np.zeros(z.shape + (3,)) for _ in cps]
    for _it in range(4):
        for k, (p, r, anc, _b) in enumerate(cps):
            active = (heights[k] < 0.002)[..., None]
            v0, w = torso_velocity(T, vc, ang, qd)
            d = p - T['c']
            jac = [(j, np.cross(T['joints'][j][0], p - T['joints'][j][1])) for j in anc]
            vp = v0 + np.cross(w, p - T['p0']) + sum(qd[j][..., None] * jj for (j, jj) in jac)
            kdiag = []
            for e in np.eye(3):
                dxe = np.cross(d, e)
                kdiag.append(1.0 / M_TOT + _dot(dxe, _mv(T['i_inv'], dxe))
                             + sum(jj[..., int(np.argmax(e))] ** 2 / i_eff[j] for (j, jj) in jac))
            v_t = np.clip(-heights[k] / TAU_CONTACT, 0.0, 1.0)
            pn = np.maximum(acc[k][..., 2] + (v_t - vp[..., 2]) / kdiag[2], 0.0)
            px = acc[k][..., 0] - vp[..., 0] / kdiag[0]
            py = acc[k][..., 1] - vp[..., 1] / kdiag[1]
            ptan = np.sqrt(px * px + py * py)
            scale = np.minimum(1.0, MU * pn / np.maximum(ptan, 1e-9))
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

    # step 9: contact wrenches of this sub-step, about the whole-body COM
    cfrc = np.zeros(z.shape + (13, 6))
    for k, (p, r, anc, b) in enumerate(cps):
        f = acc[k] / H_SUB
        cp = p - r * EZ
        cfrc[..., b, 0:3] += np.cross(cp - T['c'], f)
        cfrc[..., b, 3:6] += f

    # step 8: integrate the pose, then re-express the momenta in the new posture
    z = z + H_SUB * np.clip(v0[..., 2], -VMAX, VMAX)
    wb = _mv(np.swapaxes(T['R'], -1, -2), w)
    ang_n = np.sqrt(np.sum(wb * wb, axis=-1)) * H_SUB
    half = 0.5 * ang_n
    k_s = np.where(ang_n > 1e-9, np.sin(half) / np.maximum(ang_n, 1e-9), 0.5) * H_SUB
    dq = (np.cos(half), k_s * wb[..., 0], k_s * wb[..., 1], k_s * wb[..., 2])
    qw, qx, qy, qz = T['quat']
    quat = (qw * dq[0] - qx * dq[1] - qy * dq[2] - qz * dq[3],
            qw * dq[1] + qx * dq[0] + qy * dq[3] - qz * dq[2],
            qw * dq[2] - qx * dq[3] + qy * dq[0] + qz * dq[1],
            qw * dq[3] + qx * dq[2] - qy * dq[1] + qz * dq[0])
    q = [q[j] + H_SUB * qd[j] for j in range(8)]
    T2 = build(z, quat, q)
    v0, w = torso_velocity(T2, vc, ang, qd)
    return z, T2['quat'], q, np.clip(v0, -VMAX, VMAX), np.clip(w, -VMAX, VMAX), qd, cfrc, T2['R']


def do_simulation(observation, action):
    obs = np.nan_to_num(np.asarray(observation, dtype=float))
    act = np.clip(np.asarray(action, dtype=float), -1.0, 1.0)
    # step 1: motor torques in observation (joint) order hip_1, ankle_1, ..., hip_4, ankle_4
    tau = []
    for leg in range(4):
        tau.append(GEAR * act[..., ACT_HIP[leg]])
        tau.append(GEAR * act[..., ACT_HIP[leg] + 1])
    z = obs[..., 0]
    quat = (obs[..., 1], obs[..., 2], obs[..., 3], obs[..., 4])
    q = [obs[..., 5 + j] for j in range(8)]
    v0 = obs[..., 13:16]
    rmat, _qn = quat_to_mat(*quat)
    w = _mv(rmat, obs[..., 16:19])            # body-frame angular velocity -> world
    qd = [obs[..., 19 + j] for j in range(8)]
    cfrc = np.zeros(z.shape + (13, 6))
    for _ in range(N_SUB):
        z, quat, q, v0, w, qd, cfrc, rmat = substep(z, quat, q, v0, w, qd, tau)
    out = np.empty_like(obs)
    out[..., 0] = z
    for i in range(4):
        out[..., 1 + i] = quat[i]
    for j in range(8):
        out[..., 5 + j] = q[j]
        out[..., 19 + j] = qd[j]
    out[..., 13:16] = v0
    out[..., 16:19] = _mv(np.swapaxes(rmat, -1, -2), w)
    out[..., 27:105] = np.clip(cfrc, -1e3, 1e3).reshape(z.shape + (78,))
    return out
