import math

import numpy as np

# ---- configuration (from the DogDomain class) ------------------------------------------
DT = 0.005 * 3 * 2  # physics timestep * physics steps per control step * action repeat = 0.03 s
PHYSICS_STEPS = 6  # physics steps per agent step
TIME_CONSTANT = 0.05  # activation filter of every actuator (s)
GRAVITY = 9.81
TOTAL_MASS = 10.24  # sum of the body masses (kg)

# joint order of observation[0:73] (joint_angles) and observation[73:146] (joint_velocites)
JOINTS = ('L_1_extend', 'L_1_bend', 'L_2_twist', 'L_3_extend', 'L_3_bend', 'L_4_twist', 'L_5_extend',
          'L_5_bend', 'L_6_twist', 'L_7_extend', 'L_7_bend', 'hip_L_supinate', 'hip_L_abduct',
          'hip_L_extend', 'knee_L', 'ankle_L', 'toe_L', 'hip_R_supinate', 'hip_R_abduct', 'hip_R_extend',
          'knee_R', 'ankle_R', 'toe_R', 'Ca_1_extend', 'Ca_2_bend', 'Ca_3_extend', 'Ca_4_bend',
          'Ca_5_extend', 'Ca_6_bend', 'Ca_7_extend', 'Ca_8_bend', 'Ca_9_extend', 'Ca_10_bend',
          'Ca_11_extend', 'Ca_12_bend', 'Ca_13_extend', 'Ca_14_bend', 'Ca_15_extend', 'Ca_16_bend',
          'Ca_17_extend', 'Ca_18_bend', 'Ca_19_extend', 'Ca_20_bend', 'Ca_21_extend', 'C_7_extend',
          'C_7_bend', 'C_6_twist', 'C_5_extend', 'C_5_bend', 'C_4_twist', 'C_3_extend', 'C_3_bend',
          'C_2_twist', 'C_1_extend', 'C_1_bend', 'atlas', 'mandible', 'scapula_L_supinate',
          'scapula_L_abduct', 'scapula_L_extend', 'shoulder_L_supinate', 'shoulder_L_extend', 'elbow_L',
          'wrist_L', 'finger_L', 'scapula_R_supinate', 'scapula_R_abduct', 'scapula_R_extend',
          'shoulder_R_supinate', 'shoulder_R_extend', 'elbow_R', 'wrist_R', 'finger_R')
# action / actuator order (observation[185:223] holds the activations in the same order)
ACTUATORS = ('lumbar_extend', 'lumbar_bend', 'lumbar_twist', 'cervical_extend', 'cervical_bend',
             'cervical_twist', 'caudal_extend', 'caudal_bend', 'hip_L_supinate', 'hip_L_abduct',
             'hip_L_extend', 'knee_L', 'ankle_L', 'toe_L', 'hip_R_supinate', 'hip_R_abduct',
             'hip_R_extend', 'knee_R', 'ankle_R', 'toe_R', 'atlas', 'mandible', 'scapula_L_supinate',
             'scapula_L_abduct', 'scapula_L_extend', 'shoulder_L_supinate', 'shoulder_L_extend',
             'elbow_L', 'wrist_L', 'finger_L', 'scapula_R_supinate', 'scapula_R_abduct',
             'scapula_R_extend', 'shoulder_R_supinate', 'shoulder_R_extend', 'elbow_R', 'wrist_R',
             'finger_R')

# joint kinds: (actuator gain N m per unit activation, effective damping N m s/rad, effective
# inertia kg m^2, effective stiffness N m/rad, joint range rad). The effective damping and inertia
# include the bodies each joint drags along; the stiffness includes the soft joint limits.
KINDS = {
    'lumbar_extend': (60.0, 6.0, 0.11, 50.0, (-0.427606, 0.427606)),
    'lumbar_bend': (40.0, 6.0, 0.11, 50.0, (-0.366519, 0.366519)),
    'lumbar_twist': (40.0, 6.0, 0.11, 50.0, (-0.285065, 0.285065)),
    'cervical_extend': (20.0, 4.0, 0.05, 7.0, (-0.305433, 1.069014)),
    'cervical_bend': (20.0, 4.0, 0.05, 7.0, (-0.610865, 0.610865)),
    'cervical_twist': (14.0, 4.0, 0.05, 7.0, (-0.407238, 0.407238)),
    'caudal_extend': (0.5, 0.35, 0.005, 0.3, (-0.261799, 0.261799)),
    'caudal_bend': (0.5, 0.35, 0.005, 0.3, (-0.261799, 0.261799)),
    'hip_supinate': (10.0, 1.0, 0.02, 13.0, (-0.349066, 0.349066)),
    'hip_abduct': (10.0, 0.7, 0.025, 8.0, (-0.523599, 1.570796)),
    'hip_extend': (40.0, 1.1, 0.028, 10.0, (-2.268928, 1.047198)),
    'knee': (30.0, 1.0, 0.013, 6.5, (-2.094395, 0.174533)),
    'ankle': (20.0, 0.55, 0.0055, 5.0, (-1.745329, 0.349066)),
    'toe': (2.0, 0.05, 0.0005, 2.4, (-0.261799, 1.22173)),
    'atlas': (10.0, 0.5, 0.005, 8.0, (-0.261799, 0.523599)),
    'mandible': (3.0, 0.3, 0.003, 3.7, (-0.261799, 0.349066)),
    'scapula_supinate': (30.0, 2.4, 0.024, 20.0, (-0.261799, 0.610865)),
    'scapula_abduct': (30.0, 2.4, 0.024, 20.0, (-0.261799, 0.349066)),
    'scapula_extend': (30.0, 2.4, 0.024, 20.0, (-0.523599, 0.523599)),
    'shoulder_supinate': (30.0, 1.8, 0.018, 17.0, (-0.523599, 0.261799)),
    'shoulder_extend': (30.0, 1.45, 0.015, 9.0, (-0.698132, 1.047198)),
    'elbow': (20.0, 0.6, 0.006, 4.2, (-1.745329, 0.523599)),
    'wrist': (10.0, 0.32, 0.0032, 2.2, (-1.919862, 0.174533)),
    'finger': (2.0, 0.04, 0.0004, 1.35, (-0.261799, 1.745329)),
}
LIMIT_SLACK = 0.1  # soft joint limits: the angle may overshoot its range a little (rad)
SPINE = {'L': 'lumbar', 'C': 'cervical', 'Ca': 'caudal'}


def joint_kind(name):
    """Kind of a joint: spine joints by segment and motion, limbs without their side."""
    parts = name.split('_')
    if parts[0] in SPINE:
        return SPINE[parts[0]] + '_' + parts[-1]
    return '_'.join(p for p in parts if p not in ('L', 'R'))


def actuator_of(name):
    """The actuator driving a joint: spine joints through their segment's tendon."""
    parts = name.split('_')
    if parts[0] in SPINE:
        return ACTUATORS.index(SPINE[parts[0]] + '_' + parts[-1])
    return ACTUATORS.index(name)


ACTUATOR_OF_JOINT = [actuator_of(n) for n in JOINTS]
_K = [KINDS[joint_kind(n)] for n in JOINTS]
GAIN = [k[0] for k in _K]
DAMPING = [k[1] for k in _K]
DECAY = [math.exp(-DT * k[1] / k[2]) for k in _K]
STIFFNESS = [k[3] for k in _K]
LOW = [k[4][0] - LIMIT_SLACK for k in _K]
HIGH = [k[4][1] + LIMIT_SLACK for k in _K]
FILTER_KEEP = (1.0 - 0.005 / TIME_CONSTANT) ** PHYSICS_STEPS  # Euler activation filter over 6 steps

# free body and sensors
SUPPORT_HEIGHT = 0.3  # below this torso height the dog lies on (is supported by) the floor (m)
SUPPORT_BAND = 0.1
TOUCH_FULL = 20.0  # touch reading (N) at which a paw counts as fully supporting
LIN_RETAIN = 0.85  # per-step retention of the torso velocity while supported
VELOCIMETER_RETAIN = 0.8
ANG_RETAIN = 0.6  # per-step retention of the angular velocity while supported
FORCE_RETAIN = 0.1  # contact forces decorrelate within a step
LOAD_SHARE = TOTAL_MASS * GRAVITY / 16.0  # typical share of the weight on one paw's touch sensor (N)


def _row(values):
    """Per-joint constants as a float32 vector broadcasting along the last (joint) axis."""
    return np.asarray(values, dtype=np.float32)


def activations(state, action):
    """Step 1: first-order activation filter of every actuator over the 6 physics steps."""
    control = np.clip(action, -1.0, 1.0)
    new_state = control + (state - control) * FILTER_KEEP
    return new_state, 0.5 * (state + new_state)  # new state and its mean over the step


def joint_velocities(angles, rates, mean_activation):
    """Steps 2-4: actuator (and tendon) torque, springs, damping; exponential relaxation over DT."""
    drive = _row(GAIN) * mean_activation[..., ACTUATOR_OF_JOINT] - _row(STIFFNESS) * angles
    decay = _row(DECAY)
    return rates * decay + (drive / _row(DAMPING)) * (1.0 - decay)


def joint_angles(angles, new_rates):
    """Step 5: angle' = angle + DT * rate', held within the (soft) joint range."""
    return np.minimum(np.maximum(angles + DT * new_rates, _row(LOW)), _row(HIGH))


def rotate_up(up, omega):
    """Step 8: the world-up vector seen in a body frame turns by -omega * DT (Rodrigues)."""
    wx, wy, wz = -DT * omega[0], -DT * omega[1], -DT * omega[2]
    theta2 = wx * wx + wy * wy + wz * wz
    theta = np.sqrt(theta2)
    small = theta < 1e-4
    safe = np.where(small, 1.0, theta)
    sinc = np.where(small, 1.0 - theta2 / 6.0, np.sin(safe) / safe)
    cosc = np.where(small, 0.5 - theta2 / 24.0, (1.0 - np.cos(safe)) / (safe * safe))
    ux, uy, uz = up
    cx, cy, cz = wy * uz - wz * uy, wz * ux - wx * uz, wx * uy - wy * ux
    dot = wx * ux + wy * uy + wz * uz
    return (ux + sinc * cx + cosc * (wx * dot - theta2 * ux),
            uy + sinc * cy + cosc * (wy * dot - theta2 * uy),
            uz + sinc * cz + cosc * (wz * dot - theta2 * uz))


def support(torso_height, touch):
    """Step 6: 0..1 weight of floor support, from the paws' touch sensors or a lying torso."""
    paws = np.clip(np.sum(np.maximum(touch, 0.0), axis=-1) / TOUCH_FULL, 0.0, 1.0)
    lying = np.clip((SUPPORT_HEIGHT - torso_height) / SUPPORT_BAND, 0.0, 1.0)
    return np.maximum(paws, lying)


def do_simulation(observation, action):
    """Next dog observation, (223,) or (N, 223), from the observation and action, (38,) or (N, 38)."""
    obs = np.asarray(observation, dtype=np.float64)
    # float32 arithmetic (ample for a coarse prior, faster); each key is a block along the last axis
    # (o[..., 160:163], the accelerometer, is not needed: its next reading follows from Step 10)
    o = obs.astype(np.float32)
    act = np.asarray(action, dtype=np.float32)
    angles, rates = o[..., 0:73], o[..., 73:146]
    torso_h, pelvis_h = o[..., 146], o[..., 147]
    skull_up, torso_up, pelvis_up = [(o[..., i], o[..., i + 1], o[..., i + 2]) for i in (148, 151, 154)]
    vel = (o[..., 157], o[..., 158], o[..., 159])
    velocimeter = (o[..., 163], o[..., 164], o[..., 165])
    gyro = (o[..., 166], o[..., 167], o[..., 168])
    forces, touch, state = o[..., 169:181], o[..., 181:185], o[..., 185:223]

    new_state, mean_act = activations(state, act)  # Step 1
    new_rates = joint_velocities(angles, rates, mean_act)  # Steps 2-4
    new_angles = joint_angles(angles, new_rates)  # Step 5
    w = support(torso_h, touch)  # Step 6

    # Step 7: torso linear velocity (torso frame): gravity along -up, cancelled by the floor's support
    keep = 1.0 + w * (LIN_RETAIN - 1.0)
    fall = (1.0 - w) * DT * GRAVITY
    new_vel = tuple(vel[i] * keep - fall * torso_up[i] for i in range(3))
    vkeep = 1.0 + w * (VELOCIMETER_RETAIN - 1.0)
    new_velocimeter = [velocimeter[i] * vkeep - fall * skull_up[i] for i in range(3)]  # head frame

    # Step 8: angular velocity of the head (gyro, skull frame) turns the skull's z_projection; the
    # torso's and pelvis' own angular velocities are not observed, so their tilt is kept
    akeep = 1.0 + w * (ANG_RETAIN - 1.0)
    new_gyro = tuple(g * akeep for g in gyro)
    mean_gyro = tuple(0.5 * (gyro[i] + new_gyro[i]) for i in range(3))
    new_ups = [rotate_up(skull_up, mean_gyro), torso_up, pelvis_up]

    # Step 9: torso and pelvis heights from the world-vertical velocity up . v
    vz = sum(0.5 * (vel[i] + new_vel[i]) * torso_up[i] for i in range(3))
    vz = vz * (1.0 - w) + np.maximum(vz, 0.0) * w * LIN_RETAIN  # a supported body does not sink
    new_torso_h, new_pelvis_h = torso_h + DT * vz, pelvis_h + DT * vz

    # Step 10: the head's accelerometer reads (dv/dt - g) in the skull frame, i.e. +g * up at rest
    new_up = new_ups[0]
    new_accel = [GRAVITY * new_up[i] + (new_velocimeter[i] - velocimeter[i]) / DT for i in range(3)]
    new_forces = forces * FORCE_RETAIN  # Step 11: contact forces and touch decorrelate
    new_touch = np.maximum(touch * FORCE_RETAIN + (1.0 - FORCE_RETAIN) * LOAD_SHARE * w[..., None], 0.0)

    out = np.empty(o.shape, dtype=np.float64)  # Step 12: same layout as the input observation
    out[..., 0:73], out[..., 73:146] = new_angles, new_rates
    out[..., 146], out[..., 147] = new_torso_h, new_pelvis_h
    for base, up in zip((148, 151, 154), new_ups):
        out[..., base], out[..., base + 1], out[..., base + 2] = up
    out[..., 157], out[..., 158], out[..., 159] = new_vel
    for i in range(3):
        out[..., 160 + i], out[..., 163 + i], out[..., 166 + i] = new_accel[i], new_velocimeter[i], new_gyro[i]
    out[..., 169:181], out[..., 181:185], out[..., 185:223] = new_forces, new_touch, new_state
    return out
