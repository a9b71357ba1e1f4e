import math
import numpy as np

DT_ENV = 0.05              # timestep 0.01 * frame_skip 5
N_INT = 20                 # internal substeps (0.0025 s each) for the stiff springs/contacts
H = DT_ENV / N_INT
GRAV = 9.81
NQ = 9                     # rootx, rootz, rooty, bthigh, bshin, bfoot, fthigh, fshin, ffoot
OBS_DIM, ACT_DIM = 17, 6
Z_REF = 0.7                # torso reference height; rootz is the slide offset from it

# body: (parent, hinge coordinate index, joint position in parent frame, COM in own frame,
#        mass, capsule half-length, radius); frames at the joints (body pos = joint)
BODIES = [
    (-1, 2, (0.0, 0.0), (0.04, 0.0), 6.250209, 0.55, 0.046),       # 0 torso (+ head)
    (0, 3, (-0.5, 0.0), (0.08, -0.125), 1.543515, 0.145, 0.046),   # 1 bthigh
    (1, 4, (0.16, -0.25), (-0.14, -0.07), 1.587448, 0.15, 0.046),  # 2 bshin
    (2, 5, (-0.28, -0.14), (0.033, -0.088), 1.095397, 0.094, 0.046),  # 3 bfoot
    (0, 6, (0.5, 0.0), (-0.07, -0.12), 1.438075, 0.133, 0.046),    # 4 fthigh
    (4, 7, (-0.14, -0.24), (0.065, -0.09), 1.200837, 0.106, 0.046),  # 5 fshin
    (5, 8, (0.13, -0.18), (0.0, -0.07), 0.884519, 0.07, 0.046),    # 6 ffoot
]
R_C = 0.046
CONTACTS = [
    (3, (0.066, -0.177)), (3, (0.0, 0.0)), (2, (0.0, 0.0)),     # back foot tip, ankle, knee
    (6, (0.0, -0.14)), (6, (0.0, 0.0)), (5, (0.0, 0.0)),        # front foot tip, ankle, knee
    (0, (-0.5, 0.0)), (0, (0.5, 0.0)), (0, (0.7, 0.15)),        # torso ends, head
]
GEAR = np.array([120.0, 90.0, 60.0, 120.0, 60.0, 30.0])
K_SPRING = np.array([240.0, 180.0, 120.0, 180.0, 120.0, 60.0])
DAMP = np.array([6.0, 4.5, 3.0, 4.5, 3.0, 1.5])
ARMATURE = np.full(6, 0.1)
Q_LO = np.array([-0.52, -0.785, -0.4, -1.0, -1.2, -0.5])
Q_HI = np.array([1.05, 0.785, 0.785, 0.7, 0.87, 0.5])

K_LIMIT, C_LIMIT, TAU_LIMIT_MAX = 1000.0, 5.0, 2000.0
K_GROUND, C_GROUND, FN_MAX = 10000.0, 200.0, 4000.0
MU, V_SLIP = 0.8, 0.1


def rot(phi, v):
    """Rotate body-frame vector v=(x, z) by pitch phi about y (arrays of shape (N,))."""
    c, s = np.cos(phi), np.sin(phi)
    return np.stack([v[0] * c + v[1] * s, -v[0] * s + v[1] * c], axis=-1)


def chain_of(b):
    out = []
    while b >= 0:
        out.append(b)
        b = BODIES[b][0]
    return out


CHAINS = [chain_of(b) for b in range(len(BODIES))]
JW = []
for _b in range(len(BODIES)):
    _jw = np.zeros(NQ)
    for _k in CHAINS[_b]:
        _jw[BODIES[_k][1]] = 1.0
    JW.append(_jw)


def kinematics(q, qd):
    n = q.shape[0]
    pj, phi, om, aj = [], [], [], []
    for b, (par, idx, jpos, _, _, _, _) in enumerate(BODIES):
        if par < 0:
            p = np.stack([q[:, 0], q[:, 1]], axis=-1)
            ph, w, a = q[:, idx], qd[:, idx], np.zeros((n, 2))
        else:
            r = rot(phi[par], jpos)
            p = pj[par] + r
            a = aj[par] - (om[par] ** 2)[:, None] * r
            ph, w = phi[par] + q[:, idx], om[par] + qd[:, idx]
        pj.append(p); phi.append(ph); om.append(w); aj.append(a)
    return pj, phi, om, aj


def point_jacobian(b, p, pj):
    J = np.zeros((p.shape[0], 2, NQ))
    J[:, 0, 0] = 1.0
    J[:, 1, 1] = 1.0
    for k in CHAINS[b]:
        d = p - pj[k]
        J[:, 0, BODIES[k][1]] = d[:, 1]
        J[:, 1, BODIES[k][1]] = -d[:, 0]
    return J


def dynamics(q, qd, tau_motor):
    n = q.shape[0]
    pj, phi, om, aj = kinematics(q, qd)
    M = np.zeros((n, NQ, NQ))
    F = np.zeros((n, NQ))
    for b, (par, idx, jpos, com, m, hl, rad) in enumerate(BODIES):
        rc = rot(phi[b], com)
        J = point_jacobian(b, pj[b] + rc, pj)
        L = 2.0 * hl + 2.0 * rad
        inertia = m * (L * L / 12.0 + rad * rad / 4.0)
        M += m * np.einsum('nki,nkj->nij', J, J) + inertia * np.outer(JW[b], JW[b])[None]
        f = -m * (aj[b] - (om[b] ** 2)[:, None] * rc)
        f[:, 1] -= m * GRAV
        F += np.einsum('nki,nk->ni', J, f)
    M[:, 3:, 3:] += np.diag(ARMATURE)[None]
    qj, qdj = q[:, 3:], qd[:, 3:]
    F[:, 3:] += tau_motor - K_SPRING * qj - DAMP * qdj
    over = np.minimum(qj - Q_LO, 0.0) + np.maximum(qj - Q_HI, 0.0)
    push_out = (over * qdj) > 0.0
    t_lim = -K_LIMIT * over - C_LIMIT * qdj * push_out
    F[:, 3:] += np.clip(t_lim, -TAU_LIMIT_MAX, TAU_LIMIT_MAX) * (over != 0.0)
    for b, pt in CONTACTS:
        p = pj[b] + rot(phi[b], pt)
        J = point_jacobian(b, p, pj)
        v = np.einsum('nki,ni->nk', J, qd)
        depth = np.clip(R_C - p[:, 1], 0.0, 0.2)
        fn = np.clip(K_GROUND * depth - C_GROUND * v[:, 1], 0.0, FN_MAX) * (depth > 0.0)
        ft = -MU * fn * np.tanh(v[:, 0] / V_SLIP)
        F += np.einsum('nki,nk->ni', J, np.stack([ft, fn], axis=-1))
    qdd = np.linalg.solve(M, F[..., None])[..., 0]
    return np.clip(qdd, -2e4, 2e4)


def do_simulation(observation, action):
    obs = np.asarray(observation, dtype=float)
    act = np.asarray(action, dtype=float)
    shape = obs.shape
    o = obs.reshape(-1, OBS_DIM)
    a = np.broadcast_to(act, shape[:-1] + (ACT_DIM,)).reshape(-1, ACT_DIM)
    n = o.shape[0]
    q = np.zeros((n, NQ))
    q[:, 1:] = o[:, 0:8]
    q[:, 1] += Z_REF                 # world height of the torso
    qd = o[:, 8:17].copy()
    tau = GEAR * np.clip(a, -1.0, 1.0)
    for _ in range(N_INT):
        qdd = dynamics(q, qd, tau)
        qd = np.clip(qd + H * qdd, -100.0, 100.0)
        q = q + H * qd
    out = np.empty_like(o)
    out[:, 0] = q[:, 1] - Z_REF
    out[:, 1:8] = q[:, 2:]
    out[:, 8:17] = np.clip(qd, -50.0, 50.0)
    out = np.nan_to_num(out, nan=0.0, posinf=50.0, neginf=-50.0)
    return out.reshape(shape)
