import math

import numpy as np

# ---- configuration (from the Hopper class) ---------------------------------------------
DT = 0.002 * 4  # timestep * frame_skip: one environment step
GRAVITY = 9.81
GEAR = 200.0
DAMPING = 1.0
ARMATURE = 1.0
VEL_CLIP = 10.0  # the environment clips the observed velocities to [-10, 10]

M_TORSO, M_THIGH, M_LEG, M_FOOT = 3.665191, 4.057891, 2.781357, 5.315575
M_TOTAL = M_TORSO + M_THIGH + M_LEG + M_FOOT

L_TORSO_HALF = 0.2  # torso centre to hip
L_THIGH = 0.45  # hip to knee
L_LEG = 0.5  # knee to ankle
FOOT_BACK, FOOT_FRONT, FOOT_RADIUS = 0.13, 0.26, 0.06

# joint order: thigh, leg, foot
JOINT_LOW = (-2.617994, -2.617994, -0.785398)
JOINT_HIGH = (0.0, 0.0, 0.785398)

# effective inertia at each hinge: rotor armature + the chain of bodies below the joint
I_THIGH = ARMATURE + M_THIGH * 0.225 ** 2 + M_LEG * 0.7 ** 2 + M_FOOT * 0.95 ** 2
I_LEG = ARMATURE + M_LEG * 0.25 ** 2 + M_FOOT * 0.5 ** 2
I_FOOT = ARMATURE + M_FOOT * (FOOT_BACK ** 2 + FOOT_FRONT ** 2) / 3.0
JOINT_INERTIA = (I_THIGH, I_LEG, I_FOOT)

I_BODY = 2.5  # whole-body pitch inertia about the centre of mass (kg m^2)
I_PIVOT = I_BODY + M_TOTAL * 1.0 ** 2  # pitch inertia about the planted foot (h ~ 1 m)

K_LIMIT, C_LIMIT = 300.0, 10.0  # soft joint limits
K_CONTACT = 2.0e4  # floor stiffness (N/m)
C_CONTACT = 2.0 * math.sqrt(K_CONTACT * M_TOTAL) * 0.5  # floor damping (half critical)
CONTACT_MARGIN = 0.01  # the foot counts as touching slightly before it penetrates (m)
CONTACT_DEPTH = 0.02  # depth over which contact becomes fully established (m)
STANCE_COUPLING = 0.1  # partial: the foot rolls and slips, so it is never perfectly pinned
STANCE_FRICTION = 2.0  # 1/s: horizontal velocity decay while the foot is planted


def _clip(x, low, high):
    return np.minimum(np.maximum(x, low), high)


def motor_torques(action):
    """Step 1: torque = gear * clip(action, -1, 1) at thigh, leg and foot."""
    return [GEAR * _clip(action[..., j], -1.0, 1.0) for j in range(3)]


def passive_torque(angle, rate, low, high):
    """Step 2: viscous damping plus a soft spring-damper outside the joint range."""
    excess = angle - _clip(angle, low, high)
    return -(DAMPING + C_LIMIT * (excess != 0.0)) * rate - K_LIMIT * excess


def sin_cos(angle):
    """sin and cos of an absolute segment angle, evaluated in float32 (ample for a prior, much faster)."""
    angle32 = angle.astype(np.float32)
    return np.sin(angle32), np.cos(angle32)


def foot_contact(height, trig):
    """Step 5: penetration depth of the lowest foot point, a 0..1 contact weight, the contact lever."""
    (_, cos_t), (_, cos_1), (_, cos_2), (sin_3, _) = trig
    ankle_z = height - L_TORSO_HALF * cos_t - L_THIGH * cos_1 - L_LEG * cos_2
    toe_lower = sin_3 > 0.0  # toe height offset is -0.26 sin(phi_3), heel +0.13 sin(phi_3)
    lowest = ankle_z - FOOT_RADIUS - np.where(toe_lower, FOOT_FRONT, FOOT_BACK) * np.abs(sin_3)
    depth = np.maximum(0.0, -lowest)
    weight = _clip((CONTACT_MARGIN - lowest) / CONTACT_DEPTH, 0.0, 1.0)
    lever = np.where(toe_lower, FOOT_FRONT, -FOOT_BACK)  # contact point along the foot axis
    return depth, weight, lever


def joint_rate(rate, torque, inertia, weight):
    """Step 3: semi-implicit Euler velocity update; a planted foot adds effective inertia."""
    return _clip(rate + DT * torque / (inertia * (1.0 + weight)), -VEL_CLIP, VEL_CLIP)


def ground_force(depth, vz):
    """Step 6: spring-damper normal force of the floor (never pulling)."""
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


def torso_velocity(vx, vz, force, weight, pinned):
    """Steps 6-7: gravity and floor force on vz; stance coupling and friction on vx, vz."""
    vz_free = vz + DT * (force * (1.0 / M_TOTAL) - GRAVITY)
    vx_free = vx * (1.0 - DT * STANCE_FRICTION * weight)
    blend = STANCE_COUPLING * weight
    vx_new = vx_free + blend * (pinned[0] - vx_free)
    vz_new = vz_free + blend * (np.maximum(pinned[1], vz_free) - vz_free)
    return _clip(vx_new, -VEL_CLIP, VEL_CLIP), _clip(vz_new, -VEL_CLIP, VEL_CLIP)


def torso_pitch_rate(sin_torso, torso_rate, thigh_torque, weight):
    """Step 8: reaction torque of the thigh motor; in stance also gravity about the foot.

    The thigh hinge turns about -y and the torso pitch about +y, so the reaction of a positive
    thigh torque pitches the torso in the positive direction.
    """
    air = thigh_torque * (1.0 / I_BODY)
    stance = (M_TOTAL * GRAVITY * sin_torso + thigh_torque) * (1.0 / I_PIVOT)
    alpha = air + weight * (stance - air)
    return _clip(torso_rate + DT * alpha, -VEL_CLIP, VEL_CLIP)


def do_simulation(observation, action):
    """Next Hopper-v5 observation, (11,) or (N, 11), from the observation and action, (3,) or (N, 3)."""
    obs = np.asarray(observation, dtype=np.float64)
    act = np.asarray(action, dtype=np.float64)
    # one contiguous row per observation dimension: elementwise numpy work is fastest that way
    o = np.ascontiguousarray(np.moveaxis(obs, -1, 0))
    height, torso_angle, vx, vz, torso_rate = o[0], o[1], o[5], o[6], o[7]
    angles, rates = (o[2], o[3], o[4]), (o[8], o[9], o[10])

    motor = motor_torques(act)  # Step 1
    torques = [motor[j] + passive_torque(angles[j], rates[j], JOINT_LOW[j], JOINT_HIGH[j])
               for j in range(3)]  # Step 2
    # absolute segment angles about +y: the leg hinges turn about -y, so their angles are subtracted
    phi_1 = torso_angle - angles[0]
    phi_2 = phi_1 - angles[1]
    trig = [sin_cos(phi) for phi in (torso_angle, phi_1, phi_2, phi_2 - angles[2])]
    depth, weight, lever = foot_contact(height, trig)  # Step 5
    new_rates = [joint_rate(rates[j], torques[j], JOINT_INERTIA[j], weight) for j in range(3)]  # Step 3
    new_angles = [angles[j] + DT * new_rates[j] for j in range(3)]  # Step 4
    force = ground_force(depth, vz)  # Step 6
    new_torso_rate = torso_pitch_rate(trig[0][0], torso_rate, motor[0], weight)  # Step 8
    rate_1 = new_torso_rate - new_rates[0]
    rate_2 = rate_1 - new_rates[1]
    pinned = pinned_foot_velocity(trig, (new_torso_rate, rate_1, rate_2, rate_2 - new_rates[2]), lever)
    new_vx, new_vz = torso_velocity(vx, vz, force, weight, pinned)  # Steps 6-7

    # Step 9: same layout as the input observation
    out = np.empty_like(o)
    out[0] = height + DT * new_vz
    out[1] = torso_angle + DT * new_torso_rate
    out[2], out[3], out[4] = new_angles
    out[5], out[6], out[7] = new_vx, new_vz, new_torso_rate
    out[8], out[9], out[10] = new_rates
    return np.moveaxis(out, 0, -1)
