import math

import numpy as np

# ---- configuration (from the Walker2d class) -------------------------------------------
DT = 0.002 * 4  # timestep * frame_skip: one environment step
GRAVITY = 9.81
GEAR = 100.0
DAMPING = 0.1
ARMATURE = 0.01
VEL_CLIP = 10.0  # the environment clips the observed velocities to [-10, 10]

M_TORSO, M_THIGH, M_LEG, M_FOOT = 3.665191, 4.057891, 2.781357, 3.166725
M_TOTAL = M_TORSO + 2.0 * (M_THIGH + M_LEG + M_FOOT)

L_TORSO_HALF = 0.2  # torso centre to hip
L_THIGH = 0.45  # hip to knee
L_LEG = 0.5  # knee to ankle
FOOT_LENGTH, FOOT_RADIUS = 0.2, 0.06  # the foot points forward from the ankle

# joint order in one leg: thigh, leg, foot (the same for the right and the left leg)
JOINT_LOW = (-2.617994, -2.617994, -0.785398)
JOINT_HIGH = (0.0, 0.0, 0.785398)

# effective inertia at each hinge: rotor armature + the chain of bodies below the joint
# (the relative inertia of two free bodies turning against each other: the chain below the joint
# and the rest of the walker, both free to translate, so far below the inertia about the hinge)
I_THIGH = ARMATURE + 0.35 * M_THIGH * (2.0 * 0.225) ** 2 / 3.0
I_LEG = ARMATURE + 0.35 * M_LEG * (2.0 * 0.25) ** 2 / 3.0
I_FOOT = ARMATURE + 0.35 * M_FOOT * FOOT_LENGTH ** 2 / 3.0 + 0.05
JOINT_INERTIA = (I_THIGH, I_LEG, I_FOOT)

I_BODY = ARMATURE + M_TORSO * (2.0 * L_TORSO_HALF) ** 2 / 3.0  # torso about the hip (kg m^2)
I_PIVOT = I_BODY + M_TOTAL * 1.0 ** 2  # pitch inertia about the planted feet (h ~ 1 m)

K_LIMIT, C_LIMIT = 300.0, 10.0  # soft joint limits
K_CONTACT = 1.0e4  # floor stiffness per foot (N/m)
C_CONTACT = 2.0 * math.sqrt(K_CONTACT * M_TOTAL) * 0.5  # floor damping (half critical)
CONTACT_MARGIN = 0.01  # a foot counts as touching slightly before it penetrates (m)
CONTACT_DEPTH = 0.02  # depth over which contact becomes fully established (m)
STANCE_COUPLING = 0.03  # partial: the feet roll and slip, so they are never perfectly pinned
STANCE_FRICTION = 2.0  # 1/s: horizontal velocity decay while a foot is planted


def _clip(x, low, high):
    return np.minimum(np.maximum(x, low), high)


def motor_torques(action, first):
    """Step 1: torque = gear * clip(action, -1, 1) at thigh, leg and foot of one leg."""
    return [GEAR * _clip(action[..., first + j], -1.0, 1.0) for j in range(3)]


def passive_torque(angle, rate, low, high):
    """Step 2: viscous damping plus a soft spring-damper outside the joint range."""
    excess = angle - _clip(angle, low, high)
    return -(DAMPING + C_LIMIT * (excess != 0.0)) * rate - K_LIMIT * excess


def sin_cos(angle):
    """sin and cos of an absolute segment angle, evaluated in float32 (ample for a prior, much faster)."""
    angle32 = angle.astype(np.float32)
    return np.sin(angle32), np.cos(angle32)


def leg_trig(torso_trig, torso_angle, angles):
    """Absolute angles of thigh, leg and foot of one leg, as (sin, cos) pairs, torso first.

    The torso angle turns about +y, the joint angles about -y, so the joint angles are subtracted.
    """
    phi_1 = torso_angle - angles[0]
    phi_2 = phi_1 - angles[1]
    return [torso_trig] + [sin_cos(phi) for phi in (phi_1, phi_2, phi_2 - angles[2])]


def foot_contact(height, trig):
    """Step 5: penetration depth of the lowest foot point, a 0..1 contact weight, the contact lever."""
    (_, cos_t), (_, cos_1), (_, cos_2), (sin_3, _) = trig
    ankle_z = height - L_TORSO_HALF * cos_t - L_THIGH * cos_1 - L_LEG * cos_2
    toe_lower = sin_3 > 0.0  # toe height offset is -0.2 sin(phi_3); the heel is at the ankle
    lowest = ankle_z - FOOT_RADIUS - FOOT_LENGTH * np.maximum(sin_3, 0.0)
    depth = np.maximum(0.0, -lowest)
    weight = _clip((CONTACT_MARGIN - lowest) / CONTACT_DEPTH, 0.0, 1.0)
    lever = np.where(toe_lower, FOOT_LENGTH, 0.0)  # contact point along the foot axis
    return depth, weight, lever


def joint_rate(rate, torque, inertia, weight):
    """Step 3: semi-implicit Euler velocity update; a planted foot adds effective inertia."""
    return _clip(rate + DT * torque / (inertia * (1.0 + weight)), -VEL_CLIP, VEL_CLIP)


def ground_force(depth, vz):
    """Step 6: spring-damper normal force of the floor under one foot (never pulling)."""
    return np.maximum(0.0, K_CONTACT * depth - C_CONTACT * vz) * (depth > 0.0)


def pinned_foot_velocity(trig, rates, lever):
    """Step 7: torso velocity implied by a contact point that does not slide, -d/dt (contact - torso)."""
    (sin_t, cos_t), (sin_1, cos_1), (sin_2, cos_2), (sin_3, cos_3) = trig
    rate_t, rate_1, rate_2, rate_3 = rates
    rx = -(L_TORSO_HALF * cos_t * rate_t + L_THIGH * cos_1 * rate_1
           + L_LEG * cos_2 * rate_2) - lever * sin_3 * rate_3
    rz = (L_TORSO_HALF * sin_t * rate_t + L_THIGH * sin_1 * rate_1
          + L_LEG * sin_2 * rate_2) - lever * cos_3 * rate_3
    return -rx, -rz


def absolute_rates(torso_rate, joint_rates):
    """Absolute angular velocities of torso, thigh, leg and foot of one leg."""
    rate_1 = torso_rate - joint_rates[0]
    rate_2 = rate_1 - joint_rates[1]
    return torso_rate, rate_1, rate_2, rate_2 - joint_rates[2]


def torso_velocity(vx, vz, force, weight, pinned):
    """Steps 6-7: gravity and floor force on vz; stance coupling and friction on vx, vz."""
    vz_free = vz + DT * (force * (1.0 / M_TOTAL) - GRAVITY)
    vx_free = vx * (1.0 - DT * STANCE_FRICTION * weight)
    blend = STANCE_COUPLING * weight
    vx_new = vx_free + blend * (pinned[0] - vx_free)
    vz_new = vz_free + blend * (np.maximum(pinned[1], vz_free) - vz_free)
    return _clip(vx_new, -VEL_CLIP, VEL_CLIP), _clip(vz_new, -VEL_CLIP, VEL_CLIP)


def torso_pitch_rate(sin_torso, torso_rate, thigh_torque, weight):
    """Step 8: reaction torque of both thigh motors; in stance also gravity about the feet.

    The reaction -tau about -y (the joint axis) is +tau about +y (the torso axis).
    """
    air = thigh_torque * (1.0 / I_BODY)
    stance = (M_TOTAL * GRAVITY * sin_torso + thigh_torque) * (1.0 / I_PIVOT)
    alpha = air + weight * (stance - air)
    return _clip(torso_rate + DT * alpha, -VEL_CLIP, VEL_CLIP)


def do_simulation(observation, action):
    """Next Walker2d-v5 observation, (17,) or (N, 17), from the observation and action, (6,) or (N, 6)."""
    obs = np.asarray(observation, dtype=np.float64)
    act = np.asarray(action, dtype=np.float64)
    # one contiguous row per observation dimension: elementwise numpy work is fastest that way
    o = np.ascontiguousarray(np.moveaxis(obs, -1, 0))
    height, torso_angle, vx, vz, torso_rate = o[0], o[1], o[8], o[9], o[10]
    torso_trig = sin_cos(torso_angle)

    legs = []
    for first_angle, first_rate, first_act in ((2, 11, 0), (5, 14, 3)):  # right leg, left leg
        angles = (o[first_angle], o[first_angle + 1], o[first_angle + 2])
        rates = (o[first_rate], o[first_rate + 1], o[first_rate + 2])
        motor = motor_torques(act, first_act)  # Step 1
        torques = [motor[j] + passive_torque(angles[j], rates[j], JOINT_LOW[j], JOINT_HIGH[j])
                   for j in range(3)]  # Step 2
        trig = leg_trig(torso_trig, torso_angle, angles)
        depth, weight, lever = foot_contact(height, trig)  # Step 5
        new_rates = [joint_rate(rates[j], torques[j], JOINT_INERTIA[j], weight)
                     for j in range(3)]  # Step 3
        new_angles = [angles[j] + DT * new_rates[j] for j in range(3)]  # Step 4
        legs.append((motor[0], trig, depth, weight, lever, new_rates, new_angles))

    (thigh_r, trig_r, depth_r, w_r, lever_r, rates_r, angles_r) = legs[0]
    (thigh_l, trig_l, depth_l, w_l, lever_l, rates_l, angles_l) = legs[1]
    force = ground_force(depth_r, vz) + ground_force(depth_l, vz)  # Step 6
    w_sum = w_r + w_l
    weight = np.minimum(w_sum, 1.0)
    new_torso_rate = torso_pitch_rate(torso_trig[0], torso_rate, thigh_r + thigh_l, weight)  # Step 8

    # Step 7: contact-weighted mean of the velocities implied by each planted foot
    pin_r = pinned_foot_velocity(trig_r, absolute_rates(new_torso_rate, rates_r), lever_r)
    pin_l = pinned_foot_velocity(trig_l, absolute_rates(new_torso_rate, rates_l), lever_l)
    share = w_r / np.maximum(w_sum, 1e-6)
    pinned = (pin_l[0] + share * (pin_r[0] - pin_l[0]), pin_l[1] + share * (pin_r[1] - pin_l[1]))
    new_vx, new_vz = torso_velocity(vx, vz, force, weight, pinned)  # Steps 6-7

    # Step 9: same layout as the input observation
    out = np.empty_like(o)
    out[0] = height + DT * new_vz
    out[1] = torso_angle + DT * new_torso_rate
    out[2], out[3], out[4] = angles_r
    out[5], out[6], out[7] = angles_l
    out[8], out[9], out[10] = new_vx, new_vz, new_torso_rate
    out[11], out[12], out[13] = rates_r
    out[14], out[15], out[16] = rates_l
    return np.moveaxis(out, 0, -1)
