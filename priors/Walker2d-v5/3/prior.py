import math
import numpy as np

# ---------------------------------------------------------------- configuration
H_SUB = 0.002          # physics timestep
N_SUB = 4              # frame_skip  -> dt = 0.008 s (walker)
GRAV = 9.81
MU = 1.0               # ground friction coefficient
TAU_CONTACT = 0.03     # s, time constant for pushing penetrating points back out
TAU_LIMIT = 0.02       # s, time constant for joint-limit correction
VEL_CLIP_OUT = 10.0    # observation velocities are clipped to [-10, 10]
Z_OFFSET = 0.0         # world torso height = obs[0] + Z_OFFSET

# links: (parent link, joint index or -1, joint position in parent frame, COM in own frame,
#         mass, rod length, rod radius, contact points [(x, z, radius)] in own frame)
LINKS = [
    (-1, -1, (0.0, 0.0), (0.0, 0.0), 3.665191, 0.40, 0.05, [(0.0, 0.2, 0.05), (0.0, -0.2, 0.05)]),  # torso
    (0, 0, (0.0, -0.2), (0.0, -0.225), 4.057891, 0.45, 0.05, [(0.0, -0.45, 0.05)]),                 # thigh (right)
    (1, 1, (0.0, -0.45), (0.0, -0.25), 2.781357, 0.50, 0.04, []),                                   # leg
    (2, 2, (0.0, -0.5), (0.1, 0.0), 3.166725, 0.20, 0.06, [(0.0, 0.0, 0.06), (0.2, 0.0, 0.06)]),    # foot
    (0, 3, (0.0, -0.2), (0.0, -0.225), 4.057891, 0.45, 0.05, [(0.0, -0.45, 0.05)]),                 # thigh_left
    (4, 4, (0.0, -0.45), (0.0, -0.25), 2.781357, 0.50, 0.04, []),                                   # leg_left
    (5, 5, (0.0, -0.5), (0.1, 0.0), 3.166725, 0.20, 0.06, [(0.0, 0.0, 0.06), (0.2, 0.0, 0.06)]),    # foot_left
]
# joints: (range low, range high, damping, stiffness, armature, gear)
JOINTS = [
    (-2.617994, 0.0, 0.1, 0.0, 0.01, 100.0),
    (-2.617994, 0.0, 0.1, 0.0, 0.01, 100.0),
    (-0.785398, 0.785398, 0.1, 0.0, 0.01, 100.0),
    (-2.617994, 0.0, 0.1, 0.0, 0.01, 100.0),
    (-2.617994, 0.0, 0.1, 0.0, 0.01, 100.0),
    (-0.785398, 0.785398, 0.1, 0.0, 0.01, 100.0),
]
NJ = len(JOINTS)
NL = len(LINKS)
MASS = np.array([l[4] for l in LINKS])
M_TOT = float(MASS.sum())
I_LINK = np.array([l[4] * (l[5] ** 2 / 12.0 + l[6] ** 2 / 4.0) for l in LINKS])


def _ancestors(b):
    """Joint indices on the path torso -> link b (including b's own joint)."""
    out = []
    while b >= 0:
        if LINKS[b][1] >= 0:
            out.append(LINKS[b][1])
        b = LINKS[b][0]
    return out


ANC = [_ancestors(b) for b in range(NL)]
SUB = [[b for b in range(NL) if j in ANC[b]] for j in range(NJ)]          # links distal of joint j
JOINT_LINK = [next(b for b in range(NL) if LINKS[b][1] == j) for j in range(NJ)]
CONTACTS = [(b, cx, cz, r) for b in range(NL) for (cx, cz, r) in LINKS[b][7]]


def _rot(a, x, z):
    """Map a link-frame vector (x, z) to the world for a rotation a about the y axis."""
    ca, sa = np.cos(a), np.sin(a)
    return x * ca + z * sa, -x * sa + z * ca


def _perp(px, pz, ox, oz):
    """Velocity of point p per unit rotation rate about pivot o (rotation about +y)."""
    return pz - oz, -(px - ox)


# ---------------------------------------------------------------- step 2: kinematics
def kinematics(z, pitch, q):
    ang, jx, jz, cx, cz = [None] * NL, [None] * NL, [None] * NL, [None] * NL, [None] * NL
    for b, (par, j, jp, com, *_rest) in enumerate(LINKS):
        if par < 0:
            ang[b], jx[b], jz[b] = pitch, np.zeros_like(z), z
        else:
            ang[b] = ang[par] + q[j]
            dx, dz = _rot(ang[par], jp[0], jp[1])
            jx[b], jz[b] = jx[par] + dx, jz[par] + dz
        dx, dz = _rot(ang[b], com[0], com[1])
        cx[b], cz[b] = jx[b] + dx, jz[b] + dz
    pts = []
    for (b, px, pz, r) in CONTACTS:
        dx, dz = _rot(ang[b], px, pz)
        pts.append((jx[b] + dx, jz[b] + dz))
    return ang, jx, jz, cx, cz, pts


def substep(z, pitch, q, vx, vz, w, qd, tau_motor):
    ang, jx, jz, cx, cz, pts = kinematics(z, pitch, q)
    gx = sum(MASS[b] * cx[b] for b in range(NL)) / M_TOT
    gz = sum(MASS[b] * cz[b] for b in range(NL)) / M_TOT
    i_tot = sum(I_LINK[b] + MASS[b] * ((cx[b] - gx) ** 2 + (cz[b] - gz) ** 2) for b in range(NL))

    # contact heights and soft "is grounded" weights
    heights = [pts[k][1] + Z_OFFSET - CONTACTS[k][3] for k in range(len(CONTACTS))]
    wgt = [np.clip((0.01 - h) / 0.02, 0.0, 1.0) for h in heights]

    # ---------------- step 3: per-joint torque balance with context-dependent inertia
    qd_new = []
    for j in range(NJ):
        lo, hi, damp, stiff, arm, gear = JOINTS[j]
        bj = JOINT_LINK[j]
        px, pz = jx[bj], jz[bj]
        i_dist = sum(I_LINK[b] + MASS[b] * ((cx[b] - px) ** 2 + (cz[b] - pz) ** 2) for b in SUB[j])
        i_prox = sum(I_LINK[b] + MASS[b] * ((cx[b] - px) ** 2 + (cz[b] - pz) ** 2)
                     for b in range(NL) if b not in SUB[j])
        g_s = np.zeros_like(z)
        g_r = np.zeros_like(z)
        for k, (b, *_c) in enumerate(CONTACTS):
            if b in SUB[j]:
                g_s = np.maximum(g_s, wgt[k])
            else:
                g_r = np.maximum(g_r, wgt[k])
        i_red = i_dist * i_prox / (i_dist + i_prox)
        i_eff = arm + ((1 - g_s) * (1 - g_r) * i_red + g_s * (1 - g_r) * i_prox
                       + (1 - g_s) * g_r * i_dist + g_s * g_r * (i_dist + i_prox))
        grav_sub = sum(MASS[b] * GRAV * (cx[b] - px) for b in SUB[j])
        grav_rest = sum(MASS[b] * GRAV * (cx[b] - px) for b in range(NL) if b not in SUB[j])
        tau_g = g_s * (1 - g_r) * (-grav_rest) + (1 - g_s) * g_r * grav_sub
        tau = tau_motor[j] - stiff * q[j] + tau_g
        v = (qd[j] + H_SUB * tau / i_eff) / (1.0 + H_SUB * damp / i_eff)
        # ---------------- step 4: joint limits (one-sided velocity constraint)
        vmin = np.where(q[j] >= lo, (lo - q[j]) / H_SUB, np.minimum((lo - q[j]) / TAU_LIMIT, 10.0))
        vmax = np.where(q[j] <= hi, (hi - q[j]) / H_SUB, np.maximum((hi - q[j]) / TAU_LIMIT, -10.0))
        v = np.minimum(np.maximum(v, vmin), vmax)
        qd_new.append(np.clip(v, -50.0, 50.0))

    # ---------------- steps 5-6: momentum redistribution + gravity on the COM
    dw = np.zeros_like(z)
    dvx = np.zeros_like(z)
    dvz = -GRAV * H_SUB * np.ones_like(z)
    for j in range(NJ):
        bj = JOINT_LINK[j]
        px, pz = jx[bj], jz[bj]
        dq = qd_new[j] - qd[j]
        h_j = sum(I_LINK[b] + MASS[b] * ((cx[b] - gx) * (cx[b] - px) + (cz[b] - gz) * (cz[b] - pz))
                  for b in SUB[j])
        dw = dw - h_j * dq / i_tot
        jcx = sum(MASS[b] * _perp(cx[b], cz[b], px, pz)[0] for b in SUB[j]) / M_TOT
        jcz = sum(MASS[b] * _perp(cx[b], cz[b], px, pz)[1] for b in SUB[j]) / M_TOT
        dvx = dvx - jcx * dq
        dvz = dvz - jcz * dq
    tpx, tpz = _perp(gx, gz, jx[0], jz[0])
    dvx = dvx - tpx * dw
    dvz = dvz - tpz * dw
    w = w + dw
    vx = vx + dvx
    vz = vz + dvz
    qd = qd_new

    # ---------------- step 7: contact impulses on the composite body (projected Gauss-Seidel)
    acc_n = [np.zeros_like(z) for _ in CONTACTS]
    acc_t = [np.zeros_like(z) for _ in CONTACTS]
    ox, oz = _perp(jx[0], jz[0], gx, gz)    # torso-origin velocity per unit composite spin about COM
    for _it in range(4):
        for k, (b, *_c) in enumerate(CONTACTS):
            active = heights[k] < 0.002
            ptx, ptz = pts[k]
            ux, uz = _perp(ptx, ptz, jx[0], jz[0])
            vpx, vpz = vx + w * ux, vz + w * uz
            for j in ANC[b]:
                bj = JOINT_LINK[j]
                ax, az = _perp(ptx, ptz, jx[bj], jz[bj])
                vpx = vpx + qd[j] * ax
                vpz = vpz + qd[j] * az
            dxp, dzp = ptx - gx, ptz - gz
            kxx = 1.0 / M_TOT + dzp ** 2 / i_tot
            kzz = 1.0 / M_TOT + dxp ** 2 / i_tot
            v_target = np.clip(-heights[k] / TAU_CONTACT, 0.0, 1.0)
            pn = np.where(active, np.maximum(acc_n[k] + (v_target - vpz) / kzz, 0.0), 0.0)
            dpn = pn - acc_n[k]
            acc_n[k] = pn
            vpx_after = vpx + dpn * (-dzp * dxp / i_tot)
            pt = np.clip(acc_t[k] - vpx_after / kxx, -MU * pn, MU * pn)
            dpt = pt - acc_t[k]
            acc_t[k] = pt
            dspin = (dzp * dpt - dxp * dpn) / i_tot
            vx = vx + dpt / M_TOT + dspin * ox
            vz = vz + dpn / M_TOT + dspin * oz
            w = w + dspin

    vx = np.clip(vx, -50.0, 50.0)
    vz = np.clip(vz, -50.0, 50.0)
    w = np.clip(w, -50.0, 50.0)
    # ---------------- step 8: semi-implicit position update
    z = z + H_SUB * vz
    pitch = pitch + H_SUB * w
    q = [q[j] + H_SUB * qd[j] for j in range(NJ)]
    return z, pitch, q, vx, vz, w, qd


def do_simulation(observation, action):
    obs = np.asarray(observation, dtype=float)
    act = np.clip(np.asarray(action, dtype=float), -1.0, 1.0)
    obs = np.nan_to_num(obs)
    # ---------------- step 1: motor torques
    tau_motor = [JOINTS[j][5] * act[..., j] for j in range(NJ)]
    z = obs[..., 0]
    pitch = obs[..., 1]
    q = [obs[..., 2 + j] for j in range(NJ)]
    vx = obs[..., 2 + NJ]
    vz = obs[..., 3 + NJ]
    w = obs[..., 4 + NJ]
    qd = [obs[..., 5 + NJ + j] for j in range(NJ)]
    for _ in range(N_SUB):
        z, pitch, q, vx, vz, w, qd = substep(z, pitch, q, vx, vz, w, qd, tau_motor)
    # ---------------- step 9: observation assembly
    out = np.empty_like(obs)
    out[..., 0] = z
    out[..., 1] = pitch
    for j in range(NJ):
        out[..., 2 + j] = q[j]
        out[..., 5 + NJ + j] = np.clip(qd[j], -VEL_CLIP_OUT, VEL_CLIP_OUT)
    out[..., 2 + NJ] = np.clip(vx, -VEL_CLIP_OUT, VEL_CLIP_OUT)
    out[..., 3 + NJ] = np.clip(vz, -VEL_CLIP_OUT, VEL_CLIP_OUT)
    out[..., 4 + NJ] = np.clip(w, -VEL_CLIP_OUT, VEL_CLIP_OUT)
    return out
