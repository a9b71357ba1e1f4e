import math
import numpy as np

# ---------------------------------------------------------------- configuration
H = 0.002          # physics timestep
N_SUB = 4          # frame_skip
GRAV = 9.81
NQ = 6             # rootx, rootz, rooty, thigh, leg, foot

# body: (parent, coordinate index of its hinge, joint position in parent frame,
#        COM offset in own frame, mass, capsule half-length, radius)
# frames sit at the joint; angle 0 = segment hanging straight down
BODIES = [
    (-1, 2, (0.0, 0.0), (0.0, 0.0), 3.665191, 0.2, 0.05),      # torso (origin = root)
    (0, 3, (0.0, -0.2), (0.0, -0.225), 4.057891, 0.225, 0.05),  # thigh (hip)
    (1, 4, (0.0, -0.45), (0.0, -0.25), 2.781357, 0.25, 0.04),   # leg (knee)
    (2, 5, (0.0, -0.5), (0.13, 0.0), 5.315575, 0.195, 0.06),    # foot (ankle), points forward
]
# contact spheres: (body, point in body frame, radius)
CONTACTS = [
    (3, (-0.065, 0.0), 0.06),   # heel
    (3, (0.325, 0.0), 0.06),    # toe
    (2, (0.0, 0.0), 0.04),      # knee
    (0, (0.0, 0.2), 0.05),      # torso top
    (0, (0.0, -0.2), 0.05),     # hip
]
GEAR = np.array([200.0, 200.0, 200.0])
DAMP = np.array([1.0, 1.0, 1.0])
ARMATURE = np.array([1.0, 1.0, 1.0])
Q_LO = np.array([-2.617994, -2.617994, -0.785398])
Q_HI = np.array([0.0, 0.0, 0.785398])

K_LIMIT, C_LIMIT, TAU_LIMIT_MAX = 2000.0, 20.0, 3000.0
K_GROUND, C_GROUND, FN_MAX = 15000.0, 400.0, 6000.0
MU, V_SLIP = 1.0, 0.1


def rot(phi, v):
    """Rotate body-frame vector v=(x, z) by a y-hinge angle phi (arrays of shape (N,))."""
    c, s = np.cos(phi), np.sin(phi)
    return np.stack([v[0] * c + v[1] * s, -v[0] * s + v[1] * c], axis=-1)


def chain_of(b):
    out = []
    while b >= 0:
        out.append(b)
        b = BODIES[b][0]
    return out


CHAINS = [chain_of(b) for b in range(len(BODIES))]


def kinematics(q, qd):
    """Joint positions, pitches, absolute angular velocities and velocity-product accelerations."""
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
    """Translational Jacobian (N, 2, NQ) of world point p attached to body b."""
    n = p.shape[0]
    J = np.zeros((n, 2, NQ))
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
    # rigid bodies: inertia, gravity, centripetal terms
    for b, (par, idx, jpos, com, m, hl, rad) in enumerate(BODIES):
        rc = rot(phi[b], com)
        pc = pj[b] + rc
        J = point_jacobian(b, pc, pj)
        jw = np.zeros(NQ)
        for k in CHAINS[b]:
            jw[BODIES[k][1]] = 1.0
        L = 2.0 * hl + 2.0 * rad
        inertia = m * (L * L / 12.0 + rad * rad / 4.0)
        M += m * np.einsum('nki,nkj->nij', J, J) + inertia * np.outer(jw, jw)[None]
        a_bias = aj[b] - (om[b] ** 2)[:, None] * rc
        f = -m * a_bias
        f[:, 1] -= m * GRAV
        F += np.einsum('nki,nk->ni', J, f)
    M[:, 3:, 3:] += np.diag(ARMATURE)[None]
    # motors, damping, joint limits
    qj, qdj = q[:, 3:], qd[:, 3:]
    F[:, 3:] += tau_motor - DAMP * qdj
    over = np.minimum(qj - Q_LO, 0.0) + np.maximum(qj - Q_HI, 0.0)
    push_out = (over * qdj) > 0.0
    t_lim = -K_LIMIT * over - C_LIMIT * qdj * push_out
    F[:, 3:] += np.clip(t_lim, -TAU_LIMIT_MAX, TAU_LIMIT_MAX) * (over != 0.0)
    # ground contact (plane z = 0)
    for b, pt, rad in CONTACTS:
        p = pj[b] + rot(phi[b], pt)
        J = point_jacobian(b, p, pj)
        v = np.einsum('nki,ni->nk', J, qd)
        depth = np.clip(rad - p[:, 1], 0.0, 0.2)
        active = depth > 0.0
        fn = np.clip(K_GROUND * depth - C_GROUND * v[:, 1], 0.0, FN_MAX) * active
        ft = -MU * fn * np.tanh(v[:, 0] / V_SLIP)
        F += np.einsum('nki,nk->ni', J, np.stack([ft, fn], axis=-1))
    qdd = np.linalg.solve(M, F[..., None])[..., 0]
    return np.clip(qdd, -5e3, 5e3)


def do_simulation(observation, action):
    obs = np.asarray(observation, dtype=float)
    act = np.asarray(action, dtype=float)
    shape = obs.shape
    o = obs.reshape(-1, 11)
    a = np.broadcast_to(act, shape[:-1] + (3,)).reshape(-1, 3)
    n = o.shape[0]
    q = np.zeros((n, NQ))
    qd = np.zeros((n, NQ))
    q[:, 1:6] = o[:, 0:5]          # rootx is not observed; flat ground makes it irrelevant
    qd[:, 0:6] = o[:, 5:11]
    tau = GEAR * np.clip(a, -1.0, 1.0)
    for _ in range(N_SUB):
        qdd = dynamics(q, qd, tau)
        qd = np.clip(qd + H * qdd, -100.0, 100.0)
        q = q + H * qd
    out = np.empty_like(o)
    out[:, 0:5] = q[:, 1:6]
    out[:, 5:11] = np.clip(qd, -10.0, 10.0)
    out = np.nan_to_num(out, nan=0.0, posinf=10.0, neginf=-10.0)
    return out.reshape(shape)
