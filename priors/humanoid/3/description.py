import math
import numpy as np


class HumanoidDomain:
    """
    Environment Description
    -----------------------
    The DeepMind Control Suite humanoid domain: a 21-joint 3D humanoid (abdomen, hips, knees, ankles, shoulders, elbows) with a free-floating torso, driven by torque motors. Tasks (stand, walk, run) share these dynamics and differ only in the reward: keep the head high and the torso upright, and move the centre of mass horizontally at a target speed.

    One agent step applies the action for 2 control steps (action repeat), each of 5 physics steps, so one step of do_simulation covers 0.05 s. The observation is the dm_control observation dictionary flattened in key order (each entry in C order); the key of each dimension is given in brackets.

    Action Space
    ------------
    Box([-1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0], [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0], (21,))
    action[0]: control of actuator 'abdomen_y' driving abdomen_y (gain 1.0, gear 40.0), control range [-1.0, 1.0]
    action[1]: control of actuator 'abdomen_z' driving abdomen_z (gain 1.0, gear 40.0), control range [-1.0, 1.0]
    action[2]: control of actuator 'abdomen_x' driving abdomen_x (gain 1.0, gear 40.0), control range [-1.0, 1.0]
    action[3]: control of actuator 'right_hip_x' driving right_hip_x (gain 1.0, gear 40.0), control range [-1.0, 1.0]
    action[4]: control of actuator 'right_hip_z' driving right_hip_z (gain 1.0, gear 40.0), control range [-1.0, 1.0]
    action[5]: control of actuator 'right_hip_y' driving right_hip_y (gain 1.0, gear 120.0), control range [-1.0, 1.0]
    action[6]: control of actuator 'right_knee' driving right_knee (gain 1.0, gear 80.0), control range [-1.0, 1.0]
    action[7]: control of actuator 'right_ankle_x' driving right_ankle_x (gain 1.0, gear 20.0), control range [-1.0, 1.0]
    action[8]: control of actuator 'right_ankle_y' driving right_ankle_y (gain 1.0, gear 20.0), control range [-1.0, 1.0]
    action[9]: control of actuator 'left_hip_x' driving left_hip_x (gain 1.0, gear 40.0), control range [-1.0, 1.0]
    action[10]: control of actuator 'left_hip_z' driving left_hip_z (gain 1.0, gear 40.0), control range [-1.0, 1.0]
    action[11]: control of actuator 'left_hip_y' driving left_hip_y (gain 1.0, gear 120.0), control range [-1.0, 1.0]
    action[12]: control of actuator 'left_knee' driving left_knee (gain 1.0, gear 80.0), control range [-1.0, 1.0]
    action[13]: control of actuator 'left_ankle_x' driving left_ankle_x (gain 1.0, gear 20.0), control range [-1.0, 1.0]
    action[14]: control of actuator 'left_ankle_y' driving left_ankle_y (gain 1.0, gear 20.0), control range [-1.0, 1.0]
    action[15]: control of actuator 'right_shoulder1' driving right_shoulder1 (gain 1.0, gear 20.0), control range [-1.0, 1.0]
    action[16]: control of actuator 'right_shoulder2' driving right_shoulder2 (gain 1.0, gear 20.0), control range [-1.0, 1.0]
    action[17]: control of actuator 'right_elbow' driving right_elbow (gain 1.0, gear 40.0), control range [-1.0, 1.0]
    action[18]: control of actuator 'left_shoulder1' driving left_shoulder1 (gain 1.0, gear 20.0), control range [-1.0, 1.0]
    action[19]: control of actuator 'left_shoulder2' driving left_shoulder2 (gain 1.0, gear 20.0), control range [-1.0, 1.0]
    action[20]: control of actuator 'left_elbow' driving left_elbow (gain 1.0, gear 40.0), control range [-1.0, 1.0]

    Observation Space
    -----------------
    Box(-inf, inf, (67,))
    observation[0]: angle of hinge joint 'abdomen_z' (rad) [joint_angles]
    observation[1]: angle of hinge joint 'abdomen_y' (rad) [joint_angles]
    observation[2]: angle of hinge joint 'abdomen_x' (rad) [joint_angles]
    observation[3]: angle of hinge joint 'right_hip_x' (rad) [joint_angles]
    observation[4]: angle of hinge joint 'right_hip_z' (rad) [joint_angles]
    observation[5]: angle of hinge joint 'right_hip_y' (rad) [joint_angles]
    observation[6]: angle of hinge joint 'right_knee' (rad) [joint_angles]
    observation[7]: angle of hinge joint 'right_ankle_y' (rad) [joint_angles]
    observation[8]: angle of hinge joint 'right_ankle_x' (rad) [joint_angles]
    observation[9]: angle of hinge joint 'left_hip_x' (rad) [joint_angles]
    observation[10]: angle of hinge joint 'left_hip_z' (rad) [joint_angles]
    observation[11]: angle of hinge joint 'left_hip_y' (rad) [joint_angles]
    observation[12]: angle of hinge joint 'left_knee' (rad) [joint_angles]
    observation[13]: angle of hinge joint 'left_ankle_y' (rad) [joint_angles]
    observation[14]: angle of hinge joint 'left_ankle_x' (rad) [joint_angles]
    observation[15]: angle of hinge joint 'right_shoulder1' (rad) [joint_angles]
    observation[16]: angle of hinge joint 'right_shoulder2' (rad) [joint_angles]
    observation[17]: angle of hinge joint 'right_elbow' (rad) [joint_angles]
    observation[18]: angle of hinge joint 'left_shoulder1' (rad) [joint_angles]
    observation[19]: angle of hinge joint 'left_shoulder2' (rad) [joint_angles]
    observation[20]: angle of hinge joint 'left_elbow' (rad) [joint_angles]
    observation[21]: height (world z) of body 'head' (m) [head_height]
    observation[22]: position of body 'left_hand' relative to the torso, torso frame x (m) [extremities]
    observation[23]: position of body 'left_hand' relative to the torso, torso frame y (m) [extremities]
    observation[24]: position of body 'left_hand' relative to the torso, torso frame z (m) [extremities]
    observation[25]: position of body 'left_foot' relative to the torso, torso frame x (m) [extremities]
    observation[26]: position of body 'left_foot' relative to the torso, torso frame y (m) [extremities]
    observation[27]: position of body 'left_foot' relative to the torso, torso frame z (m) [extremities]
    observation[28]: position of body 'right_hand' relative to the torso, torso frame x (m) [extremities]
    observation[29]: position of body 'right_hand' relative to the torso, torso frame y (m) [extremities]
    observation[30]: position of body 'right_hand' relative to the torso, torso frame z (m) [extremities]
    observation[31]: position of body 'right_foot' relative to the torso, torso frame x (m) [extremities]
    observation[32]: position of body 'right_foot' relative to the torso, torso frame y (m) [extremities]
    observation[33]: position of body 'right_foot' relative to the torso, torso frame z (m) [extremities]
    observation[34]: world-z axis component zx of the frame of body 'torso' [torso_vertical]
    observation[35]: world-z axis component zy of the frame of body 'torso' [torso_vertical]
    observation[36]: world-z axis component zz of the frame of body 'torso' [torso_vertical]
    observation[37]: centre-of-mass linear velocity (sensor 'torso_subtreelinvel'), world x (m/s) [com_velocity]
    observation[38]: centre-of-mass linear velocity (sensor 'torso_subtreelinvel'), world y (m/s) [com_velocity]
    observation[39]: centre-of-mass linear velocity (sensor 'torso_subtreelinvel'), world z (m/s) [com_velocity]
    observation[40]: velocity of free joint 'root': linear velocity x [velocity]
    observation[41]: velocity of free joint 'root': linear velocity y [velocity]
    observation[42]: velocity of free joint 'root': linear velocity z [velocity]
    observation[43]: velocity of free joint 'root': angular velocity (local frame) x [velocity]
    observation[44]: velocity of free joint 'root': angular velocity (local frame) y [velocity]
    observation[45]: velocity of free joint 'root': angular velocity (local frame) z [velocity]
    observation[46]: velocity of joint 'abdomen_z' [velocity]
    observation[47]: velocity of joint 'abdomen_y' [velocity]
    observation[48]: velocity of joint 'abdomen_x' [velocity]
    observation[49]: velocity of joint 'right_hip_x' [velocity]
    observation[50]: velocity of joint 'right_hip_z' [velocity]
    observation[51]: velocity of joint 'right_hip_y' [velocity]
    observation[52]: velocity of joint 'right_knee' [velocity]
    observation[53]: velocity of joint 'right_ankle_y' [velocity]
    observation[54]: velocity of joint 'right_ankle_x' [velocity]
    observation[55]: velocity of joint 'left_hip_x' [velocity]
    observation[56]: velocity of joint 'left_hip_z' [velocity]
    observation[57]: velocity of joint 'left_hip_y' [velocity]
    observation[58]: velocity of joint 'left_knee' [velocity]
    observation[59]: velocity of joint 'left_ankle_y' [velocity]
    observation[60]: velocity of joint 'left_ankle_x' [velocity]
    observation[61]: velocity of joint 'right_shoulder1' [velocity]
    observation[62]: velocity of joint 'right_shoulder2' [velocity]
    observation[63]: velocity of joint 'right_elbow' [velocity]
    observation[64]: velocity of joint 'left_shoulder1' [velocity]
    observation[65]: velocity of joint 'left_shoulder2' [velocity]
    observation[66]: velocity of joint 'left_elbow' [velocity]
    """

    def __init__(self):
        """
        Initializes environmental configs and robotic states.
        """
        self.timestep = 0.005  # physics step (s)
        self.frame_skip = 5  # physics steps per control step
        self.action_repeat = 2  # control steps per agent step
        self.dt = 0.05  # seconds per agent step
        self.gravity = [0.0, 0.0, -9.81]  # m/s^2, world frame
        # bodies: parent, position in the parent frame (m), mass (kg), geoms (sizes in m)
        self.bodies = {
            'torso': {'parent': 'world', 'pos': [0.0, 0.0, 1.5], 'mass': 5.853834, 'geoms': [{'type': 'capsule', 'size': [0.07, 0.07]}, {'type': 'capsule', 'size': [0.06, 0.06]}]},
            'head': {'parent': 'torso', 'pos': [0.0, 0.0, 0.19], 'mass': 3.053628, 'geoms': [{'type': 'sphere', 'size': [0.09]}]},
            'lower_waist': {'parent': 'torso', 'pos': [-0.01, 0.0, -0.26], 'mass': 2.261947, 'geoms': [{'type': 'capsule', 'size': [0.06, 0.06]}]},
            'pelvis': {'parent': 'lower_waist', 'pos': [0.0, 0.0, -0.165], 'mass': 6.616194, 'geoms': [{'type': 'capsule', 'size': [0.09, 0.07]}]},
            'right_thigh': {'parent': 'pelvis', 'pos': [0.0, -0.1, -0.04], 'mass': 4.751751, 'geoms': [{'type': 'capsule', 'size': [0.06, 0.170074]}]},
            'right_shin': {'parent': 'right_thigh', 'pos': [0.0, 0.01, -0.403], 'mass': 2.755696, 'geoms': [{'type': 'capsule', 'size': [0.049, 0.15]}]},
            'right_foot': {'parent': 'right_shin', 'pos': [0.0, 0.0, -0.39], 'mass': 1.131141, 'geoms': [{'type': 'capsule', 'size': [0.027, 0.105475]}, {'type': 'capsule', 'size': [0.027, 0.105475]}]},
            'left_thigh': {'parent': 'pelvis', 'pos': [0.0, 0.1, -0.04], 'mass': 4.751751, 'geoms': [{'type': 'capsule', 'size': [0.06, 0.170074]}]},
            'left_shin': {'parent': 'left_thigh', 'pos': [0.0, -0.01, -0.403], 'mass': 2.755696, 'geoms': [{'type': 'capsule', 'size': [0.049, 0.15]}]},
            'left_foot': {'parent': 'left_shin', 'pos': [0.0, 0.0, -0.39], 'mass': 1.131141, 'geoms': [{'type': 'capsule', 'size': [0.027, 0.105475]}, {'type': 'capsule', 'size': [0.027, 0.105475]}]},
            'right_upper_arm': {'parent': 'torso', 'pos': [0.0, -0.17, 0.06], 'mass': 1.66108, 'geoms': [{'type': 'capsule', 'size': [0.04, 0.138564]}]},
            'right_lower_arm': {'parent': 'right_upper_arm', 'pos': [0.18, -0.18, -0.18], 'mass': 0.961458, 'geoms': [{'type': 'capsule', 'size': [0.031, 0.138564]}]},
            'right_hand': {'parent': 'right_lower_arm', 'pos': [0.18, 0.18, 0.18], 'mass': 0.268083, 'geoms': [{'type': 'sphere', 'size': [0.04]}]},
            'left_upper_arm': {'parent': 'torso', 'pos': [0.0, 0.17, 0.06], 'mass': 1.66108, 'geoms': [{'type': 'capsule', 'size': [0.04, 0.138564]}]},
            'left_lower_arm': {'parent': 'left_upper_arm', 'pos': [0.18, 0.18, -0.18], 'mass': 0.961458, 'geoms': [{'type': 'capsule', 'size': [0.031, 0.138564]}]},
            'left_hand': {'parent': 'left_lower_arm', 'pos': [0.18, -0.18, 0.18], 'mass': 0.268083, 'geoms': [{'type': 'sphere', 'size': [0.04]}]},
        }
        # joints: type, child body, range (rad or m; None = unlimited), damping, stiffness, armature
        self.joints = {
            'root': {'type': 'free', 'body': 'torso', 'range': None, 'damping': 0.0, 'stiffness': 0.0, 'armature': 0.0},
            'abdomen_z': {'type': 'hinge', 'body': 'lower_waist', 'range': [-0.785398, 0.785398], 'damping': 5.0, 'stiffness': 20.0, 'armature': 0.01},
            'abdomen_y': {'type': 'hinge', 'body': 'lower_waist', 'range': [-1.308997, 0.523599], 'damping': 5.0, 'stiffness': 10.0, 'armature': 0.01},
            'abdomen_x': {'type': 'hinge', 'body': 'pelvis', 'range': [-0.610865, 0.610865], 'damping': 5.0, 'stiffness': 10.0, 'armature': 0.01},
            'right_hip_x': {'type': 'hinge', 'body': 'right_thigh', 'range': [-0.436332, 0.087266], 'damping': 5.0, 'stiffness': 10.0, 'armature': 0.01},
            'right_hip_z': {'type': 'hinge', 'body': 'right_thigh', 'range': [-1.047198, 0.610865], 'damping': 5.0, 'stiffness': 10.0, 'armature': 0.01},
            'right_hip_y': {'type': 'hinge', 'body': 'right_thigh', 'range': [-1.919862, 0.349066], 'damping': 5.0, 'stiffness': 20.0, 'armature': 0.01},
            'right_knee': {'type': 'hinge', 'body': 'right_shin', 'range': [-2.792527, 0.034907], 'damping': 0.2, 'stiffness': 1.0, 'armature': 0.01},
            'right_ankle_y': {'type': 'hinge', 'body': 'right_foot', 'range': [-0.872665, 0.872665], 'damping': 0.2, 'stiffness': 6.0, 'armature': 0.01},
            'right_ankle_x': {'type': 'hinge', 'body': 'right_foot', 'range': [-0.872665, 0.872665], 'damping': 0.2, 'stiffness': 3.0, 'armature': 0.01},
            'left_hip_x': {'type': 'hinge', 'body': 'left_thigh', 'range': [-0.436332, 0.087266], 'damping': 5.0, 'stiffness': 10.0, 'armature': 0.01},
            'left_hip_z': {'type': 'hinge', 'body': 'left_thigh', 'range': [-1.047198, 0.610865], 'damping': 5.0, 'stiffness': 10.0, 'armature': 0.01},
            'left_hip_y': {'type': 'hinge', 'body': 'left_thigh', 'range': [-2.094395, 0.349066], 'damping': 5.0, 'stiffness': 20.0, 'armature': 0.01},
            'left_knee': {'type': 'hinge', 'body': 'left_shin', 'range': [-2.792527, 0.034907], 'damping': 0.2, 'stiffness': 1.0, 'armature': 0.01},
            'left_ankle_y': {'type': 'hinge', 'body': 'left_foot', 'range': [-0.872665, 0.872665], 'damping': 0.2, 'stiffness': 6.0, 'armature': 0.01},
            'left_ankle_x': {'type': 'hinge', 'body': 'left_foot', 'range': [-0.872665, 0.872665], 'damping': 0.2, 'stiffness': 3.0, 'armature': 0.01},
            'right_shoulder1': {'type': 'hinge', 'body': 'right_upper_arm', 'range': [-1.48353, 1.047198], 'damping': 0.2, 'stiffness': 1.0, 'armature': 0.01},
            'right_shoulder2': {'type': 'hinge', 'body': 'right_upper_arm', 'range': [-1.48353, 1.047198], 'damping': 0.2, 'stiffness': 1.0, 'armature': 0.01},
            'right_elbow': {'type': 'hinge', 'body': 'right_lower_arm', 'range': [-1.570796, 0.872665], 'damping': 0.2, 'stiffness': 0.0, 'armature': 0.01},
            'left_shoulder1': {'type': 'hinge', 'body': 'left_upper_arm', 'range': [-1.047198, 1.48353], 'damping': 0.2, 'stiffness': 1.0, 'armature': 0.01},
            'left_shoulder2': {'type': 'hinge', 'body': 'left_upper_arm', 'range': [-1.047198, 1.48353], 'damping': 0.2, 'stiffness': 1.0, 'armature': 0.01},
            'left_elbow': {'type': 'hinge', 'body': 'left_lower_arm', 'range': [-1.570796, 0.872665], 'damping': 0.2, 'stiffness': 0.0, 'armature': 0.01},
        }
        # actuators: force = gain * control (+ bias[0] + bias[1] * length + bias[2] * velocity if given),
        # applied through gear; control is clipped to ctrl_range and, when 'dynamics' is 'filter', replaced
        # by an activation that follows it with the given time constant
        self.actuators = {
            'abdomen_y': {'joint': 'abdomen_y', 'gear': 40.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
            'abdomen_z': {'joint': 'abdomen_z', 'gear': 40.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
            'abdomen_x': {'joint': 'abdomen_x', 'gear': 40.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
            'right_hip_x': {'joint': 'right_hip_x', 'gear': 40.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
            'right_hip_z': {'joint': 'right_hip_z', 'gear': 40.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
            'right_hip_y': {'joint': 'right_hip_y', 'gear': 120.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
            'right_knee': {'joint': 'right_knee', 'gear': 80.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
            'right_ankle_x': {'joint': 'right_ankle_x', 'gear': 20.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
            'right_ankle_y': {'joint': 'right_ankle_y', 'gear': 20.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
            'left_hip_x': {'joint': 'left_hip_x', 'gear': 40.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
            'left_hip_z': {'joint': 'left_hip_z', 'gear': 40.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
            'left_hip_y': {'joint': 'left_hip_y', 'gear': 120.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
            'left_knee': {'joint': 'left_knee', 'gear': 80.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
            'left_ankle_x': {'joint': 'left_ankle_x', 'gear': 20.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
            'left_ankle_y': {'joint': 'left_ankle_y', 'gear': 20.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
            'right_shoulder1': {'joint': 'right_shoulder1', 'gear': 20.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
            'right_shoulder2': {'joint': 'right_shoulder2', 'gear': 20.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
            'right_elbow': {'joint': 'right_elbow', 'gear': 40.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
            'left_shoulder1': {'joint': 'left_shoulder1', 'gear': 20.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
            'left_shoulder2': {'joint': 'left_shoulder2', 'gear': 20.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
            'left_elbow': {'joint': 'left_elbow', 'gear': 40.0, 'ctrl_range': [-1.0, 1.0], 'gain': 1.0},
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
