import math
import numpy as np


class HalfCheetah:
    """
    Environment Description
    -----------------------
    This environment is based on the work of P. Wawrzyński in ["A Cat-Like Robot Real-Time Learning to Run"](http://staff.elka.pw.edu.pl/~pwawrzyn/pub-s/0812_LSCLRR.pdf).
    The HalfCheetah is a 2-dimensional robot consisting of 9 body parts and 8 joints connecting them (including two paws).
    The goal is to apply torque to the joints to make the cheetah run forward (right) as fast as possible, with a positive reward based on the distance moved forward and a negative reward for moving backward.
    The cheetah's torso and head are fixed, and torque can only be applied to the other 6 joints over the front and back thighs (which connect to the torso), the shins (which connect to the thighs), and the feet (which connect to the shins).

    As by default, the observation leaves out the global horizontal position of the robot (the first entry of qpos).

    Action Space
    ------------
    Box([-1.0, -1.0, -1.0, -1.0, -1.0, -1.0], [1.0, 1.0, 1.0, 1.0, 1.0, 1.0], (6,))
    action[0]: Torque applied on the back thigh rotor (name: bthigh, joint: hinge, unit: torque (N m)), control range [-1.0, 1.0]
    action[1]: Torque applied on the back shin rotor (name: bshin, joint: hinge, unit: torque (N m)), control range [-1.0, 1.0]
    action[2]: Torque applied on the back foot rotor (name: bfoot, joint: hinge, unit: torque (N m)), control range [-1.0, 1.0]
    action[3]: Torque applied on the front thigh rotor (name: fthigh, joint: hinge, unit: torque (N m)), control range [-1.0, 1.0]
    action[4]: Torque applied on the front shin rotor (name: fshin, joint: hinge, unit: torque (N m)), control range [-1.0, 1.0]
    action[5]: Torque applied on the front foot rotor (name: ffoot, joint: hinge, unit: torque (N m)), control range [-1.0, 1.0]

    Observation Space
    -----------------
    Box(-inf, inf, (17,))
    observation[0]: z-coordinate of the front tip (name: rootz, joint: slide, unit: position (m))
    observation[1]: angle of the front tip (name: rooty, joint: hinge, unit: angle (rad))
    observation[2]: angle of the back thigh (name: bthigh, joint: hinge, unit: angle (rad))
    observation[3]: angle of the back shin (name: bshin, joint: hinge, unit: angle (rad))
    observation[4]: angle of the back foot (name: bfoot, joint: hinge, unit: angle (rad))
    observation[5]: angle of the front thigh (name: fthigh, joint: hinge, unit: angle (rad))
    observation[6]: angle of the front shin (name: fshin, joint: hinge, unit: angle (rad))
    observation[7]: angle of the front foot (name: ffoot, joint: hinge, unit: angle (rad))
    observation[8]: velocity of the x-coordinate of front tip (name: rootx, joint: slide, unit: velocity (m/s))
    observation[9]: velocity of the z-coordinate of front tip (name: rootz, joint: slide, unit: velocity (m/s))
    observation[10]: angular velocity of the front tip (name: rooty, joint: hinge, unit: angular velocity (rad/s))
    observation[11]: angular velocity of the back thigh (name: bthigh, joint: hinge, unit: angular velocity (rad/s))
    observation[12]: angular velocity of the back shin (name: bshin, joint: hinge, unit: angular velocity (rad/s))
    observation[13]: angular velocity of the back foot (name: bfoot, joint: hinge, unit: angular velocity (rad/s))
    observation[14]: angular velocity of the front thigh (name: fthigh, joint: hinge, unit: angular velocity (rad/s))
    observation[15]: angular velocity of the front shin (name: fshin, joint: hinge, unit: angular velocity (rad/s))
    observation[16]: angular velocity of the front foot (name: ffoot, joint: hinge, unit: angular velocity (rad/s))
    """

    def __init__(self):
        """
        Initializes environmental configs and robotic states.
        """
        self.timestep = 0.01
        self.frame_skip = 5
        self.dt = 0.05  # seconds per environment step = timestep * frame_skip
        self.gravity = [0.0, 0.0, -9.81]  # m/s^2, world frame
        # bodies: parent, position in the parent frame (m), mass (kg), geoms (sizes in m)
        self.bodies = {
            'torso': {'parent': 'world', 'pos': [0.0, 0.0, 0.7], 'mass': 6.250209, 'geoms': [{'type': 'capsule', 'size': [0.046, 0.5]}, {'type': 'capsule', 'size': [0.046, 0.15]}]},
            'bthigh': {'parent': 'torso', 'pos': [-0.5, 0.0, 0.0], 'mass': 1.543515, 'geoms': [{'type': 'capsule', 'size': [0.046, 0.145]}]},
            'bshin': {'parent': 'bthigh', 'pos': [0.16, 0.0, -0.25], 'mass': 1.587448, 'geoms': [{'type': 'capsule', 'size': [0.046, 0.15]}]},
            'bfoot': {'parent': 'bshin', 'pos': [-0.28, 0.0, -0.14], 'mass': 1.095397, 'geoms': [{'type': 'capsule', 'size': [0.046, 0.094]}]},
            'fthigh': {'parent': 'torso', 'pos': [0.5, 0.0, 0.0], 'mass': 1.438075, 'geoms': [{'type': 'capsule', 'size': [0.046, 0.133]}]},
            'fshin': {'parent': 'fthigh', 'pos': [-0.14, 0.0, -0.24], 'mass': 1.200837, 'geoms': [{'type': 'capsule', 'size': [0.046, 0.106]}]},
            'ffoot': {'parent': 'fshin', 'pos': [0.13, 0.0, -0.18], 'mass': 0.884519, 'geoms': [{'type': 'capsule', 'size': [0.046, 0.07]}]},
        }
        # joints: type, child body, range (rad or m; None = unlimited), damping, stiffness, armature
        self.joints = {
            'rootx': {'type': 'slide', 'body': 'torso', 'range': None, 'damping': 0.0, 'stiffness': 0.0, 'armature': 0.0},
            'rootz': {'type': 'slide', 'body': 'torso', 'range': None, 'damping': 0.0, 'stiffness': 0.0, 'armature': 0.0},
            'rooty': {'type': 'hinge', 'body': 'torso', 'range': None, 'damping': 0.0, 'stiffness': 0.0, 'armature': 0.0},
            'bthigh': {'type': 'hinge', 'body': 'bthigh', 'range': [-0.52, 1.05], 'damping': 6.0, 'stiffness': 240.0, 'armature': 0.1},
            'bshin': {'type': 'hinge', 'body': 'bshin', 'range': [-0.785, 0.785], 'damping': 4.5, 'stiffness': 180.0, 'armature': 0.1},
            'bfoot': {'type': 'hinge', 'body': 'bfoot', 'range': [-0.4, 0.785], 'damping': 3.0, 'stiffness': 120.0, 'armature': 0.1},
            'fthigh': {'type': 'hinge', 'body': 'fthigh', 'range': [-1.0, 0.7], 'damping': 4.5, 'stiffness': 180.0, 'armature': 0.1},
            'fshin': {'type': 'hinge', 'body': 'fshin', 'range': [-1.2, 0.87], 'damping': 3.0, 'stiffness': 120.0, 'armature': 0.1},
            'ffoot': {'type': 'hinge', 'body': 'ffoot', 'range': [-0.5, 0.5], 'damping': 1.5, 'stiffness': 60.0, 'armature': 0.1},
        }
        # actuators: force = gain * control (+ bias[0] + bias[1] * length + bias[2] * velocity if given),
        # applied through gear; control is clipped to ctrl_range and, when 'dynamics' is 'filter', replaced
        # by an activation that follows it with the given time constant
        self.actuators = {
            'bthigh': {'joint': 'bthigh', 'gear': 120.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
            'bshin': {'joint': 'bshin', 'gear': 90.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
            'bfoot': {'joint': 'bfoot', 'gear': 60.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
            'fthigh': {'joint': 'fthigh', 'gear': 120.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
            'fshin': {'joint': 'fshin', 'gear': 60.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
            'ffoot': {'joint': 'ffoot', 'gear': 30.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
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
