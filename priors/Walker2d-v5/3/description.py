import math
import numpy as np


class Walker2d:
    """
    Environment Description
    -----------------------
    This environment builds on the [hopper](https://gymnasium.farama.org/environments/mujoco/hopper/) environment by adding another set of legs that allow the robot to walk forward instead of hop.
    Like other MuJoCo environments, this environment aims to increase the number of independent state and control variables compared to classical control environments.
    The walker is a two-dimensional bipedal robot consisting of seven main body parts - a single torso at the top (with the two legs splitting after the torso), two thighs in the middle below the torso, two legs below the thighs, and two feet attached to the legs on which the entire body rests.
    The goal is to walk in the forward (right) direction by applying torque to the six hinges connecting the seven body parts.

    In the observation the velocities (qvel) are clipped to [-10, 10].

    As by default, the observation leaves out the global horizontal position of the robot (the first entry of qpos).

    Action Space
    ------------
    Box([-1.0, -1.0, -1.0, -1.0, -1.0, -1.0], [1.0, 1.0, 1.0, 1.0, 1.0, 1.0], (6,))
    action[0]: Torque applied on the thigh rotor (name: thigh_joint, joint: hinge, unit: torque (N m)), control range [-1.0, 1.0]
    action[1]: Torque applied on the leg rotor (name: leg_joint, joint: hinge, unit: torque (N m)), control range [-1.0, 1.0]
    action[2]: Torque applied on the foot rotor (name: foot_joint, joint: hinge, unit: torque (N m)), control range [-1.0, 1.0]
    action[3]: Torque applied on the left thigh rotor (name: thigh_left_joint, joint: hinge, unit: torque (N m)), control range [-1.0, 1.0]
    action[4]: Torque applied on the left leg rotor (name: leg_left_joint, joint: hinge, unit: torque (N m)), control range [-1.0, 1.0]
    action[5]: Torque applied on the left foot rotor (name: foot_left_joint, joint: hinge, unit: torque (N m)), control range [-1.0, 1.0]

    Observation Space
    -----------------
    Box(-inf, inf, (17,))
    observation[0]: z-coordinate of the torso (height of Walker2d) (name: rootz, joint: slide, unit: position (m))
    observation[1]: angle of the torso (name: rooty, joint: hinge, unit: angle (rad))
    observation[2]: angle of the thigh joint (name: thigh_joint, joint: hinge, unit: angle (rad))
    observation[3]: angle of the leg joint (name: leg_joint, joint: hinge, unit: angle (rad))
    observation[4]: angle of the foot joint (name: foot_joint, joint: hinge, unit: angle (rad))
    observation[5]: angle of the left thigh joint (name: thigh_left_joint, joint: hinge, unit: angle (rad))
    observation[6]: angle of the left leg joint (name: leg_left_joint, joint: hinge, unit: angle (rad))
    observation[7]: angle of the left foot joint (name: foot_left_joint, joint: hinge, unit: angle (rad))
    observation[8]: velocity of the x-coordinate of the torso (name: rootx, joint: slide, unit: velocity (m/s))
    observation[9]: velocity of the z-coordinate (height) of the torso (name: rootz, joint: slide, unit: velocity (m/s))
    observation[10]: angular velocity of the angle of the torso (name: rooty, joint: hinge, unit: angular velocity (rad/s))
    observation[11]: angular velocity of the thigh hinge (name: thigh_joint, joint: hinge, unit: angular velocity (rad/s))
    observation[12]: angular velocity of the leg hinge (name: leg_joint, joint: hinge, unit: angular velocity (rad/s))
    observation[13]: angular velocity of the foot hinge (name: foot_joint, joint: hinge, unit: angular velocity (rad/s))
    observation[14]: angular velocity of the thigh hinge (name: thigh_left_joint, joint: hinge, unit: angular velocity (rad/s))
    observation[15]: angular velocity of the leg hinge (name: leg_left_joint, joint: hinge, unit: angular velocity (rad/s))
    observation[16]: angular velocity of the foot hinge (name: foot_left_joint, joint: hinge, unit: angular velocity (rad/s))
    """

    def __init__(self):
        """
        Initializes environmental configs and robotic states.
        """
        self.timestep = 0.002
        self.frame_skip = 4
        self.dt = 0.008  # seconds per environment step = timestep * frame_skip
        self.gravity = [0.0, 0.0, -9.81]  # m/s^2, world frame
        # bodies: parent, position in the parent frame (m), mass (kg), geoms (sizes in m)
        self.bodies = {
            'torso': {'parent': 'world', 'pos': [0.0, 0.0, 1.25], 'mass': 3.665191, 'geoms': [{'type': 'capsule', 'size': [0.05, 0.2]}]},
            'thigh': {'parent': 'torso', 'pos': [0.0, 0.0, -0.2], 'mass': 4.057891, 'geoms': [{'type': 'capsule', 'size': [0.05, 0.225]}]},
            'leg': {'parent': 'thigh', 'pos': [0.0, 0.0, -0.7], 'mass': 2.781357, 'geoms': [{'type': 'capsule', 'size': [0.04, 0.25]}]},
            'foot': {'parent': 'leg', 'pos': [0.2, 0.0, -0.35], 'mass': 3.166725, 'geoms': [{'type': 'capsule', 'size': [0.06, 0.1]}]},
            'thigh_left': {'parent': 'torso', 'pos': [0.0, 0.0, -0.2], 'mass': 4.057891, 'geoms': [{'type': 'capsule', 'size': [0.05, 0.225]}]},
            'leg_left': {'parent': 'thigh_left', 'pos': [0.0, 0.0, -0.7], 'mass': 2.781357, 'geoms': [{'type': 'capsule', 'size': [0.04, 0.25]}]},
            'foot_left': {'parent': 'leg_left', 'pos': [0.2, 0.0, -0.35], 'mass': 3.166725, 'geoms': [{'type': 'capsule', 'size': [0.06, 0.1]}]},
        }
        # joints: type, child body, range (rad or m; None = unlimited), damping, stiffness, armature
        self.joints = {
            'rootx': {'type': 'slide', 'body': 'torso', 'range': None, 'damping': 0.0, 'stiffness': 0.0, 'armature': 0.0},
            'rootz': {'type': 'slide', 'body': 'torso', 'range': None, 'damping': 0.0, 'stiffness': 0.0, 'armature': 0.0},
            'rooty': {'type': 'hinge', 'body': 'torso', 'range': None, 'damping': 0.0, 'stiffness': 0.0, 'armature': 0.0},
            'thigh_joint': {'type': 'hinge', 'body': 'thigh', 'range': [-2.617994, 0.0], 'damping': 0.1, 'stiffness': 0.0, 'armature': 0.01},
            'leg_joint': {'type': 'hinge', 'body': 'leg', 'range': [-2.617994, 0.0], 'damping': 0.1, 'stiffness': 0.0, 'armature': 0.01},
            'foot_joint': {'type': 'hinge', 'body': 'foot', 'range': [-0.785398, 0.785398], 'damping': 0.1, 'stiffness': 0.0, 'armature': 0.01},
            'thigh_left_joint': {'type': 'hinge', 'body': 'thigh_left', 'range': [-2.617994, 0.0], 'damping': 0.1, 'stiffness': 0.0, 'armature': 0.01},
            'leg_left_joint': {'type': 'hinge', 'body': 'leg_left', 'range': [-2.617994, 0.0], 'damping': 0.1, 'stiffness': 0.0, 'armature': 0.01},
            'foot_left_joint': {'type': 'hinge', 'body': 'foot_left', 'range': [-0.785398, 0.785398], 'damping': 0.1, 'stiffness': 0.0, 'armature': 0.01},
        }
        # actuators: force = gain * control (+ bias[0] + bias[1] * length + bias[2] * velocity if given),
        # applied through gear; control is clipped to ctrl_range and, when 'dynamics' is 'filter', replaced
        # by an activation that follows it with the given time constant
        self.actuators = {
            'actuator_0': {'joint': 'thigh_joint', 'gear': 100.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
            'actuator_1': {'joint': 'leg_joint', 'gear': 100.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
            'actuator_2': {'joint': 'foot_joint', 'gear': 100.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
            'actuator_3': {'joint': 'thigh_left_joint', 'gear': 100.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
            'actuator_4': {'joint': 'leg_left_joint', 'gear': 100.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
            'actuator_5': {'joint': 'foot_left_joint', 'gear': 100.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
        }

    def do_simulation(self, observation: np.ndarray, action: np.ndarray) -> np.ndarray:
        """
        Apply the given action to the current observation and return the next observation.

        Parameters
        ----------
        observation : np.ndarray
            The current observation, shape (obs_dim,). See the class docstring for what
            each dimension means.
        action : np.ndarray
            The action applied during this step, shape (act_dim,). See the class docstring.

        Returns
        -------
        next_observation : np.ndarray
            The observation one environment step later, shape (obs_dim,).
        """
        # TODO: implement the simulation step here
        pass
