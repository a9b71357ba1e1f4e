import math

import numpy as np

# ---- configuration (from the HalfCheetah class) ----------------------------------------
DT = 0.01 * 5  # timestep * frame_skip: one environment step
GRAVITY = 9.81
ARMATURE = 0.1
TORSO_Z0 = 0.7  # rootz is measured from the initial torso height
VEL_BOUND = 50.0  # safeguard for extreme inputs

M_TORSO = 6.250209
M_BACK = (1.543515, 1.587448, 1.095397)  # bthigh, bshin, bfoot
M_FRONT = (1.438075, 1.200837, 0.884519)  # fthigh, fshin, ffoot
M_TOTAL = M_TORSO + sum(M_BACK) + sum(M_FRONT)

# joint order: bthigh, bshin, bfoot, fthigh, fshin, ffoot
GEAR = (120.0, 90.0, 60.0, 120.0, 60.0, 30.0)
STIFFNESS = (240.0, 180.0, 120.0, 180.0, 120.0, 60.0)
DAMPING = (6.0, 4.5, 3.0, 4.5, 3.0, 1.5)
JOINT_LOW = (-0.52, -0.785, -0.4, -1.0, -1.2, -0.5)
JOINT_HIGH = (1.05, 0.785, 0.785, 0.7, 0.87, 0.5)

# leg geometry: hinge offsets (x, z) in the parent frame and the foot tip in the foot frame
BACK_LEG = ((-0.5, 0.0), (0.16, -0.25), (-0.28, -0.14), (0.0, -2.0 * 0.094))
FRONT_LEG = ((0.5, 0.0), (-0.14, -0.24), (0.13, -0.18), (0.0, -2.0 * 0.07))
FOOT_RADIUS = 0.046


def _chain_inertia(masses, offsets, first):
    """Inertia about hinge `first` of the links below it, each a point mass at its segment middle."""
    total, x, z = 0.0, 0.0, 0.0
    for j in range(first, 3):
        dx, dz = offsets[j + 1]
        total += masses[j] * ((x + 0.5 * dx) ** 2 + (z + 0.5 * dz) ** 2)
        x, z = x + dx, z + dz
    return total


CHAIN_SHARE = 0.35  # the parent links counter-move, so about a third of the chain inertia resists
JOINT_INERTIA = tuple(
    ARMATURE + CHAIN_SHARE * _chain_inertia(masses, leg, j)
    for masses, leg in ((M_BACK, BACK_LEG), (M_FRONT, FRONT_LEG)) for j in range(3))

I_PITCH = 3.0  # whole-body pitch inertia about the centre of mass (kg m^2)

K_LIMIT, C_LIMIT = 500.0, 5.0  # soft joint limits
K_CONTACT = 5.0e3  # floor stiffness per foot (N/m)
C_CONTACT = 2.0 * math.sqrt(K_CONTACT * M_TOTAL) * 0.5  # floor damping per foot (half critical)
CONTACT_MARGIN = 0.01  # a foot counts as touching slightly before it penetrates (m)
CONTACT_DEPTH = 0.02  # depth over which contact becomes fully established (m)
FRICTION = 0.4
STANCE_COUPLING = 0.2  # share of the pinned-foot velocity reached in one (long) step


def _clip(x, low, high):
    return np.minimum(np.maximum(x, low), high)


def motor_torque(action, j):
    """Step 1: torque = gear * clip(action, -1, 1)."""
    return GEAR[j] * _clip(action[..., j], -1.0, 1.0)


def passive_terms(angle, j):
    """Step 2: stiffness, damping and the angle-dependent torque of the joint, limits included."""
    excess = angle - _clip(angle, JOINT_LOW[j], JOINT_HIGH[j])
    outside = excess != 0.0
    stiffness = STIFFNESS[j] + K_LIMIT * outside
    damping = DAMPING[j] + C_LIMIT * outside
    spring_torque = -STIFFNESS[j] * angle - K_LIMIT * excess
    return stiffness, damping, spring_torque


def joint_rate(rate, motor, passive, inertia, weight):
    """Step 3: implicit Euler for the spring-damper; a planted foot adds effective inertia."""
    stiffness, damping, spring_torque = passive
    inv_i = 1.0 / (inertia * (1.0 + weight))
    new = (rate + DT * inv_i * (motor + spring_torque)) / (1.0 + inv_i * (DT * damping + DT * DT * stiffness))
    return _clip(new, -VEL_BOUND, VEL_BOUND)


def rotate(x, z, trig):
    """A point (x, z) of a link whose absolute angle has (sin, cos) = trig, in world axes."""
    s, c = trig
    return x * c + z * s, -x * s + z * c


def sin_cos(angle):
    """sin and cos of an absolute link angle."""
    return np.sin(angle), np.cos(angle)


def leg_segments(leg, trigs):
    """Step 5: the hip, knee, ankle and tip offsets of a leg rotated into world axes."""
    return [rotate(ox, oz, trig) for (ox, oz), trig in zip(leg, trigs)]


def foot_tip(segments):
    """Step 5: foot tip relative to the torso centre, (x, z)."""
    x = segments[0][0] + segments[1][0] + segments[2][0] + segments[3][0]
    z = segments[0][1] + segments[1][1] + segments[2][1] + segments[3][1]
    return x, z


def foot_tip_velocity_x(segments, rates):
    """Step 7: horizontal velocity of the foot tip relative to the torso centre.

    A rotated offset (dx, dz) turning at rate w moves with velocity w * (dz, -dx).
    """
    return sum(rate * dz for (_, dz), rate in zip(segments, rates))


def link_momentum(segments, masses, rates):
    """Steps 7-8: linear (px, pz) and angular (l) momentum of thigh, shin and foot relative to
    the torso centre, and their first mass moments (sx, sz); each link is a point mass at the
    middle of its segment."""
    px = pz = l = sx = sz = 0.0
    x = z = vx = vz = 0.0
    for j in range(3):
        (dx, dz), rate = segments[j], rates[j]  # up to the link's hinge
        x, z, vx, vz = x + dx, z + dz, vx + rate * dz, vz - rate * dx
        (hx, hz), hrate = segments[j + 1], 0.5 * rates[j + 1]  # half of the link's own segment
        cx, cz = x + 0.5 * hx, z + 0.5 * hz
        mvx, mvz = masses[j] * (vx + hrate * hz), masses[j] * (vz - hrate * hx)
        px, pz, l = px + mvx, pz + mvz, l + cz * mvx - cx * mvz
        sx, sz = sx + masses[j] * cx, sz + masses[j] * cz
    return px, pz, l, sx, sz


def absolute_rates(rate_t, joint_rates):
    """Absolute angular velocities of torso, thigh, shin and foot."""
    rate_1 = rate_t + joint_rates[0]
    rate_2 = rate_1 + joint_rates[1]
    return rate_t, rate_1, rate_2, rate_2 + joint_rates[2]


def contact(height, tip_z):
    """Step 5: penetration depth and 0..1 contact weight of a foot."""
    lowest = TORSO_Z0 + height + tip_z - FOOT_RADIUS
    depth = np.maximum(0.0, -lowest)
    weight = _clip((CONTACT_MARGIN - lowest) / CONTACT_DEPTH, 0.0, 1.0)
    return depth, weight


def vertical_velocity(vz, depth_sum, weight_sum):
    """Step 6: implicit spring-damper floor under the feet plus gravity; the floor never pulls."""
    free = vz - DT * GRAVITY
    new = (vz + DT * (K_CONTACT * depth_sum * (1.0 / M_TOTAL) - GRAVITY)) / (
        1.0 + weight_sum * ((DT * C_CONTACT + DT * DT * K_CONTACT) / M_TOTAL))
    new = np.maximum(new, free)
    normal = M_TOTAL * (new - free) * (1.0 / DT)
    return _clip(new, -VEL_BOUND, VEL_BOUND), normal


def horizontal_velocity(vx, pinned, weight, normal):
    """Step 7: move vx towards the pinned-foot velocity, limited by the friction force."""
    limit = FRICTION * normal * (DT / M_TOTAL)
    change = _clip(STANCE_COUPLING * weight * (pinned - vx), -limit, limit)
    return _clip(vx + change, -VEL_BOUND, VEL_BOUND)


def pitch_rate(rate, leg_spin, contact_torque, contact_damping):
    """Step 8: floor torques at the feet and the reaction to the legs' spin; damping implicit."""
    new = (rate + (DT * contact_torque - leg_spin) * (1.0 / I_PITCH)) / (
        1.0 + DT * contact_damping * (1.0 / I_PITCH))
    return _clip(new, -VEL_BOUND, VEL_BOUND)


def do_simulation(observation, action):
    """Next HalfCheetah-v5 observation, (17,) or (N, 17), from the observation and action, (6,) or (N, 6)."""
    obs = np.asarray(observation, dtype=np.float64)
    act = np.asarray(action, dtype=np.float64)
    # one contiguous row per dimension, in float32: ample precision for a prior, and faster
    o = np.ascontiguousarray(np.moveaxis(obs, -1, 0), dtype=np.float32)
    height, pitch, vx, vz, rate_t = o[0], o[1], o[8], o[9], o[10]
    trig_t = sin_cos(pitch)

    legs = []
    for leg, masses, first in ((BACK_LEG, M_BACK, 0), (FRONT_LEG, M_FRONT, 3)):
        angles = [o[2 + first + j] for j in range(3)]
        phi_1 = pitch + angles[0]
        phi_2 = phi_1 + angles[1]
        trigs = [trig_t] + [sin_cos(phi) for phi in (phi_1, phi_2, phi_2 + angles[2])]
        segments = leg_segments(leg, trigs)  # Step 5
        tip_x, tip_z = foot_tip(segments)
        depth, weight = contact(height, tip_z)
        new_rates = [joint_rate(o[11 + first + j], motor_torque(act, first + j),  # Steps 1-3
                                passive_terms(angles[j], first + j), JOINT_INERTIA[first + j], weight)
                     for j in range(3)]
        new_angles = [angles[j] + DT * new_rates[j] for j in range(3)]  # Step 4
        old_rates = [o[11 + first + j] for j in range(3)]
        legs.append((masses, segments, tip_x, depth, weight, new_rates, new_angles, old_rates))

    (masses_b, segs_b, x_b, depth_b, w_b, rates_b, angles_b, old_b) = legs[0]
    (masses_f, segs_f, x_f, depth_f, w_f, rates_f, angles_f, old_f) = legs[1]
    w_sum = w_b + w_f
    new_vz, normal = vertical_velocity(vz, depth_b + depth_f, w_sum)  # Step 6

    # Step 8: share the normal force between the feet by penetration (by weight if none penetrates)
    share_b = (depth_b + 1e-3 * w_b) / np.maximum(depth_b + depth_f + 1e-3 * w_sum, 1e-9)
    contact_torque = -normal * (x_b * share_b + x_f * (1.0 - share_b))
    contact_damping = C_CONTACT * (w_b * x_b * x_b + w_f * x_f * x_f)
    # the change of the legs' angular momentum caused by the joint motors, springs and dampers
    # (the momenta are linear in the angular velocities, so their change follows from the change
    # of the joint velocities, plus below the common turn of all links with the torso)
    leg_spin = px_sum = pz_sum = sx_sum = sz_sum = 0.0
    for masses, segments, old, new in ((masses_b, segs_b, old_b, rates_b),
                                       (masses_f, segs_f, old_f, rates_f)):
        px, pz, spin, sx, sz = link_momentum(segments, masses, absolute_rates(
            0.0, [new[j] - old[j] for j in range(3)]))
        leg_spin, px_sum, pz_sum = leg_spin + spin, px_sum + px, pz_sum + pz
        sx_sum, sz_sum = sx_sum + sx, sz_sum + sz
    new_rate_t = pitch_rate(rate_t, leg_spin, contact_torque, contact_damping)

    # Step 7: the velocity a pinned foot would impose, contact-weighted over the two feet
    pinned = []
    for segments, rates in ((segs_b, rates_b), (segs_f, rates_f)):
        pinned.append(-foot_tip_velocity_x(segments, absolute_rates(new_rate_t, rates)))
    share_w = w_b / np.maximum(w_sum, 1e-6)
    pinned_vx = pinned[1] + share_w * (pinned[0] - pinned[1])
    new_vx = horizontal_velocity(vx, pinned_vx, np.minimum(w_sum, 1.0), normal)

    # Step 7: internal momentum balance; when the legs speed up relative to the torso, the torso
    # moves the other way so that the momentum of the whole body does not change
    turn = new_rate_t - rate_t
    reaction_x = -(px_sum + turn * sz_sum)
    reaction_z = -(pz_sum - turn * sx_sum)
    new_vx = _clip(new_vx + reaction_x * (1.0 / M_TOTAL), -VEL_BOUND, VEL_BOUND)
    new_vz = _clip(new_vz + reaction_z * (1.0 / M_TOTAL), -VEL_BOUND, VEL_BOUND)

    # Step 9: same layout as the input observation
    out = np.empty_like(o)
    out[0] = height + DT * new_vz
    out[1] = pitch + DT * new_rate_t
    out[2], out[3], out[4] = angles_b
    out[5], out[6], out[7] = angles_f
    out[8], out[9], out[10] = new_vx, new_vz, new_rate_t
    out[11], out[12], out[13] = rates_b
    out[14], out[15], out[16] = rates_f
    return np.moveaxis(out, 0, -1).astype(np.float64)
