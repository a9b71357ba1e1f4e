import math
import numpy as np

H = 0.002          # physics timestep
N_SUB = 4          # frame_skip -> dt = 0.008
GRAV = 9.81
NQ = 9             # rootx, rootz, rooty, thigh, leg, foot, thigh_l, leg_l, foot_l
OBS_DIM, ACT_DIM = 17, 6

# body: (parent, coordinate index of its hinge, joint position in parent frame,
#        COM offset in own frame, mass, capsule half-length, radius); frames at the joints,
# angle 0 = segment hanging straight down, feet horizontal pointing forward
BODIES = [
    (-1, 2, (0.0, 0.0), (0.0, 0.0), 3.665191, 0.2, 0.05),       # 0 torso (root)
    (0, 3, (0.0, -0.2), (0.0, -0.225), 4.057891, 0.225, 0.05),  # 1 thigh
    (1, 4, (0.0, -0.45), (0.0, -0.25), 2.781357, 0.25, 0.04),   # 2 leg
    (2, 5, (0.0, -0.5), (0.1, 0.0), 3.166725, 0.1, 0.06),       # 3 foot
    (0, 6, (0.0, -0.2), (0.0, -0.225), 4.057891, 0.225, 0.05),  # 4 thigh_left
    (4, 7, (0.0, -0.45), (0.0, -0.25), 2.781357, 0.25, 0.04),   # 5 leg_left
    (5, 8, (0.0, -0.5), (0.1, 0.0), 3.166725, 0.1, 0.06),       # 6 foot_left
]
# contact spheres: (body, point in body frame, radius)
CONTACTS = [
    (3, (0.0, 0.0), 0.06), (3, (0.2, 0.0), 0.06),     # right heel / toe
    (6, (0.0, 0.0), 0.06), (6, (0.2, 0.0), 0.06),     # left heel / toe
    (2, (0.0, 0.0), 0.04), (5, (0.0, 0.0), 0.04),     # knees
    (0, (0.0, 0.2), 0.05), (0, (0.0, -0.2), 0.05),    # torso ends
]
GEAR = np.full(6, 100.0)
DAMP = np.full(6, 0.1)
ARMATURE = np.full(6, 0.01)
Q_LO = np.array([-2.617994, -2.617994, -0.785398] * 2)
Q_HI = np.array([0.0, 0.0, 0.785398] * 2)

K_LIMIT, C_LIMIT, TAU_LIMIT_MAX = 1000.0, 3.0, 1500.0
K_GROUND, C_GROUND, FN_MAX = 15000.0, 300.0, 6000.0
MU, V_SLIP = 0.9, 0.1


def rot(phi, v):
    """Rotate a body-frame vector v=(x, z) by pitch phi about y (arrays of shape (N,))."""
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
    """Joint origins, absolute pitches, absolute pitch rates and velocity-product accelerations."""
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
    """Translational Jacobian (N, 2, NQ) of a world point p fixed on body b."""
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
        f = -m * (aj[b] - (om[b] ** 2)[:, None] * rc)   # centripetal (velocity-product) terms
        f[:, 1] -= m * GRAV
        F += np.einsum('nki,nk->ni', J, f)
    M[:, 3:, 3:] += np.diag(ARMATURE)[None]
    qj, qdj = q[:, 3:], qd[:, 3:]
    F[:, 3:] += tau_motor - DAMP * qdj
    over = np.minimum(qj - Q_LO, 0.0) + np.maximum(qj - Q_HI, 0.0)
    push_out = (over * qdj) > 0.0
    t_lim = -K_LIMIT * over - C_LIMIT * qdj * push_out
    F[:, 3:] += np.clip(t_lim, -TAU_LIMIT_MAX, TAU_LIMIT_MAX) * (over != 0.0)
    for b, pt, rad in CONTACTS:
        p = pj[b] + rot(phi[b], pt)
        J = point_jacobian(b, p, pj)
        v = np.einsum('nki,ni->nk', J, qd)
        depth = np.clip(rad - p[:, 1], 0.0, 0.2)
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
    q[:, 1:] = o[:, 0:8]            # rootx unobserved (flat ground: irrelevant)
    qd = o[:, 8:17].copy()
    tau = GEAR * np.clip(a, -1.0, 1.0)
    for _ in range(N_SUB):
        qdd = dynamics(q, qd, tau)
        qd = np.clip(qd + H * qdd, -100.0, 100.0)
        q = q + H * qd
    out = np.empty_like(o)
    out[:, 0:8] = q[:, 1:]
    out[:, 8:17] = np.clip(qd, -10.0, 10.0)
    out = np.nan_to_num(out, nan=0.0, posinf=10.0, neginf=-10.0)
    return out.reshape(shape)
