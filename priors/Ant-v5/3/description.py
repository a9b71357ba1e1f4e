import math
import numpy as np


class Ant:
    """
    Environment Description
    -----------------------
    This environment is based on the one introduced by Schulman, Moritz, Levine, Jordan, and Abbeel in ["High-Dimensional Continuous Control Using Generalized Advantage Estimation"](https://arxiv.org/abs/1506.02438).
    The ant is a 3D quadruped robot consisting of a torso (free rotational body) with four legs attached to it, where each leg has two body parts.
    The goal is to coordinate the four legs to move in the forward (right) direction by applying torque to the eight hinges connecting the two body parts of each leg and the torso (nine body parts and eight hinges).

    Note: Although the robot is called "Ant", it is actually 75cm tall and weighs 910.88g, with the torso being 327.25g and each leg being 145.91g.

    As by default, the observation leaves out the global horizontal position of the robot (the first 2 entries of qpos).

    Action Space
    ------------
    Box([-1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0], [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0], (8,))
    action[0]: Torque applied on the rotor between the torso and back right hip (name: hip_4, joint: hinge, unit: torque (N m)), control range [-1.0, 1.0]
    action[1]: Torque applied on the rotor between the back right two links (name: ankle_4, joint: hinge, unit: torque (N m)), control range [-1.0, 1.0]
    action[2]: Torque applied on the rotor between the torso and front left hip (name: hip_1, joint: hinge, unit: torque (N m)), control range [-1.0, 1.0]
    action[3]: Torque applied on the rotor between the front left two links (name: ankle_1, joint: hinge, unit: torque (N m)), control range [-1.0, 1.0]
    action[4]: Torque applied on the rotor between the torso and front right hip (name: hip_2, joint: hinge, unit: torque (N m)), control range [-1.0, 1.0]
    action[5]: Torque applied on the rotor between the front right two links (name: ankle_2, joint: hinge, unit: torque (N m)), control range [-1.0, 1.0]
    action[6]: Torque applied on the rotor between the torso and back left hip (name: hip_3, joint: hinge, unit: torque (N m)), control range [-1.0, 1.0]
    action[7]: Torque applied on the rotor between the back left two links (name: ankle_3, joint: hinge, unit: torque (N m)), control range [-1.0, 1.0]

    Observation Space
    -----------------
    Box(-inf, inf, (105,))
    observation[0]: z-coordinate of the torso (centre) (name: root, joint: free, unit: position (m))
    observation[1]: w-orientation of the torso (centre) (name: root, joint: free, unit: angle (rad))
    observation[2]: x-orientation of the torso (centre) (name: root, joint: free, unit: angle (rad))
    observation[3]: y-orientation of the torso (centre) (name: root, joint: free, unit: angle (rad))
    observation[4]: z-orientation of the torso (centre) (name: root, joint: free, unit: angle (rad))
    observation[5]: angle between torso and first link on front left (name: hip_1 (front_left_leg), joint: hinge, unit: angle (rad))
    observation[6]: angle between the two links on the front left (name: ankle_1 (front_left_leg), joint: hinge, unit: angle (rad))
    observation[7]: angle between torso and first link on front right (name: hip_2 (front_right_leg), joint: hinge, unit: angle (rad))
    observation[8]: angle between the two links on the front right (name: ankle_2 (front_right_leg), joint: hinge, unit: angle (rad))
    observation[9]: angle between torso and first link on back left (name: hip_3 (back_leg), joint: hinge, unit: angle (rad))
    observation[10]: angle between the two links on the back left (name: ankle_3 (back_leg), joint: hinge, unit: angle (rad))
    observation[11]: angle between torso and first link on back right (name: hip_4 (right_back_leg), joint: hinge, unit: angle (rad))
    observation[12]: angle between the two links on the back right (name: ankle_4 (right_back_leg), joint: hinge, unit: angle (rad))
    observation[13]: x-coordinate velocity of the torso (name: root, joint: free, unit: velocity (m/s))
    observation[14]: y-coordinate velocity of the torso (name: root, joint: free, unit: velocity (m/s))
    observation[15]: z-coordinate velocity of the torso (name: root, joint: free, unit: velocity (m/s))
    observation[16]: x-coordinate angular velocity of the torso (name: root, joint: free, unit: angular velocity (rad/s))
    observation[17]: y-coordinate angular velocity of the torso (name: root, joint: free, unit: angular velocity (rad/s))
    observation[18]: z-coordinate angular velocity of the torso (name: root, joint: free, unit: angular velocity (rad/s))
    observation[19]: angular velocity of angle between torso and front left link (name: hip_1 (front_left_leg), joint: hinge, unit: angle (rad))
    observation[20]: angular velocity of the angle between front left links (name: ankle_1 (front_left_leg), joint: hinge, unit: angle (rad))
    observation[21]: angular velocity of angle between torso and front right link (name: hip_2 (front_right_leg), joint: hinge, unit: angle (rad))
    observation[22]: angular velocity of the angle between front right links (name: ankle_2 (front_right_leg), joint: hinge, unit: angle (rad))
    observation[23]: angular velocity of angle between torso and back left link (name: hip_3 (back_leg), joint: hinge, unit: angle (rad))
    observation[24]: angular velocity of the angle between back left links (name: ankle_3 (back_leg), joint: hinge, unit: angle (rad))
    observation[25]: angular velocity of angle between torso and back right link (name: hip_4 (right_back_leg), joint: hinge, unit: angle (rad))
    observation[26]: angular velocity of the angle between back right links (name: ankle_4 (right_back_leg), joint: hinge, unit: angle (rad))
    observation[27]: com-based external (contact) force of body 'torso': torque x (cfrc_ext)
    observation[28]: com-based external (contact) force of body 'torso': torque y (cfrc_ext)
    observation[29]: com-based external (contact) force of body 'torso': torque z (cfrc_ext)
    observation[30]: com-based external (contact) force of body 'torso': force x (cfrc_ext)
    observation[31]: com-based external (contact) force of body 'torso': force y (cfrc_ext)
    observation[32]: com-based external (contact) force of body 'torso': force z (cfrc_ext)
    observation[33]: com-based external (contact) force of body 'front_left_leg': torque x (cfrc_ext)
    observation[34]: com-based external (contact) force of body 'front_left_leg': torque y (cfrc_ext)
    observation[35]: com-based external (contact) force of body 'front_left_leg': torque z (cfrc_ext)
    observation[36]: com-based external (contact) force of body 'front_left_leg': force x (cfrc_ext)
    observation[37]: com-based external (contact) force of body 'front_left_leg': force y (cfrc_ext)
    observation[38]: com-based external (contact) force of body 'front_left_leg': force z (cfrc_ext)
    observation[39]: com-based external (contact) force of body 'aux_1': torque x (cfrc_ext)
    observation[40]: com-based external (contact) force of body 'aux_1': torque y (cfrc_ext)
    observation[41]: com-based external (contact) force of body 'aux_1': torque z (cfrc_ext)
    observation[42]: com-based external (contact) force of body 'aux_1': force x (cfrc_ext)
    observation[43]: com-based external (contact) force of body 'aux_1': force y (cfrc_ext)
    observation[44]: com-based external (contact) force of body 'aux_1': force z (cfrc_ext)
    observation[45]: com-based external (contact) force of body 'body_4(ankle_1)': torque x (cfrc_ext)
    observation[46]: com-based external (contact) force of body 'body_4(ankle_1)': torque y (cfrc_ext)
    observation[47]: com-based external (contact) force of body 'body_4(ankle_1)': torque z (cfrc_ext)
    observation[48]: com-based external (contact) force of body 'body_4(ankle_1)': force x (cfrc_ext)
    observation[49]: com-based external (contact) force of body 'body_4(ankle_1)': force y (cfrc_ext)
    observation[50]: com-based external (contact) force of body 'body_4(ankle_1)': force z (cfrc_ext)
    observation[51]: com-based external (contact) force of body 'front_right_leg': torque x (cfrc_ext)
    observation[52]: com-based external (contact) force of body 'front_right_leg': torque y (cfrc_ext)
    observation[53]: com-based external (contact) force of body 'front_right_leg': torque z (cfrc_ext)
    observation[54]: com-based external (contact) force of body 'front_right_leg': force x (cfrc_ext)
    observation[55]: com-based external (contact) force of body 'front_right_leg': force y (cfrc_ext)
    observation[56]: com-based external (contact) force of body 'front_right_leg': force z (cfrc_ext)
    observation[57]: com-based external (contact) force of body 'aux_2': torque x (cfrc_ext)
    observation[58]: com-based external (contact) force of body 'aux_2': torque y (cfrc_ext)
    observation[59]: com-based external (contact) force of body 'aux_2': torque z (cfrc_ext)
    observation[60]: com-based external (contact) force of body 'aux_2': force x (cfrc_ext)
    observation[61]: com-based external (contact) force of body 'aux_2': force y (cfrc_ext)
    observation[62]: com-based external (contact) force of body 'aux_2': force z (cfrc_ext)
    observation[63]: com-based external (contact) force of body 'body_7(ankle_2)': torque x (cfrc_ext)
    observation[64]: com-based external (contact) force of body 'body_7(ankle_2)': torque y (cfrc_ext)
    observation[65]: com-based external (contact) force of body 'body_7(ankle_2)': torque z (cfrc_ext)
    observation[66]: com-based external (contact) force of body 'body_7(ankle_2)': force x (cfrc_ext)
    observation[67]: com-based external (contact) force of body 'body_7(ankle_2)': force y (cfrc_ext)
    observation[68]: com-based external (contact) force of body 'body_7(ankle_2)': force z (cfrc_ext)
    observation[69]: com-based external (contact) force of body 'back_leg': torque x (cfrc_ext)
    observation[70]: com-based external (contact) force of body 'back_leg': torque y (cfrc_ext)
    observation[71]: com-based external (contact) force of body 'back_leg': torque z (cfrc_ext)
    observation[72]: com-based external (contact) force of body 'back_leg': force x (cfrc_ext)
    observation[73]: com-based external (contact) force of body 'back_leg': force y (cfrc_ext)
    observation[74]: com-based external (contact) force of body 'back_leg': force z (cfrc_ext)
    observation[75]: com-based external (contact) force of body 'aux_3': torque x (cfrc_ext)
    observation[76]: com-based external (contact) force of body 'aux_3': torque y (cfrc_ext)
    observation[77]: com-based external (contact) force of body 'aux_3': torque z (cfrc_ext)
    observation[78]: com-based external (contact) force of body 'aux_3': force x (cfrc_ext)
    observation[79]: com-based external (contact) force of body 'aux_3': force y (cfrc_ext)
    observation[80]: com-based external (contact) force of body 'aux_3': force z (cfrc_ext)
    observation[81]: com-based external (contact) force of body 'body_10(ankle_3)': torque x (cfrc_ext)
    observation[82]: com-based external (contact) force of body 'body_10(ankle_3)': torque y (cfrc_ext)
    observation[83]: com-based external (contact) force of body 'body_10(ankle_3)': torque z (cfrc_ext)
    observation[84]: com-based external (contact) force of body 'body_10(ankle_3)': force x (cfrc_ext)
    observation[85]: com-based external (contact) force of body 'body_10(ankle_3)': force y (cfrc_ext)
    observation[86]: com-based external (contact) force of body 'body_10(ankle_3)': force z (cfrc_ext)
    observation[87]: com-based external (contact) force of body 'right_back_leg': torque x (cfrc_ext)
    observation[88]: com-based external (contact) force of body 'right_back_leg': torque y (cfrc_ext)
    observation[89]: com-based external (contact) force of body 'right_back_leg': torque z (cfrc_ext)
    observation[90]: com-based external (contact) force of body 'right_back_leg': force x (cfrc_ext)
    observation[91]: com-based external (contact) force of body 'right_back_leg': force y (cfrc_ext)
    observation[92]: com-based external (contact) force of body 'right_back_leg': force z (cfrc_ext)
    observation[93]: com-based external (contact) force of body 'aux_4': torque x (cfrc_ext)
    observation[94]: com-based external (contact) force of body 'aux_4': torque y (cfrc_ext)
    observation[95]: com-based external (contact) force of body 'aux_4': torque z (cfrc_ext)
    observation[96]: com-based external (contact) force of body 'aux_4': force x (cfrc_ext)
    observation[97]: com-based external (contact) force of body 'aux_4': force y (cfrc_ext)
    observation[98]: com-based external (contact) force of body 'aux_4': force z (cfrc_ext)
    observation[99]: com-based external (contact) force of body 'body_13(ankle_4)': torque x (cfrc_ext)
    observation[100]: com-based external (contact) force of body 'body_13(ankle_4)': torque y (cfrc_ext)
    observation[101]: com-based external (contact) force of body 'body_13(ankle_4)': torque z (cfrc_ext)
    observation[102]: com-based external (contact) force of body 'body_13(ankle_4)': force x (cfrc_ext)
    observation[103]: com-based external (contact) force of body 'body_13(ankle_4)': force y (cfrc_ext)
    observation[104]: com-based external (contact) force of body 'body_13(ankle_4)': force z (cfrc_ext)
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
            'torso': {'parent': 'world', 'pos': [0.0, 0.0, 0.75], 'mass': 0.327249, 'geoms': [{'type': 'sphere', 'size': [0.25]}]},
            'front_left_leg': {'parent': 'torso', 'pos': [0.0, 0.0, 0.0], 'mass': 0.039158, 'geoms': [{'type': 'capsule', 'size': [0.08, 0.141421]}]},
            'aux_1': {'parent': 'front_left_leg', 'pos': [0.2, 0.2, 0.0], 'mass': 0.039158, 'geoms': [{'type': 'capsule', 'size': [0.08, 0.141421]}]},
            'body_4(ankle_1)': {'parent': 'aux_1', 'pos': [0.2, 0.2, 0.0], 'mass': 0.067592, 'geoms': [{'type': 'capsule', 'size': [0.08, 0.282843]}]},
            'front_right_leg': {'parent': 'torso', 'pos': [0.0, 0.0, 0.0], 'mass': 0.039158, 'geoms': [{'type': 'capsule', 'size': [0.08, 0.141421]}]},
            'aux_2': {'parent': 'front_right_leg', 'pos': [-0.2, 0.2, 0.0], 'mass': 0.039158, 'geoms': [{'type': 'capsule', 'size': [0.08, 0.141421]}]},
            'body_7(ankle_2)': {'parent': 'aux_2', 'pos': [-0.2, 0.2, 0.0], 'mass': 0.067592, 'geoms': [{'type': 'capsule', 'size': [0.08, 0.282843]}]},
            'back_leg': {'parent': 'torso', 'pos': [0.0, 0.0, 0.0], 'mass': 0.039158, 'geoms': [{'type': 'capsule', 'size': [0.08, 0.141421]}]},
            'aux_3': {'parent': 'back_leg', 'pos': [-0.2, -0.2, 0.0], 'mass': 0.039158, 'geoms': [{'type': 'capsule', 'size': [0.08, 0.141421]}]},
            'body_10(ankle_3)': {'parent': 'aux_3', 'pos': [-0.2, -0.2, 0.0], 'mass': 0.067592, 'geoms': [{'type': 'capsule', 'size': [0.08, 0.282843]}]},
            'right_back_leg': {'parent': 'torso', 'pos': [0.0, 0.0, 0.0], 'mass': 0.039158, 'geoms': [{'type': 'capsule', 'size': [0.08, 0.141421]}]},
            'aux_4': {'parent': 'right_back_leg', 'pos': [0.2, -0.2, 0.0], 'mass': 0.039158, 'geoms': [{'type': 'capsule', 'size': [0.08, 0.141421]}]},
            'body_13(ankle_4)': {'parent': 'aux_4', 'pos': [0.2, -0.2, 0.0], 'mass': 0.067592, 'geoms': [{'type': 'capsule', 'size': [0.08, 0.282843]}]},
        }
        # joints: type, child body, range (rad or m; None = unlimited), damping, stiffness, armature
        self.joints = {
            'root': {'type': 'free', 'body': 'torso', 'range': None, 'damping': 0.0, 'stiffness': 0.0, 'armature': 0.0},
            'hip_1': {'type': 'hinge', 'body': 'aux_1', 'range': [-0.523599, 0.523599], 'damping': 1.0, 'stiffness': 0.0, 'armature': 1.0},
            'ankle_1': {'type': 'hinge', 'body': 'body_4(ankle_1)', 'range': [0.523599, 1.22173], 'damping': 1.0, 'stiffness': 0.0, 'armature': 1.0},
            'hip_2': {'type': 'hinge', 'body': 'aux_2', 'range': [-0.523599, 0.523599], 'damping': 1.0, 'stiffness': 0.0, 'armature': 1.0},
            'ankle_2': {'type': 'hinge', 'body': 'body_7(ankle_2)', 'range': [-1.22173, -0.523599], 'damping': 1.0, 'stiffness': 0.0, 'armature': 1.0},
            'hip_3': {'type': 'hinge', 'body': 'aux_3', 'range': [-0.523599, 0.523599], 'damping': 1.0, 'stiffness': 0.0, 'armature': 1.0},
            'ankle_3': {'type': 'hinge', 'body': 'body_10(ankle_3)', 'range': [-1.22173, -0.523599], 'damping': 1.0, 'stiffness': 0.0, 'armature': 1.0},
            'hip_4': {'type': 'hinge', 'body': 'aux_4', 'range': [-0.523599, 0.523599], 'damping': 1.0, 'stiffness': 0.0, 'armature': 1.0},
            'ankle_4': {'type': 'hinge', 'body': 'body_13(ankle_4)', 'range': [0.523599, 1.22173], 'damping': 1.0, 'stiffness': 0.0, 'armature': 1.0},
        }
        # actuators: force = gain * control (+ bias[0] + bias[1] * length + bias[2] * velocity if given),
        # applied through gear; control is clipped to ctrl_range and, when 'dynamics' is 'filter', replaced
        # by an activation that follows it with the given time constant
        self.actuators = {
            'actuator_0': {'joint': 'hip_4', 'gear': 150.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
            'actuator_1': {'joint': 'ankle_4', 'gear': 150.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
            'actuator_2': {'joint': 'hip_1', 'gear': 150.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
            'actuator_3': {'joint': 'ankle_1', 'gear': 150.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
            'actuator_4': {'joint': 'hip_2', 'gear': 150.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
            'actuator_5': {'joint': 'ankle_2', 'gear': 150.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
            'actuator_6': {'joint': 'hip_3', 'gear': 150.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
            'actuator_7': {'joint': 'ankle_3', 'gear': 150.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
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
