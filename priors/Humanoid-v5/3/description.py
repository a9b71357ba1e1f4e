import math
import numpy as np


class Humanoid:
    """
    Environment Description
    -----------------------
    This environment is based on the environment introduced by Tassa, Erez and Todorov in ["Synthesis and stabilization of complex behaviors through online trajectory optimization"](https://ieeexplore.ieee.org/document/6386025).
    The 3D bipedal robot is designed to simulate a human.
    It has a torso (abdomen) with a pair of legs and arms, and a pair of tendons connecting the hips to the knees.
    The legs each consist of three body parts (thigh, shin, foot), and the arms consist of two body parts (upper arm, forearm).
    The goal of the environment is to walk forward as fast as possible without falling over.

    As by default, the observation leaves out the global horizontal position of the robot (the first 2 entries of qpos).

    Action Space
    ------------
    Box([-0.4, -0.4, -0.4, -0.4, -0.4, -0.4, -0.4, -0.4, -0.4, -0.4, -0.4, -0.4, -0.4, -0.4, -0.4, -0.4, -0.4], [0.4, 0.4, 0.4, 0.4, 0.4, 0.4, 0.4, 0.4, 0.4, 0.4, 0.4, 0.4, 0.4, 0.4, 0.4, 0.4, 0.4], (17,))
    action[0]: Torque applied on the hinge in the y-coordinate of the abdomen (name: abdomen_y, joint: hinge, unit: torque (N m)), control range [-0.4, 0.4]
    action[1]: Torque applied on the hinge in the z-coordinate of the abdomen (name: abdomen_z, joint: hinge, unit: torque (N m)), control range [-0.4, 0.4]
    action[2]: Torque applied on the hinge in the x-coordinate of the abdomen (name: abdomen_x, joint: hinge, unit: torque (N m)), control range [-0.4, 0.4]
    action[3]: Torque applied on the rotor between torso/abdomen and the right hip (x-coordinate) (name: right_hip_x, joint: hinge, unit: torque (N m)), control range [-0.4, 0.4]
    action[4]: Torque applied on the rotor between torso/abdomen and the right hip (z-coordinate) (name: right_hip_z, joint: hinge, unit: torque (N m)), control range [-0.4, 0.4]
    action[5]: Torque applied on the rotor between torso/abdomen and the right hip (y-coordinate) (name: right_hip_y, joint: hinge, unit: torque (N m)), control range [-0.4, 0.4]
    action[6]: Torque applied on the rotor between the right hip/thigh and the right shin (name: right_knee, joint: hinge, unit: torque (N m)), control range [-0.4, 0.4]
    action[7]: Torque applied on the rotor between torso/abdomen and the left hip (x-coordinate) (name: left_hip_x, joint: hinge, unit: torque (N m)), control range [-0.4, 0.4]
    action[8]: Torque applied on the rotor between torso/abdomen and the left hip (z-coordinate) (name: left_hip_z, joint: hinge, unit: torque (N m)), control range [-0.4, 0.4]
    action[9]: Torque applied on the rotor between torso/abdomen and the left hip (y-coordinate) (name: left_hip_y, joint: hinge, unit: torque (N m)), control range [-0.4, 0.4]
    action[10]: Torque applied on the rotor between the left hip/thigh and the left shin (name: left_knee, joint: hinge, unit: torque (N m)), control range [-0.4, 0.4]
    action[11]: Torque applied on the rotor between the torso and right upper arm (coordinate -1) (name: right_shoulder1, joint: hinge, unit: torque (N m)), control range [-0.4, 0.4]
    action[12]: Torque applied on the rotor between the torso and right upper arm (coordinate -2) (name: right_shoulder2, joint: hinge, unit: torque (N m)), control range [-0.4, 0.4]
    action[13]: Torque applied on the rotor between the right upper arm and right lower arm (name: right_elbow, joint: hinge, unit: torque (N m)), control range [-0.4, 0.4]
    action[14]: Torque applied on the rotor between the torso and left upper arm (coordinate -1) (name: left_shoulder1, joint: hinge, unit: torque (N m)), control range [-0.4, 0.4]
    action[15]: Torque applied on the rotor between the torso and left upper arm (coordinate -2) (name: left_shoulder2, joint: hinge, unit: torque (N m)), control range [-0.4, 0.4]
    action[16]: Torque applied on the rotor between the left upper arm and left lower arm (name: left_elbow, joint: hinge, unit: torque (N m)), control range [-0.4, 0.4]

    Observation Space
    -----------------
    Box(-inf, inf, (348,))
    observation[0]: z-coordinate of the torso (centre) (name: root, joint: free, unit: position (m))
    observation[1]: w-orientation of the torso (centre) (name: root, joint: free, unit: angle (rad))
    observation[2]: x-orientation of the torso (centre) (name: root, joint: free, unit: angle (rad))
    observation[3]: y-orientation of the torso (centre) (name: root, joint: free, unit: angle (rad))
    observation[4]: z-orientation of the torso (centre) (name: root, joint: free, unit: angle (rad))
    observation[5]: z-angle of the abdomen (in lower_waist) (name: abdomen_z, joint: hinge, unit: angle (rad))
    observation[6]: y-angle of the abdomen (in lower_waist) (name: abdomen_y, joint: hinge, unit: angle (rad))
    observation[7]: x-angle of the abdomen (in pelvis) (name: abdomen_x, joint: hinge, unit: angle (rad))
    observation[8]: x-coordinate of angle between pelvis and right hip (in right_thigh) (name: right_hip_x, joint: hinge, unit: angle (rad))
    observation[9]: z-coordinate of angle between pelvis and right hip (in right_thigh) (name: right_hip_z, joint: hinge, unit: angle (rad))
    observation[10]: y-coordinate of angle between pelvis and right hip (in right_thigh) (name: right_hip_y, joint: hinge, unit: angle (rad))
    observation[11]: angle between right hip and the right shin (in right_knee) (name: right_knee, joint: hinge, unit: angle (rad))
    observation[12]: x-coordinate of angle between pelvis and left hip (in left_thigh) (name: left_hip_x, joint: hinge, unit: angle (rad))
    observation[13]: z-coordinate of angle between pelvis and left hip (in left_thigh) (name: left_hip_z, joint: hinge, unit: angle (rad))
    observation[14]: y-coordinate of angle between pelvis and left hip (in left_thigh) (name: left_hip_y, joint: hinge, unit: angle (rad))
    observation[15]: angle between left hip and the left shin (in left_knee) (name: left_knee, joint: hinge, unit: angle (rad))
    observation[16]: coordinate-1 (multi-axis) angle between torso and right arm (in right_upper_arm) (name: right_shoulder1, joint: hinge, unit: angle (rad))
    observation[17]: coordinate-2 (multi-axis) angle between torso and right arm (in right_upper_arm) (name: right_shoulder2, joint: hinge, unit: angle (rad))
    observation[18]: angle between right upper arm and right_lower_arm (name: right_elbow, joint: hinge, unit: angle (rad))
    observation[19]: coordinate-1 (multi-axis) angle between torso and left arm (in left_upper_arm) (name: left_shoulder1, joint: hinge, unit: angle (rad))
    observation[20]: coordinate-2 (multi-axis) angle between torso and left arm (in left_upper_arm) (name: left_shoulder2, joint: hinge, unit: angle (rad))
    observation[21]: angle between left upper arm and left_lower_arm (name: left_elbow, joint: hinge, unit: angle (rad))
    observation[22]: x-coordinate velocity of the torso (centre) (name: root, joint: free, unit: velocity (m/s))
    observation[23]: y-coordinate velocity of the torso (centre) (name: root, joint: free, unit: velocity (m/s))
    observation[24]: z-coordinate velocity of the torso (centre) (name: root, joint: free, unit: velocity (m/s))
    observation[25]: x-coordinate angular velocity of the torso (centre) (name: root, joint: free, unit: angular velocity (rad/s))
    observation[26]: y-coordinate angular velocity of the torso (centre) (name: root, joint: free, unit: angular velocity (rad/s))
    observation[27]: z-coordinate angular velocity of the torso (centre) (name: root, joint: free, unit: angular velocity (rad/s))
    observation[28]: z-coordinate of angular velocity of the abdomen (in lower_waist) (name: abdomen_z, joint: hinge, unit: angular velocity (rad/s))
    observation[29]: y-coordinate of angular velocity of the abdomen (in lower_waist) (name: abdomen_y, joint: hinge, unit: angular velocity (rad/s))
    observation[30]: x-coordinate of angular velocity of the abdomen (in pelvis) (name: abdomen_x, joint: hinge, unit: angular velocity (rad/s))
    observation[31]: x-coordinate of the angular velocity of the angle between pelvis and right hip (in right_thigh) (name: right_hip_x, joint: hinge, unit: angular velocity (rad/s))
    observation[32]: z-coordinate of the angular velocity of the angle between pelvis and right hip (in right_thigh) (name: right_hip_z, joint: hinge, unit: angular velocity (rad/s))
    observation[33]: y-coordinate of the angular velocity of the angle between pelvis and right hip (in right_thigh) (name: right_hip_y, joint: hinge, unit: angular velocity (rad/s))
    observation[34]: angular velocity of the angle between right hip and the right shin (in right_knee) (name: right_knee, joint: hinge, unit: angular velocity (rad/s))
    observation[35]: x-coordinate of the angular velocity of the angle between pelvis and left hip (in left_thigh) (name: left_hip_x, joint: hinge, unit: angular velocity (rad/s))
    observation[36]: z-coordinate of the angular velocity of the angle between pelvis and left hip (in left_thigh) (name: left_hip_z, joint: hinge, unit: angular velocity (rad/s))
    observation[37]: y-coordinate of the angular velocity of the angle between pelvis and left hip (in left_thigh) (name: left_hip_y, joint: hinge, unit: angular velocity (rad/s))
    observation[38]: angular velocity of the angle between left hip and the left shin (in left_knee) (name: left_knee, joint: hinge, unit: angular velocity (rad/s))
    observation[39]: coordinate-1 (multi-axis) of the angular velocity of the angle between torso and right arm (in right_upper_arm) (name: right_shoulder1, joint: hinge, unit: angular velocity (rad/s))
    observation[40]: coordinate-2 (multi-axis) of the angular velocity of the angle between torso and right arm (in right_upper_arm) (name: right_shoulder2, joint: hinge, unit: angular velocity (rad/s))
    observation[41]: angular velocity of the angle between right upper arm and right_lower_arm (name: right_elbow, joint: hinge, unit: angular velocity (rad/s))
    observation[42]: coordinate-1 (multi-axis) of the angular velocity of the angle between torso and left arm (in left_upper_arm) (name: left_shoulder1, joint: hinge, unit: angular velocity (rad/s))
    observation[43]: coordinate-2 (multi-axis) of the angular velocity of the angle between torso and left arm (in left_upper_arm) (name: left_shoulder2, joint: hinge, unit: angular velocity (rad/s))
    observation[44]: angular velocity of the angle between left upper arm and left_lower_arm (name: left_elbow, joint: hinge, unit: angular velocity (rad/s))
    observation[45]: com-based inertia of body 'torso': inertia xx (cinert)
    observation[46]: com-based inertia of body 'torso': inertia yy (cinert)
    observation[47]: com-based inertia of body 'torso': inertia zz (cinert)
    observation[48]: com-based inertia of body 'torso': inertia xy (cinert)
    observation[49]: com-based inertia of body 'torso': inertia xz (cinert)
    observation[50]: com-based inertia of body 'torso': inertia yz (cinert)
    observation[51]: com-based inertia of body 'torso': mass*com offset x (cinert)
    observation[52]: com-based inertia of body 'torso': mass*com offset y (cinert)
    observation[53]: com-based inertia of body 'torso': mass*com offset z (cinert)
    observation[54]: com-based inertia of body 'torso': mass (cinert)
    observation[55]: com-based inertia of body 'lwaist': inertia xx (cinert)
    observation[56]: com-based inertia of body 'lwaist': inertia yy (cinert)
    observation[57]: com-based inertia of body 'lwaist': inertia zz (cinert)
    observation[58]: com-based inertia of body 'lwaist': inertia xy (cinert)
    observation[59]: com-based inertia of body 'lwaist': inertia xz (cinert)
    observation[60]: com-based inertia of body 'lwaist': inertia yz (cinert)
    observation[61]: com-based inertia of body 'lwaist': mass*com offset x (cinert)
    observation[62]: com-based inertia of body 'lwaist': mass*com offset y (cinert)
    observation[63]: com-based inertia of body 'lwaist': mass*com offset z (cinert)
    observation[64]: com-based inertia of body 'lwaist': mass (cinert)
    observation[65]: com-based inertia of body 'pelvis': inertia xx (cinert)
    observation[66]: com-based inertia of body 'pelvis': inertia yy (cinert)
    observation[67]: com-based inertia of body 'pelvis': inertia zz (cinert)
    observation[68]: com-based inertia of body 'pelvis': inertia xy (cinert)
    observation[69]: com-based inertia of body 'pelvis': inertia xz (cinert)
    observation[70]: com-based inertia of body 'pelvis': inertia yz (cinert)
    observation[71]: com-based inertia of body 'pelvis': mass*com offset x (cinert)
    observation[72]: com-based inertia of body 'pelvis': mass*com offset y (cinert)
    observation[73]: com-based inertia of body 'pelvis': mass*com offset z (cinert)
    observation[74]: com-based inertia of body 'pelvis': mass (cinert)
    observation[75]: com-based inertia of body 'right_thigh': inertia xx (cinert)
    observation[76]: com-based inertia of body 'right_thigh': inertia yy (cinert)
    observation[77]: com-based inertia of body 'right_thigh': inertia zz (cinert)
    observation[78]: com-based inertia of body 'right_thigh': inertia xy (cinert)
    observation[79]: com-based inertia of body 'right_thigh': inertia xz (cinert)
    observation[80]: com-based inertia of body 'right_thigh': inertia yz (cinert)
    observation[81]: com-based inertia of body 'right_thigh': mass*com offset x (cinert)
    observation[82]: com-based inertia of body 'right_thigh': mass*com offset y (cinert)
    observation[83]: com-based inertia of body 'right_thigh': mass*com offset z (cinert)
    observation[84]: com-based inertia of body 'right_thigh': mass (cinert)
    observation[85]: com-based inertia of body 'right_shin': inertia xx (cinert)
    observation[86]: com-based inertia of body 'right_shin': inertia yy (cinert)
    observation[87]: com-based inertia of body 'right_shin': inertia zz (cinert)
    observation[88]: com-based inertia of body 'right_shin': inertia xy (cinert)
    observation[89]: com-based inertia of body 'right_shin': inertia xz (cinert)
    observation[90]: com-based inertia of body 'right_shin': inertia yz (cinert)
    observation[91]: com-based inertia of body 'right_shin': mass*com offset x (cinert)
    observation[92]: com-based inertia of body 'right_shin': mass*com offset y (cinert)
    observation[93]: com-based inertia of body 'right_shin': mass*com offset z (cinert)
    observation[94]: com-based inertia of body 'right_shin': mass (cinert)
    observation[95]: com-based inertia of body 'right_foot': inertia xx (cinert)
    observation[96]: com-based inertia of body 'right_foot': inertia yy (cinert)
    observation[97]: com-based inertia of body 'right_foot': inertia zz (cinert)
    observation[98]: com-based inertia of body 'right_foot': inertia xy (cinert)
    observation[99]: com-based inertia of body 'right_foot': inertia xz (cinert)
    observation[100]: com-based inertia of body 'right_foot': inertia yz (cinert)
    observation[101]: com-based inertia of body 'right_foot': mass*com offset x (cinert)
    observation[102]: com-based inertia of body 'right_foot': mass*com offset y (cinert)
    observation[103]: com-based inertia of body 'right_foot': mass*com offset z (cinert)
    observation[104]: com-based inertia of body 'right_foot': mass (cinert)
    observation[105]: com-based inertia of body 'left_thigh': inertia xx (cinert)
    observation[106]: com-based inertia of body 'left_thigh': inertia yy (cinert)
    observation[107]: com-based inertia of body 'left_thigh': inertia zz (cinert)
    observation[108]: com-based inertia of body 'left_thigh': inertia xy (cinert)
    observation[109]: com-based inertia of body 'left_thigh': inertia xz (cinert)
    observation[110]: com-based inertia of body 'left_thigh': inertia yz (cinert)
    observation[111]: com-based inertia of body 'left_thigh': mass*com offset x (cinert)
    observation[112]: com-based inertia of body 'left_thigh': mass*com offset y (cinert)
    observation[113]: com-based inertia of body 'left_thigh': mass*com offset z (cinert)
    observation[114]: com-based inertia of body 'left_thigh': mass (cinert)
    observation[115]: com-based inertia of body 'left_shin': inertia xx (cinert)
    observation[116]: com-based inertia of body 'left_shin': inertia yy (cinert)
    observation[117]: com-based inertia of body 'left_shin': inertia zz (cinert)
    observation[118]: com-based inertia of body 'left_shin': inertia xy (cinert)
    observation[119]: com-based inertia of body 'left_shin': inertia xz (cinert)
    observation[120]: com-based inertia of body 'left_shin': inertia yz (cinert)
    observation[121]: com-based inertia of body 'left_shin': mass*com offset x (cinert)
    observation[122]: com-based inertia of body 'left_shin': mass*com offset y (cinert)
    observation[123]: com-based inertia of body 'left_shin': mass*com offset z (cinert)
    observation[124]: com-based inertia of body 'left_shin': mass (cinert)
    observation[125]: com-based inertia of body 'left_foot': inertia xx (cinert)
    observation[126]: com-based inertia of body 'left_foot': inertia yy (cinert)
    observation[127]: com-based inertia of body 'left_foot': inertia zz (cinert)
    observation[128]: com-based inertia of body 'left_foot': inertia xy (cinert)
    observation[129]: com-based inertia of body 'left_foot': inertia xz (cinert)
    observation[130]: com-based inertia of body 'left_foot': inertia yz (cinert)
    observation[131]: com-based inertia of body 'left_foot': mass*com offset x (cinert)
    observation[132]: com-based inertia of body 'left_foot': mass*com offset y (cinert)
    observation[133]: com-based inertia of body 'left_foot': mass*com offset z (cinert)
    observation[134]: com-based inertia of body 'left_foot': mass (cinert)
    observation[135]: com-based inertia of body 'right_upper_arm': inertia xx (cinert)
    observation[136]: com-based inertia of body 'right_upper_arm': inertia yy (cinert)
    observation[137]: com-based inertia of body 'right_upper_arm': inertia zz (cinert)
    observation[138]: com-based inertia of body 'right_upper_arm': inertia xy (cinert)
    observation[139]: com-based inertia of body 'right_upper_arm': inertia xz (cinert)
    observation[140]: com-based inertia of body 'right_upper_arm': inertia yz (cinert)
    observation[141]: com-based inertia of body 'right_upper_arm': mass*com offset x (cinert)
    observation[142]: com-based inertia of body 'right_upper_arm': mass*com offset y (cinert)
    observation[143]: com-based inertia of body 'right_upper_arm': mass*com offset z (cinert)
    observation[144]: com-based inertia of body 'right_upper_arm': mass (cinert)
    observation[145]: com-based inertia of body 'right_lower_arm': inertia xx (cinert)
    observation[146]: com-based inertia of body 'right_lower_arm': inertia yy (cinert)
    observation[147]: com-based inertia of body 'right_lower_arm': inertia zz (cinert)
    observation[148]: com-based inertia of body 'right_lower_arm': inertia xy (cinert)
    observation[149]: com-based inertia of body 'right_lower_arm': inertia xz (cinert)
    observation[150]: com-based inertia of body 'right_lower_arm': inertia yz (cinert)
    observation[151]: com-based inertia of body 'right_lower_arm': mass*com offset x (cinert)
    observation[152]: com-based inertia of body 'right_lower_arm': mass*com offset y (cinert)
    observation[153]: com-based inertia of body 'right_lower_arm': mass*com offset z (cinert)
    observation[154]: com-based inertia of body 'right_lower_arm': mass (cinert)
    observation[155]: com-based inertia of body 'left_upper_arm': inertia xx (cinert)
    observation[156]: com-based inertia of body 'left_upper_arm': inertia yy (cinert)
    observation[157]: com-based inertia of body 'left_upper_arm': inertia zz (cinert)
    observation[158]: com-based inertia of body 'left_upper_arm': inertia xy (cinert)
    observation[159]: com-based inertia of body 'left_upper_arm': inertia xz (cinert)
    observation[160]: com-based inertia of body 'left_upper_arm': inertia yz (cinert)
    observation[161]: com-based inertia of body 'left_upper_arm': mass*com offset x (cinert)
    observation[162]: com-based inertia of body 'left_upper_arm': mass*com offset y (cinert)
    observation[163]: com-based inertia of body 'left_upper_arm': mass*com offset z (cinert)
    observation[164]: com-based inertia of body 'left_upper_arm': mass (cinert)
    observation[165]: com-based inertia of body 'left_lower_arm': inertia xx (cinert)
    observation[166]: com-based inertia of body 'left_lower_arm': inertia yy (cinert)
    observation[167]: com-based inertia of body 'left_lower_arm': inertia zz (cinert)
    observation[168]: com-based inertia of body 'left_lower_arm': inertia xy (cinert)
    observation[169]: com-based inertia of body 'left_lower_arm': inertia xz (cinert)
    observation[170]: com-based inertia of body 'left_lower_arm': inertia yz (cinert)
    observation[171]: com-based inertia of body 'left_lower_arm': mass*com offset x (cinert)
    observation[172]: com-based inertia of body 'left_lower_arm': mass*com offset y (cinert)
    observation[173]: com-based inertia of body 'left_lower_arm': mass*com offset z (cinert)
    observation[174]: com-based inertia of body 'left_lower_arm': mass (cinert)
    observation[175]: com-based velocity of body 'torso': angular velocity x (cvel)
    observation[176]: com-based velocity of body 'torso': angular velocity y (cvel)
    observation[177]: com-based velocity of body 'torso': angular velocity z (cvel)
    observation[178]: com-based velocity of body 'torso': linear velocity x (cvel)
    observation[179]: com-based velocity of body 'torso': linear velocity y (cvel)
    observation[180]: com-based velocity of body 'torso': linear velocity z (cvel)
    observation[181]: com-based velocity of body 'lwaist': angular velocity x (cvel)
    observation[182]: com-based velocity of body 'lwaist': angular velocity y (cvel)
    observation[183]: com-based velocity of body 'lwaist': angular velocity z (cvel)
    observation[184]: com-based velocity of body 'lwaist': linear velocity x (cvel)
    observation[185]: com-based velocity of body 'lwaist': linear velocity y (cvel)
    observation[186]: com-based velocity of body 'lwaist': linear velocity z (cvel)
    observation[187]: com-based velocity of body 'pelvis': angular velocity x (cvel)
    observation[188]: com-based velocity of body 'pelvis': angular velocity y (cvel)
    observation[189]: com-based velocity of body 'pelvis': angular velocity z (cvel)
    observation[190]: com-based velocity of body 'pelvis': linear velocity x (cvel)
    observation[191]: com-based velocity of body 'pelvis': linear velocity y (cvel)
    observation[192]: com-based velocity of body 'pelvis': linear velocity z (cvel)
    observation[193]: com-based velocity of body 'right_thigh': angular velocity x (cvel)
    observation[194]: com-based velocity of body 'right_thigh': angular velocity y (cvel)
    observation[195]: com-based velocity of body 'right_thigh': angular velocity z (cvel)
    observation[196]: com-based velocity of body 'right_thigh': linear velocity x (cvel)
    observation[197]: com-based velocity of body 'right_thigh': linear velocity y (cvel)
    observation[198]: com-based velocity of body 'right_thigh': linear velocity z (cvel)
    observation[199]: com-based velocity of body 'right_shin': angular velocity x (cvel)
    observation[200]: com-based velocity of body 'right_shin': angular velocity y (cvel)
    observation[201]: com-based velocity of body 'right_shin': angular velocity z (cvel)
    observation[202]: com-based velocity of body 'right_shin': linear velocity x (cvel)
    observation[203]: com-based velocity of body 'right_shin': linear velocity y (cvel)
    observation[204]: com-based velocity of body 'right_shin': linear velocity z (cvel)
    observation[205]: com-based velocity of body 'right_foot': angular velocity x (cvel)
    observation[206]: com-based velocity of body 'right_foot': angular velocity y (cvel)
    observation[207]: com-based velocity of body 'right_foot': angular velocity z (cvel)
    observation[208]: com-based velocity of body 'right_foot': linear velocity x (cvel)
    observation[209]: com-based velocity of body 'right_foot': linear velocity y (cvel)
    observation[210]: com-based velocity of body 'right_foot': linear velocity z (cvel)
    observation[211]: com-based velocity of body 'left_thigh': angular velocity x (cvel)
    observation[212]: com-based velocity of body 'left_thigh': angular velocity y (cvel)
    observation[213]: com-based velocity of body 'left_thigh': angular velocity z (cvel)
    observation[214]: com-based velocity of body 'left_thigh': linear velocity x (cvel)
    observation[215]: com-based velocity of body 'left_thigh': linear velocity y (cvel)
    observation[216]: com-based velocity of body 'left_thigh': linear velocity z (cvel)
    observation[217]: com-based velocity of body 'left_shin': angular velocity x (cvel)
    observation[218]: com-based velocity of body 'left_shin': angular velocity y (cvel)
    observation[219]: com-based velocity of body 'left_shin': angular velocity z (cvel)
    observation[220]: com-based velocity of body 'left_shin': linear velocity x (cvel)
    observation[221]: com-based velocity of body 'left_shin': linear velocity y (cvel)
    observation[222]: com-based velocity of body 'left_shin': linear velocity z (cvel)
    observation[223]: com-based velocity of body 'left_foot': angular velocity x (cvel)
    observation[224]: com-based velocity of body 'left_foot': angular velocity y (cvel)
    observation[225]: com-based velocity of body 'left_foot': angular velocity z (cvel)
    observation[226]: com-based velocity of body 'left_foot': linear velocity x (cvel)
    observation[227]: com-based velocity of body 'left_foot': linear velocity y (cvel)
    observation[228]: com-based velocity of body 'left_foot': linear velocity z (cvel)
    observation[229]: com-based velocity of body 'right_upper_arm': angular velocity x (cvel)
    observation[230]: com-based velocity of body 'right_upper_arm': angular velocity y (cvel)
    observation[231]: com-based velocity of body 'right_upper_arm': angular velocity z (cvel)
    observation[232]: com-based velocity of body 'right_upper_arm': linear velocity x (cvel)
    observation[233]: com-based velocity of body 'right_upper_arm': linear velocity y (cvel)
    observation[234]: com-based velocity of body 'right_upper_arm': linear velocity z (cvel)
    observation[235]: com-based velocity of body 'right_lower_arm': angular velocity x (cvel)
    observation[236]: com-based velocity of body 'right_lower_arm': angular velocity y (cvel)
    observation[237]: com-based velocity of body 'right_lower_arm': angular velocity z (cvel)
    observation[238]: com-based velocity of body 'right_lower_arm': linear velocity x (cvel)
    observation[239]: com-based velocity of body 'right_lower_arm': linear velocity y (cvel)
    observation[240]: com-based velocity of body 'right_lower_arm': linear velocity z (cvel)
    observation[241]: com-based velocity of body 'left_upper_arm': angular velocity x (cvel)
    observation[242]: com-based velocity of body 'left_upper_arm': angular velocity y (cvel)
    observation[243]: com-based velocity of body 'left_upper_arm': angular velocity z (cvel)
    observation[244]: com-based velocity of body 'left_upper_arm': linear velocity x (cvel)
    observation[245]: com-based velocity of body 'left_upper_arm': linear velocity y (cvel)
    observation[246]: com-based velocity of body 'left_upper_arm': linear velocity z (cvel)
    observation[247]: com-based velocity of body 'left_lower_arm': angular velocity x (cvel)
    observation[248]: com-based velocity of body 'left_lower_arm': angular velocity y (cvel)
    observation[249]: com-based velocity of body 'left_lower_arm': angular velocity z (cvel)
    observation[250]: com-based velocity of body 'left_lower_arm': linear velocity x (cvel)
    observation[251]: com-based velocity of body 'left_lower_arm': linear velocity y (cvel)
    observation[252]: com-based velocity of body 'left_lower_arm': linear velocity z (cvel)
    observation[253]: actuator generalized force on dof of joint 'abdomen_z' (qfrc_actuator)
    observation[254]: actuator generalized force on dof of joint 'abdomen_y' (qfrc_actuator)
    observation[255]: actuator generalized force on dof of joint 'abdomen_x' (qfrc_actuator)
    observation[256]: actuator generalized force on dof of joint 'right_hip_x' (qfrc_actuator)
    observation[257]: actuator generalized force on dof of joint 'right_hip_z' (qfrc_actuator)
    observation[258]: actuator generalized force on dof of joint 'right_hip_y' (qfrc_actuator)
    observation[259]: actuator generalized force on dof of joint 'right_knee' (qfrc_actuator)
    observation[260]: actuator generalized force on dof of joint 'left_hip_x' (qfrc_actuator)
    observation[261]: actuator generalized force on dof of joint 'left_hip_z' (qfrc_actuator)
    observation[262]: actuator generalized force on dof of joint 'left_hip_y' (qfrc_actuator)
    observation[263]: actuator generalized force on dof of joint 'left_knee' (qfrc_actuator)
    observation[264]: actuator generalized force on dof of joint 'right_shoulder1' (qfrc_actuator)
    observation[265]: actuator generalized force on dof of joint 'right_shoulder2' (qfrc_actuator)
    observation[266]: actuator generalized force on dof of joint 'right_elbow' (qfrc_actuator)
    observation[267]: actuator generalized force on dof of joint 'left_shoulder1' (qfrc_actuator)
    observation[268]: actuator generalized force on dof of joint 'left_shoulder2' (qfrc_actuator)
    observation[269]: actuator generalized force on dof of joint 'left_elbow' (qfrc_actuator)
    observation[270]: com-based external (contact) force of body 'torso': torque x (cfrc_ext)
    observation[271]: com-based external (contact) force of body 'torso': torque y (cfrc_ext)
    observation[272]: com-based external (contact) force of body 'torso': torque z (cfrc_ext)
    observation[273]: com-based external (contact) force of body 'torso': force x (cfrc_ext)
    observation[274]: com-based external (contact) force of body 'torso': force y (cfrc_ext)
    observation[275]: com-based external (contact) force of body 'torso': force z (cfrc_ext)
    observation[276]: com-based external (contact) force of body 'lwaist': torque x (cfrc_ext)
    observation[277]: com-based external (contact) force of body 'lwaist': torque y (cfrc_ext)
    observation[278]: com-based external (contact) force of body 'lwaist': torque z (cfrc_ext)
    observation[279]: com-based external (contact) force of body 'lwaist': force x (cfrc_ext)
    observation[280]: com-based external (contact) force of body 'lwaist': force y (cfrc_ext)
    observation[281]: com-based external (contact) force of body 'lwaist': force z (cfrc_ext)
    observation[282]: com-based external (contact) force of body 'pelvis': torque x (cfrc_ext)
    observation[283]: com-based external (contact) force of body 'pelvis': torque y (cfrc_ext)
    observation[284]: com-based external (contact) force of body 'pelvis': torque z (cfrc_ext)
    observation[285]: com-based external (contact) force of body 'pelvis': force x (cfrc_ext)
    observation[286]: com-based external (contact) force of body 'pelvis': force y (cfrc_ext)
    observation[287]: com-based external (contact) force of body 'pelvis': force z (cfrc_ext)
    observation[288]: com-based external (contact) force of body 'right_thigh': torque x (cfrc_ext)
    observation[289]: com-based external (contact) force of body 'right_thigh': torque y (cfrc_ext)
    observation[290]: com-based external (contact) force of body 'right_thigh': torque z (cfrc_ext)
    observation[291]: com-based external (contact) force of body 'right_thigh': force x (cfrc_ext)
    observation[292]: com-based external (contact) force of body 'right_thigh': force y (cfrc_ext)
    observation[293]: com-based external (contact) force of body 'right_thigh': force z (cfrc_ext)
    observation[294]: com-based external (contact) force of body 'right_shin': torque x (cfrc_ext)
    observation[295]: com-based external (contact) force of body 'right_shin': torque y (cfrc_ext)
    observation[296]: com-based external (contact) force of body 'right_shin': torque z (cfrc_ext)
    observation[297]: com-based external (contact) force of body 'right_shin': force x (cfrc_ext)
    observation[298]: com-based external (contact) force of body 'right_shin': force y (cfrc_ext)
    observation[299]: com-based external (contact) force of body 'right_shin': force z (cfrc_ext)
    observation[300]: com-based external (contact) force of body 'right_foot': torque x (cfrc_ext)
    observation[301]: com-based external (contact) force of body 'right_foot': torque y (cfrc_ext)
    observation[302]: com-based external (contact) force of body 'right_foot': torque z (cfrc_ext)
    observation[303]: com-based external (contact) force of body 'right_foot': force x (cfrc_ext)
    observation[304]: com-based external (contact) force of body 'right_foot': force y (cfrc_ext)
    observation[305]: com-based external (contact) force of body 'right_foot': force z (cfrc_ext)
    observation[306]: com-based external (contact) force of body 'left_thigh': torque x (cfrc_ext)
    observation[307]: com-based external (contact) force of body 'left_thigh': torque y (cfrc_ext)
    observation[308]: com-based external (contact) force of body 'left_thigh': torque z (cfrc_ext)
    observation[309]: com-based external (contact) force of body 'left_thigh': force x (cfrc_ext)
    observation[310]: com-based external (contact) force of body 'left_thigh': force y (cfrc_ext)
    observation[311]: com-based external (contact) force of body 'left_thigh': force z (cfrc_ext)
    observation[312]: com-based external (contact) force of body 'left_shin': torque x (cfrc_ext)
    observation[313]: com-based external (contact) force of body 'left_shin': torque y (cfrc_ext)
    observation[314]: com-based external (contact) force of body 'left_shin': torque z (cfrc_ext)
    observation[315]: com-based external (contact) force of body 'left_shin': force x (cfrc_ext)
    observation[316]: com-based external (contact) force of body 'left_shin': force y (cfrc_ext)
    observation[317]: com-based external (contact) force of body 'left_shin': force z (cfrc_ext)
    observation[318]: com-based external (contact) force of body 'left_foot': torque x (cfrc_ext)
    observation[319]: com-based external (contact) force of body 'left_foot': torque y (cfrc_ext)
    observation[320]: com-based external (contact) force of body 'left_foot': torque z (cfrc_ext)
    observation[321]: com-based external (contact) force of body 'left_foot': force x (cfrc_ext)
    observation[322]: com-based external (contact) force of body 'left_foot': force y (cfrc_ext)
    observation[323]: com-based external (contact) force of body 'left_foot': force z (cfrc_ext)
    observation[324]: com-based external (contact) force of body 'right_upper_arm': torque x (cfrc_ext)
    observation[325]: com-based external (contact) force of body 'right_upper_arm': torque y (cfrc_ext)
    observation[326]: com-based external (contact) force of body 'right_upper_arm': torque z (cfrc_ext)
    observation[327]: com-based external (contact) force of body 'right_upper_arm': force x (cfrc_ext)
    observation[328]: com-based external (contact) force of body 'right_upper_arm': force y (cfrc_ext)
    observation[329]: com-based external (contact) force of body 'right_upper_arm': force z (cfrc_ext)
    observation[330]: com-based external (contact) force of body 'right_lower_arm': torque x (cfrc_ext)
    observation[331]: com-based external (contact) force of body 'right_lower_arm': torque y (cfrc_ext)
    observation[332]: com-based external (contact) force of body 'right_lower_arm': torque z (cfrc_ext)
    observation[333]: com-based external (contact) force of body 'right_lower_arm': force x (cfrc_ext)
    observation[334]: com-based external (contact) force of body 'right_lower_arm': force y (cfrc_ext)
    observation[335]: com-based external (contact) force of body 'right_lower_arm': force z (cfrc_ext)
    observation[336]: com-based external (contact) force of body 'left_upper_arm': torque x (cfrc_ext)
    observation[337]: com-based external (contact) force of body 'left_upper_arm': torque y (cfrc_ext)
    observation[338]: com-based external (contact) force of body 'left_upper_arm': torque z (cfrc_ext)
    observation[339]: com-based external (contact) force of body 'left_upper_arm': force x (cfrc_ext)
    observation[340]: com-based external (contact) force of body 'left_upper_arm': force y (cfrc_ext)
    observation[341]: com-based external (contact) force of body 'left_upper_arm': force z (cfrc_ext)
    observation[342]: com-based external (contact) force of body 'left_lower_arm': torque x (cfrc_ext)
    observation[343]: com-based external (contact) force of body 'left_lower_arm': torque y (cfrc_ext)
    observation[344]: com-based external (contact) force of body 'left_lower_arm': torque z (cfrc_ext)
    observation[345]: com-based external (contact) force of body 'left_lower_arm': force x (cfrc_ext)
    observation[346]: com-based external (contact) force of body 'left_lower_arm': force y (cfrc_ext)
    observation[347]: com-based external (contact) force of body 'left_lower_arm': force z (cfrc_ext)
    """

    def __init__(self):
        """
        Initializes environmental configs and robotic states.
        """
        self.timestep = 0.003
        self.frame_skip = 5
        self.dt = 0.015  # seconds per environment step = timestep * frame_skip
        self.gravity = [0.0, 0.0, -9.81]  # m/s^2, world frame
        # bodies: parent, position in the parent frame (m), mass (kg), geoms (sizes in m)
        self.bodies = {
            'torso': {'parent': 'world', 'pos': [0.0, 0.0, 1.4], 'mass': 8.907462, 'geoms': [{'type': 'capsule', 'size': [0.07, 0.07]}, {'type': 'sphere', 'size': [0.09]}, {'type': 'capsule', 'size': [0.06, 0.06]}]},
            'lwaist': {'parent': 'torso', 'pos': [-0.01, 0.0, -0.26], 'mass': 2.261947, 'geoms': [{'type': 'capsule', 'size': [0.06, 0.06]}]},
            'pelvis': {'parent': 'lwaist', 'pos': [0.0, 0.0, -0.165], 'mass': 6.616194, 'geoms': [{'type': 'capsule', 'size': [0.09, 0.07]}]},
            'right_thigh': {'parent': 'pelvis', 'pos': [0.0, -0.1, -0.04], 'mass': 4.751751, 'geoms': [{'type': 'capsule', 'size': [0.06, 0.170074]}]},
            'right_shin': {'parent': 'right_thigh', 'pos': [0.0, 0.01, -0.403], 'mass': 2.755696, 'geoms': [{'type': 'capsule', 'size': [0.049, 0.15]}]},
            'right_foot': {'parent': 'right_shin', 'pos': [0.0, 0.0, -0.45], 'mass': 1.767146, 'geoms': [{'type': 'sphere', 'size': [0.075]}]},
            'left_thigh': {'parent': 'pelvis', 'pos': [0.0, 0.1, -0.04], 'mass': 4.751751, 'geoms': [{'type': 'capsule', 'size': [0.06, 0.170074]}]},
            'left_shin': {'parent': 'left_thigh', 'pos': [0.0, -0.01, -0.403], 'mass': 2.755696, 'geoms': [{'type': 'capsule', 'size': [0.049, 0.15]}]},
            'left_foot': {'parent': 'left_shin', 'pos': [0.0, 0.0, -0.45], 'mass': 1.767146, 'geoms': [{'type': 'sphere', 'size': [0.075]}]},
            'right_upper_arm': {'parent': 'torso', 'pos': [0.0, -0.17, 0.06], 'mass': 1.66108, 'geoms': [{'type': 'capsule', 'size': [0.04, 0.138564]}]},
            'right_lower_arm': {'parent': 'right_upper_arm', 'pos': [0.18, -0.18, -0.18], 'mass': 1.22954, 'geoms': [{'type': 'capsule', 'size': [0.031, 0.138564]}, {'type': 'sphere', 'size': [0.04]}]},
            'left_upper_arm': {'parent': 'torso', 'pos': [0.0, 0.17, 0.06], 'mass': 1.66108, 'geoms': [{'type': 'capsule', 'size': [0.04, 0.138564]}]},
            'left_lower_arm': {'parent': 'left_upper_arm', 'pos': [0.18, 0.18, -0.18], 'mass': 1.22954, 'geoms': [{'type': 'capsule', 'size': [0.031, 0.138564]}, {'type': 'sphere', 'size': [0.04]}]},
        }
        # joints: type, child body, range (rad or m; None = unlimited), damping, stiffness, armature
        self.joints = {
            'root': {'type': 'free', 'body': 'torso', 'range': None, 'damping': 0.0, 'stiffness': 0.0, 'armature': 0.0},
            'abdomen_z': {'type': 'hinge', 'body': 'lwaist', 'range': [-0.785398, 0.785398], 'damping': 5.0, 'stiffness': 20.0, 'armature': 0.02},
            'abdomen_y': {'type': 'hinge', 'body': 'lwaist', 'range': [-1.308997, 0.523599], 'damping': 5.0, 'stiffness': 10.0, 'armature': 0.02},
            'abdomen_x': {'type': 'hinge', 'body': 'pelvis', 'range': [-0.610865, 0.610865], 'damping': 5.0, 'stiffness': 10.0, 'armature': 0.02},
            'right_hip_x': {'type': 'hinge', 'body': 'right_thigh', 'range': [-0.436332, 0.087266], 'damping': 5.0, 'stiffness': 10.0, 'armature': 0.01},
            'right_hip_z': {'type': 'hinge', 'body': 'right_thigh', 'range': [-1.047198, 0.610865], 'damping': 5.0, 'stiffness': 10.0, 'armature': 0.01},
            'right_hip_y': {'type': 'hinge', 'body': 'right_thigh', 'range': [-1.919862, 0.349066], 'damping': 5.0, 'stiffness': 20.0, 'armature': 0.008},
            'right_knee': {'type': 'hinge', 'body': 'right_shin', 'range': [-2.792527, -0.034907], 'damping': 1.0, 'stiffness': 0.0, 'armature': 0.006},
            'left_hip_x': {'type': 'hinge', 'body': 'left_thigh', 'range': [-0.436332, 0.087266], 'damping': 5.0, 'stiffness': 10.0, 'armature': 0.01},
            'left_hip_z': {'type': 'hinge', 'body': 'left_thigh', 'range': [-1.047198, 0.610865], 'damping': 5.0, 'stiffness': 10.0, 'armature': 0.01},
            'left_hip_y': {'type': 'hinge', 'body': 'left_thigh', 'range': [-1.919862, 0.349066], 'damping': 5.0, 'stiffness': 20.0, 'armature': 0.01},
            'left_knee': {'type': 'hinge', 'body': 'left_shin', 'range': [-2.792527, -0.034907], 'damping': 1.0, 'stiffness': 1.0, 'armature': 0.006},
            'right_shoulder1': {'type': 'hinge', 'body': 'right_upper_arm', 'range': [-1.48353, 1.047198], 'damping': 1.0, 'stiffness': 1.0, 'armature': 0.0068},
            'right_shoulder2': {'type': 'hinge', 'body': 'right_upper_arm', 'range': [-1.48353, 1.047198], 'damping': 1.0, 'stiffness': 1.0, 'armature': 0.0051},
            'right_elbow': {'type': 'hinge', 'body': 'right_lower_arm', 'range': [-1.570796, 0.872665], 'damping': 1.0, 'stiffness': 0.0, 'armature': 0.0028},
            'left_shoulder1': {'type': 'hinge', 'body': 'left_upper_arm', 'range': [-1.047198, 1.48353], 'damping': 1.0, 'stiffness': 1.0, 'armature': 0.0068},
            'left_shoulder2': {'type': 'hinge', 'body': 'left_upper_arm', 'range': [-1.047198, 1.48353], 'damping': 1.0, 'stiffness': 1.0, 'armature': 0.0051},
            'left_elbow': {'type': 'hinge', 'body': 'left_lower_arm', 'range': [-1.570796, 0.872665], 'damping': 1.0, 'stiffness': 0.0, 'armature': 0.0028},
        }
        # actuators: force = gain * control (+ bias[0] + bias[1] * length + bias[2] * velocity if given),
        # applied through gear; control is clipped to ctrl_range and, when 'dynamics' is 'filter', replaced
        # by an activation that follows it with the given time constant
        self.actuators = {
            'abdomen_y': {'joint': 'abdomen_y', 'gear': 100.0, 'ctrl_range': [-0.4, 0.4], 'gain': 1.0},
            'abdomen_z': {'joint': 'abdomen_z', 'gear': 100.0, 'ctrl_range': [-0.4, 0.4], 'gain': 1.0},
            'abdomen_x': {'joint': 'abdomen_x', 'gear': 100.0, 'ctrl_range': [-0.4, 0.4], 'gain': 1.0},
            'right_hip_x': {'joint': 'right_hip_x', 'gear': 100.0, 'ctrl_range': [-0.4, 0.4], 'gain': 1.0},
            'right_hip_z': {'joint': 'right_hip_z', 'gear': 100.0, 'ctrl_range': [-0.4, 0.4], 'gain': 1.0},
            'right_hip_y': {'joint': 'right_hip_y', 'gear': 300.0, 'ctrl_range': [-0.4, 0.4], 'gain': 1.0},
            'right_knee': {'joint': 'right_knee', 'gear': 200.0, 'ctrl_range': [-0.4, 0.4], 'gain': 1.0},
            'left_hip_x': {'joint': 'left_hip_x', 'gear': 100.0, 'ctrl_range': [-0.4, 0.4], 'gain': 1.0},
            'left_hip_z': {'joint': 'left_hip_z', 'gear': 100.0, 'ctrl_range': [-0.4, 0.4], 'gain': 1.0},
            'left_hip_y': {'joint': 'left_hip_y', 'gear': 300.0, 'ctrl_range': [-0.4, 0.4], 'gain': 1.0},
            'left_knee': {'joint': 'left_knee', 'gear': 200.0, 'ctrl_range': [-0.4, 0.4], 'gain': 1.0},
            'right_shoulder1': {'joint': 'right_shoulder1', 'gear': 25.0, 'ctrl_range': [-0.4, 0.4], 'gain': 1.0},
            'right_shoulder2': {'joint': 'right_shoulder2', 'gear': 25.0, 'ctrl_range': [-0.4, 0.4], 'gain': 1.0},
            'right_elbow': {'joint': 'right_elbow', 'gear': 25.0, 'ctrl_range': [-0.4, 0.4], 'gain': 1.0},
            'left_shoulder1': {'joint': 'left_shoulder1', 'gear': 25.0, 'ctrl_range': [-0.4, 0.4], 'gain': 1.0},
            'left_shoulder2': {'joint': 'left_shoulder2', 'gear': 25.0, 'ctrl_range': [-0.4, 0.4], 'gain': 1.0},
            'left_elbow': {'joint': 'left_elbow', 'gear': 25.0, 'ctrl_range': [-0.4, 0.4], 'gain': 1.0},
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
