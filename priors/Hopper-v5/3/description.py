import math
import numpy as np


class Hopper:
    """
    Environment Description
    -----------------------
    This environment is based on the work of Erez, Tassa, and Todorov in ["Infinite Horizon Model Predictive Control for Nonlinear Periodic Tasks"](https://www.roboticsproceedings.org/rss07/p10.pdf).
    The environment aims to increase the number of independent state and control variables compared to classical control environments.
    The hopper is a two-dimensional one-legged figure consisting of four main body parts - the torso at the top, the thigh in the middle, the leg at the bottom, and a single foot on which the entire body rests.
    The goal is to make hops that move in the forward (right) direction by applying torque to the three hinges that connect the four body parts.

    In the observation the velocities (qvel) are clipped to [-10, 10].

    As by default, the observation leaves out the global horizontal position of the robot (the first entry of qpos).

    Action Space
    ------------
    Box([-1.0, -1.0, -1.0], [1.0, 1.0, 1.0], (3,))
    action[0]: Torque applied on the thigh rotor (name: thigh_joint, joint: hinge, unit: torque (N m)), control range [-1.0, 1.0]
    action[1]: Torque applied on the leg rotor (name: leg_joint, joint: hinge, unit: torque (N m)), control range [-1.0, 1.0]
    action[2]: Torque applied on the foot rotor (name: foot_joint, joint: hinge, unit: torque (N m)), control range [-1.0, 1.0]

    Observation Space
    -----------------
    Box(-inf, inf, (11,))
    observation[0]: z-coordinate of the torso (height of hopper) (name: rootz, joint: slide, unit: position (m))
    observation[1]: angle of the torso (name: rooty, joint: hinge, unit: angle (rad))
    observation[2]: angle of the thigh joint (name: thigh_joint, joint: hinge, unit: angle (rad))
    observation[3]: angle of the leg joint (name: leg_joint, joint: hinge, unit: angle (rad))
    observation[4]: angle of the foot joint (name: foot_joint, joint: hinge, unit: angle (rad))
    observation[5]: velocity of the x-coordinate of the torso (name: rootx, joint: slide, unit: velocity (m/s))
    observation[6]: velocity of the z-coordinate (height) of the torso (name: rootz, joint: slide, unit: velocity (m/s))
    observation[7]: angular velocity of the angle of the torso (name: rooty, joint: hinge, unit: angular velocity (rad/s))
    observation[8]: angular velocity of the thigh hinge (name: thigh_joint, joint: hinge, unit: angular velocity (rad/s))
    observation[9]: angular velocity of the leg hinge (name: leg_joint, joint: hinge, unit: angular velocity (rad/s))
    observation[10]: angular velocity of the foot hinge (name: foot_joint, joint: hinge, unit: angular velocity (rad/s))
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
            'foot': {'parent': 'leg', 'pos': [0.13, 0.0, -0.35], 'mass': 5.315575, 'geoms': [{'type': 'capsule', 'size': [0.06, 0.195]}]},
        }
        # joints: type, child body, range (rad or m; None = unlimited), damping, stiffness, armature
        self.joints = {
            'rootx': {'type': 'slide', 'body': 'torso', 'range': None, 'damping': 0.0, 'stiffness': 0.0, 'armature': 0.0},
            'rootz': {'type': 'slide', 'body': 'torso', 'range': None, 'damping': 0.0, 'stiffness': 0.0, 'armature': 0.0},
            'rooty': {'type': 'hinge', 'body': 'torso', 'range': None, 'damping': 0.0, 'stiffness': 0.0, 'armature': 0.0},
            'thigh_joint': {'type': 'hinge', 'body': 'thigh', 'range': [-2.617994, 0.0], 'damping': 1.0, 'stiffness': 0.0, 'armature': 1.0},
            'leg_joint': {'type': 'hinge', 'body': 'leg', 'range': [-2.617994, 0.0], 'damping': 1.0, 'stiffness': 0.0, 'armature': 1.0},
            'foot_joint': {'type': 'hinge', 'body': 'foot', 'range': [-0.785398, 0.785398], 'damping': 1.0, 'stiffness': 0.0, 'armature': 1.0},
        }
        # actuators: force = gain * control (+ bias[0] + bias[1] * length + bias[2] * velocity if given),
        # applied through gear; control is clipped to ctrl_range and, when 'dynamics' is 'filter', replaced
        # by an activation that follows it with the given time constant
        self.actuators = {
            'actuator_0': {'joint': 'thigh_joint', 'gear': 200.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
            'actuator_1': {'joint': 'leg_joint', 'gear': 200.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
            'actuator_2': {'joint': 'foot_joint', 'gear': 200.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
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
