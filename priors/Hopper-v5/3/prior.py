import math
import numpy as np

# ---------------------------------------------------------------- configuration
H_SUB = 0.002          # physics timestep
N_SUB = 4              # frame_skip  -> dt = 0.008 s
GRAV = 9.81
MU = 1.0               # ground friction coefficient
TAU_CONTACT = 0.03     # s, time constant for pushing penetrating points back out
TAU_LIMIT = 0.02       # s, time constant for joint-limit correction
VEL_CLIP_OUT = 10.0    # observation velocities are clipped to [-10, 10]
Z_OFFSET = 0.0         # world torso height = obs[0] + Z_OFFSET

# links: (parent link, joint index or -1, joint position in parent frame, COM in own frame,
#         mass, rod length, rod radius, contact points [(x, z, radius)] in own frame)
LINKS = [
    (-1, -1, (0.0, 0.0), (0.0, 0.0), 3.665191, 0.40, 0.05, [(0.0, 0.2, 0.05), (0.0, -0.2, 0.05)]),   # torso
    (0, 0, (0.0, -0.2), (0.0, -0.225), 4.057891, 0.45, 0.05, [(0.0, -0.45, 0.05)]),                  # thigh
    (1, 1, (0.0, -0.45), (0.0, -0.25), 2.781357, 0.50, 0.04, [(0.0, -0.5, 0.04)]),                   # leg
    (2, 2, (0.0, -0.5), (0.065, 0.0), 5.315575, 0.39, 0.06, [(-0.13, 0.0, 0.06), (0.26, 0.0, 0.06)]), # foot
]
# joints: (range low, range high, damping, stiffness, armature, gear)
JOINTS = [
    (-2.617994, 0.0, 1.0, 0.0, 1.0, 200.0),
    (-2.617994, 0.0, 1.0, 0.0, 1.0, 200.0),
    (-0.785398, 0.785398, 1.0, 0.0, 1.0, 200.0),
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


def body_terms(z, pitch, q):
    """Kinematics plus the momentum maps of the current configuration."""
    ang, jx, jz, cx, cz, pts = kinematics(z, pitch, q)
    gx = sum(MASS[b] * cx[b] for b in range(NL)) / M_TOT
    gz = sum(MASS[b] * cz[b] for b in range(NL)) / M_TOT
    i_tot = sum(I_LINK[b] + MASS[b] * ((cx[b] - gx) ** 2 + (cz[b] - gz) ** 2) for b in range(NL))
    jnt = []
    for j in range(NJ):
        bj = JOINT_LINK[j]
        px, pz = jx[bj], jz[bj]
        rest = [b for b in range(NL) if b not in SUB[j]]
        i_dist = sum(I_LINK[b] + MASS[b] * ((cx[b] - px) ** 2 + (cz[b] - pz) ** 2) for b in SUB[j])
        i_prox = sum(I_LINK[b] + MASS[b] * ((cx[b] - px) ** 2 + (cz[b] - pz) ** 2) for b in rest)
        h_j = sum(I_LINK[b] + MASS[b] * ((cx[b] - gx) * (cx[b] - px) + (cz[b] - gz) * (cz[b] - pz))
                  for b in SUB[j])
        jcx = sum(MASS[b] * (cz[b] - pz) for b in SUB[j]) / M_TOT
        jcz = sum(-MASS[b] * (cx[b] - px) for b in SUB[j]) / M_TOT
        grav_sub = sum(MASS[b] * GRAV * (cx[b] - px) for b in SUB[j])
        jnt.append(dict(px=px, pz=pz, i_red=i_dist * i_prox / (i_dist + i_prox), h=h_j,
                        jcx=jcx, jcz=jcz, grav_sub=grav_sub))
    jcpx, jcpz = _perp(gx, gz, jx[0], jz[0])
    return dict(jx=jx, jz=jz, pts=pts, gx=gx, gz=gz, i_tot=i_tot, jnt=jnt, jcpx=jcpx, jcpz=jcpz)


def momenta(T, vx, vz, w, qd):
    """COM velocity and angular momentum about the COM (step 5)."""
    vcx = vx + T['jcpx'] * w + sum(T['jnt'][j]['jcx'] * qd[j] for j in range(NJ))
    vcz = vz + T['jcpz'] * w + sum(T['jnt'][j]['jcz'] * qd[j] for j in range(NJ))
    ang_l = T['i_tot'] * w + sum(T['jnt'][j]['h'] * qd[j] for j in range(NJ))
    return vcx, vcz, ang_l


def torso_velocity(T, vcx, vcz, ang_l, qd):
    """Invert the momentum maps: torso spin and velocity that carry the given momenta."""
    w = (ang_l - sum(T['jnt'][j]['h'] * qd[j] for j in range(NJ))) / T['i_tot']
    vx = vcx - T['jcpx'] * w - sum(T['jnt'][j]['jcx'] * qd[j] for j in range(NJ))
    vz = vcz - T['jcpz'] * w - sum(T['jnt'][j]['jcz'] * qd[j] for j in range(NJ))
    return vx, vz, w


def substep(z, pitch, q, vx, vz, w, qd, tau_motor):
    T = body_terms(z, pitch, q)
    vcx, vcz, ang_l = momenta(T, vx, vz, w, qd)
    pts = T['pts']
    heights = [pts[k][1] + Z_OFFSET - CONTACTS[k][3] for k in range(len(CONTACTS))]
    wgt = [np.clip((0.01 - h) / 0.02, 0.0, 1.0) for h in heights]

    # ---------------- steps 3-4: per-joint spring/damper/motor response and joint limits
    qd_new, i_flex = [], []
    for j in range(NJ):
        lo, hi, damp, stiff, arm, gear = JOINTS[j]
        J = T['jnt'][j]
        g_s = np.zeros_like(z)
        g_r = np.zeros_like(z)
        for k, (b, *_c) in enumerate(CONTACTS):
            if b in SUB[j]:
                g_s = np.maximum(g_s, wgt[k])
            else:
                g_r = np.maximum(g_r, wgt[k])
        i_eff = arm + J['i_red']
        i_flex.append(i_eff)
        # a limb hanging from a supported body is pulled down by its own weight; the load on stance
        # joints reaches them through the contact impulses (step 7)
        tau = tau_motor[j] - stiff * q[j] + (1 - g_s) * g_r * J['grav_sub']
        v = (qd[j] + H_SUB * tau / i_eff) / (1.0 + H_SUB * damp / i_eff + H_SUB ** 2 * stiff / i_eff)
        vmin = np.where(q[j] >= lo, (lo - q[j]) / H_SUB, np.minimum((lo - q[j]) / TAU_LIMIT, 10.0))
        vmax = np.where(q[j] <= hi, (hi - q[j]) / H_SUB, np.maximum((hi - q[j]) / TAU_LIMIT, -10.0))
        qd_new.append(np.clip(np.minimum(np.maximum(v, vmin), vmax), -50.0, 50.0))
    qd = qd_new

    # ---------------- step 6: gravity acts on the COM only
    vcz = vcz - GRAV * H_SUB

    # ---------------- step 7: frictional contact impulses (projected Gauss-Seidel)
    acc_n = [np.zeros_like(z) for _ in CONTACTS]
    acc_t = [np.zeros_like(z) for _ in CONTACTS]
    for _it in range(4):
        for k, (b, *_c) in enumerate(CONTACTS):
            active = heights[k] < 0.002
            ptx, ptz = pts[k]
            vx, vz, w = torso_velocity(T, vcx, vcz, ang_l, qd)
            ux, uz = _perp(ptx, ptz, T['jx'][0], T['jz'][0])
            vpx, vpz = vx + w * ux, vz + w * uz
            dxp, dzp = ptx - T['gx'], ptz - T['gz']
            kxx = 1.0 / M_TOT + dzp ** 2 / T['i_tot']
            kzz = 1.0 / M_TOT + dxp ** 2 / T['i_tot']
            jac = []
            for j in ANC[b]:
                ax, az = _perp(ptx, ptz, T['jnt'][j]['px'], T['jnt'][j]['pz'])
                jac.append((j, ax, az))
                vpx = vpx + qd[j] * ax
                vpz = vpz + qd[j] * az
                kxx = kxx + ax ** 2 / i_flex[j]
                kzz = kzz + az ** 2 / i_flex[j]
            v_target = np.clip(-heights[k] / TAU_CONTACT, 0.0, 1.0)
            pn = np.where(active, np.maximum(acc_n[k] + (v_target - vpz) / kzz, 0.0), 0.0)
            pt = np.clip(acc_t[k] - vpx / kxx, -MU * pn, MU * pn)
            dpn, dpt = pn - acc_n[k], pt - acc_t[k]
            acc_n[k], acc_t[k] = pn, pt
            # external impulse: changes the whole-body momenta ...
            vcx = vcx + dpt / M_TOT
            vcz = vcz + dpn / M_TOT
            ang_l = ang_l + (dzp * dpt - dxp * dpn)
            # ... and, through the hinges of the touching limb, the joint rates (J^T P)
            for (j, ax, az) in jac:
                qd[j] = qd[j] + (ax * dpt + az * dpn) / i_flex[j]

    vcx = np.clip(vcx, -50.0, 50.0)
    vcz = np.clip(vcz, -50.0, 50.0)
    qd = [np.clip(v, -50.0, 50.0) for v in qd]
    vx, vz, w = torso_velocity(T, vcx, vcz, ang_l, qd)
    w = np.clip(w, -50.0, 50.0)
    # ---------------- step 8: semi-implicit position update, then re-express the conserved momenta
    # in the new configuration (this carries the centripetal / configuration-change terms)
    z = z + H_SUB * vz
    pitch = pitch + H_SUB * w
    q = [q[j] + H_SUB * qd[j] for j in range(NJ)]
    T2 = body_terms(z, pitch, q)
    vx, vz, w = torso_velocity(T2, vcx, vcz, ang_l, qd)
    vx = np.clip(vx, -50.0, 50.0)
    vz = np.clip(vz, -50.0, 50.0)
    w = np.clip(w, -50.0, 50.0)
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
