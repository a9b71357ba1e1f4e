import math
import numpy as np


class DogDomain:
    """
    Environment Description
    -----------------------
    The DeepMind Control Suite dog domain: a realistically modelled quadruped (a Pharaoh dog) with a free-floating torso, a spine of lumbar, cervical (neck) and caudal (tail) vertebrae, and four legs, driven by position-free torque-like actuators with first-order activation dynamics. Tasks (stand, walk, trot, run, fetch) share these dynamics and differ only in the reward: standing tall and upright, then moving forward at increasing speed.

    One agent step applies the action for 2 control steps (action repeat), each of 3 physics steps, so one step of do_simulation covers 0.03 s. The observation is the dm_control observation dictionary flattened in key order (each entry in C order); the key of each dimension is given in brackets.

    Action Space
    ------------
    Box([-1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0], [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0], (38,))
    action[0]: control of actuator 'lumbar_extend' driving tendon lumbar_extend (gain 60.0, gear 1.0), control range [-1.0, 1.0]
    action[1]: control of actuator 'lumbar_bend' driving tendon lumbar_bend (gain 40.0, gear 1.0), control range [-1.0, 1.0]
    action[2]: control of actuator 'lumbar_twist' driving tendon lumbar_twist (gain 40.0, gear 1.0), control range [-1.0, 1.0]
    action[3]: control of actuator 'cervical_extend' driving tendon cervical_extend (gain 20.0, gear 1.0), control range [-1.0, 1.0]
    action[4]: control of actuator 'cervical_bend' driving tendon cervical_bend (gain 20.0, gear 1.0), control range [-1.0, 1.0]
    action[5]: control of actuator 'cervical_twist' driving tendon cervical_twist (gain 14.0, gear 1.0), control range [-1.0, 1.0]
    action[6]: control of actuator 'caudal_extend' driving tendon caudal_extend (gain 0.5, gear 1.0), control range [-1.0, 1.0]
    action[7]: control of actuator 'caudal_bend' driving tendon caudal_bend (gain 0.5, gear 1.0), control range [-1.0, 1.0]
    action[8]: control of actuator 'hip_L_supinate' driving hip_L_supinate (gain 10.0, gear 1.0), control range [-1.0, 1.0]
    action[9]: control of actuator 'hip_L_abduct' driving hip_L_abduct (gain 10.0, gear 1.0), control range [-1.0, 1.0]
    action[10]: control of actuator 'hip_L_extend' driving hip_L_extend (gain 40.0, gear 1.0), control range [-1.0, 1.0]
    action[11]: control of actuator 'knee_L' driving knee_L (gain 30.0, gear 1.0), control range [-1.0, 1.0]
    action[12]: control of actuator 'ankle_L' driving ankle_L (gain 20.0, gear 1.0), control range [-1.0, 1.0]
    action[13]: control of actuator 'toe_L' driving toe_L (gain 2.0, gear 1.0), control range [-1.0, 1.0]
    action[14]: control of actuator 'hip_R_supinate' driving hip_R_supinate (gain 10.0, gear 1.0), control range [-1.0, 1.0]
    action[15]: control of actuator 'hip_R_abduct' driving hip_R_abduct (gain 10.0, gear 1.0), control range [-1.0, 1.0]
    action[16]: control of actuator 'hip_R_extend' driving hip_R_extend (gain 40.0, gear 1.0), control range [-1.0, 1.0]
    action[17]: control of actuator 'knee_R' driving knee_R (gain 30.0, gear 1.0), control range [-1.0, 1.0]
    action[18]: control of actuator 'ankle_R' driving ankle_R (gain 20.0, gear 1.0), control range [-1.0, 1.0]
    action[19]: control of actuator 'toe_R' driving toe_R (gain 2.0, gear 1.0), control range [-1.0, 1.0]
    action[20]: control of actuator 'atlas' driving atlas (gain 10.0, gear 1.0), control range [-1.0, 1.0]
    action[21]: control of actuator 'mandible' driving mandible (gain 3.0, gear 1.0), control range [-1.0, 1.0]
    action[22]: control of actuator 'scapula_L_supinate' driving scapula_L_supinate (gain 30.0, gear 1.0), control range [-1.0, 1.0]
    action[23]: control of actuator 'scapula_L_abduct' driving scapula_L_abduct (gain 30.0, gear 1.0), control range [-1.0, 1.0]
    action[24]: control of actuator 'scapula_L_extend' driving scapula_L_extend (gain 30.0, gear 1.0), control range [-1.0, 1.0]
    action[25]: control of actuator 'shoulder_L_supinate' driving shoulder_L_supinate (gain 30.0, gear 1.0), control range [-1.0, 1.0]
    action[26]: control of actuator 'shoulder_L_extend' driving shoulder_L_extend (gain 30.0, gear 1.0), control range [-1.0, 1.0]
    action[27]: control of actuator 'elbow_L' driving elbow_L (gain 20.0, gear 1.0), control range [-1.0, 1.0]
    action[28]: control of actuator 'wrist_L' driving wrist_L (gain 10.0, gear 1.0), control range [-1.0, 1.0]
    action[29]: control of actuator 'finger_L' driving finger_L (gain 2.0, gear 1.0), control range [-1.0, 1.0]
    action[30]: control of actuator 'scapula_R_supinate' driving scapula_R_supinate (gain 30.0, gear 1.0), control range [-1.0, 1.0]
    action[31]: control of actuator 'scapula_R_abduct' driving scapula_R_abduct (gain 30.0, gear 1.0), control range [-1.0, 1.0]
    action[32]: control of actuator 'scapula_R_extend' driving scapula_R_extend (gain 30.0, gear 1.0), control range [-1.0, 1.0]
    action[33]: control of actuator 'shoulder_R_supinate' driving shoulder_R_supinate (gain 30.0, gear 1.0), control range [-1.0, 1.0]
    action[34]: control of actuator 'shoulder_R_extend' driving shoulder_R_extend (gain 30.0, gear 1.0), control range [-1.0, 1.0]
    action[35]: control of actuator 'elbow_R' driving elbow_R (gain 20.0, gear 1.0), control range [-1.0, 1.0]
    action[36]: control of actuator 'wrist_R' driving wrist_R (gain 10.0, gear 1.0), control range [-1.0, 1.0]
    action[37]: control of actuator 'finger_R' driving finger_R (gain 2.0, gear 1.0), control range [-1.0, 1.0]

    Observation Space
    -----------------
    Box(-inf, inf, (223,))
    observation[0]: angle of hinge joint 'L_1_extend' (rad) [joint_angles]
    observation[1]: angle of hinge joint 'L_1_bend' (rad) [joint_angles]
    observation[2]: angle of hinge joint 'L_2_twist' (rad) [joint_angles]
    observation[3]: angle of hinge joint 'L_3_extend' (rad) [joint_angles]
    observation[4]: angle of hinge joint 'L_3_bend' (rad) [joint_angles]
    observation[5]: angle of hinge joint 'L_4_twist' (rad) [joint_angles]
    observation[6]: angle of hinge joint 'L_5_extend' (rad) [joint_angles]
    observation[7]: angle of hinge joint 'L_5_bend' (rad) [joint_angles]
    observation[8]: angle of hinge joint 'L_6_twist' (rad) [joint_angles]
    observation[9]: angle of hinge joint 'L_7_extend' (rad) [joint_angles]
    observation[10]: angle of hinge joint 'L_7_bend' (rad) [joint_angles]
    observation[11]: angle of hinge joint 'hip_L_supinate' (rad) [joint_angles]
    observation[12]: angle of hinge joint 'hip_L_abduct' (rad) [joint_angles]
    observation[13]: angle of hinge joint 'hip_L_extend' (rad) [joint_angles]
    observation[14]: angle of hinge joint 'knee_L' (rad) [joint_angles]
    observation[15]: angle of hinge joint 'ankle_L' (rad) [joint_angles]
    observation[16]: angle of hinge joint 'toe_L' (rad) [joint_angles]
    observation[17]: angle of hinge joint 'hip_R_supinate' (rad) [joint_angles]
    observation[18]: angle of hinge joint 'hip_R_abduct' (rad) [joint_angles]
    observation[19]: angle of hinge joint 'hip_R_extend' (rad) [joint_angles]
    observation[20]: angle of hinge joint 'knee_R' (rad) [joint_angles]
    observation[21]: angle of hinge joint 'ankle_R' (rad) [joint_angles]
    observation[22]: angle of hinge joint 'toe_R' (rad) [joint_angles]
    observation[23]: angle of hinge joint 'Ca_1_extend' (rad) [joint_angles]
    observation[24]: angle of hinge joint 'Ca_2_bend' (rad) [joint_angles]
    observation[25]: angle of hinge joint 'Ca_3_extend' (rad) [joint_angles]
    observation[26]: angle of hinge joint 'Ca_4_bend' (rad) [joint_angles]
    observation[27]: angle of hinge joint 'Ca_5_extend' (rad) [joint_angles]
    observation[28]: angle of hinge joint 'Ca_6_bend' (rad) [joint_angles]
    observation[29]: angle of hinge joint 'Ca_7_extend' (rad) [joint_angles]
    observation[30]: angle of hinge joint 'Ca_8_bend' (rad) [joint_angles]
    observation[31]: angle of hinge joint 'Ca_9_extend' (rad) [joint_angles]
    observation[32]: angle of hinge joint 'Ca_10_bend' (rad) [joint_angles]
    observation[33]: angle of hinge joint 'Ca_11_extend' (rad) [joint_angles]
    observation[34]: angle of hinge joint 'Ca_12_bend' (rad) [joint_angles]
    observation[35]: angle of hinge joint 'Ca_13_extend' (rad) [joint_angles]
    observation[36]: angle of hinge joint 'Ca_14_bend' (rad) [joint_angles]
    observation[37]: angle of hinge joint 'Ca_15_extend' (rad) [joint_angles]
    observation[38]: angle of hinge joint 'Ca_16_bend' (rad) [joint_angles]
    observation[39]: angle of hinge joint 'Ca_17_extend' (rad) [joint_angles]
    observation[40]: angle of hinge joint 'Ca_18_bend' (rad) [joint_angles]
    observation[41]: angle of hinge joint 'Ca_19_extend' (rad) [joint_angles]
    observation[42]: angle of hinge joint 'Ca_20_bend' (rad) [joint_angles]
    observation[43]: angle of hinge joint 'Ca_21_extend' (rad) [joint_angles]
    observation[44]: angle of hinge joint 'C_7_extend' (rad) [joint_angles]
    observation[45]: angle of hinge joint 'C_7_bend' (rad) [joint_angles]
    observation[46]: angle of hinge joint 'C_6_twist' (rad) [joint_angles]
    observation[47]: angle of hinge joint 'C_5_extend' (rad) [joint_angles]
    observation[48]: angle of hinge joint 'C_5_bend' (rad) [joint_angles]
    observation[49]: angle of hinge joint 'C_4_twist' (rad) [joint_angles]
    observation[50]: angle of hinge joint 'C_3_extend' (rad) [joint_angles]
    observation[51]: angle of hinge joint 'C_3_bend' (rad) [joint_angles]
    observation[52]: angle of hinge joint 'C_2_twist' (rad) [joint_angles]
    observation[53]: angle of hinge joint 'C_1_extend' (rad) [joint_angles]
    observation[54]: angle of hinge joint 'C_1_bend' (rad) [joint_angles]
    observation[55]: angle of hinge joint 'atlas' (rad) [joint_angles]
    observation[56]: angle of hinge joint 'mandible' (rad) [joint_angles]
    observation[57]: angle of hinge joint 'scapula_L_supinate' (rad) [joint_angles]
    observation[58]: angle of hinge joint 'scapula_L_abduct' (rad) [joint_angles]
    observation[59]: angle of hinge joint 'scapula_L_extend' (rad) [joint_angles]
    observation[60]: angle of hinge joint 'shoulder_L_supinate' (rad) [joint_angles]
    observation[61]: angle of hinge joint 'shoulder_L_extend' (rad) [joint_angles]
    observation[62]: angle of hinge joint 'elbow_L' (rad) [joint_angles]
    observation[63]: angle of hinge joint 'wrist_L' (rad) [joint_angles]
    observation[64]: angle of hinge joint 'finger_L' (rad) [joint_angles]
    observation[65]: angle of hinge joint 'scapula_R_supinate' (rad) [joint_angles]
    observation[66]: angle of hinge joint 'scapula_R_abduct' (rad) [joint_angles]
    observation[67]: angle of hinge joint 'scapula_R_extend' (rad) [joint_angles]
    observation[68]: angle of hinge joint 'shoulder_R_supinate' (rad) [joint_angles]
    observation[69]: angle of hinge joint 'shoulder_R_extend' (rad) [joint_angles]
    observation[70]: angle of hinge joint 'elbow_R' (rad) [joint_angles]
    observation[71]: angle of hinge joint 'wrist_R' (rad) [joint_angles]
    observation[72]: angle of hinge joint 'finger_R' (rad) [joint_angles]
    observation[73]: angular velocity of hinge joint 'L_1_extend' (rad/s) [joint_velocites]
    observation[74]: angular velocity of hinge joint 'L_1_bend' (rad/s) [joint_velocites]
    observation[75]: angular velocity of hinge joint 'L_2_twist' (rad/s) [joint_velocites]
    observation[76]: angular velocity of hinge joint 'L_3_extend' (rad/s) [joint_velocites]
    observation[77]: angular velocity of hinge joint 'L_3_bend' (rad/s) [joint_velocites]
    observation[78]: angular velocity of hinge joint 'L_4_twist' (rad/s) [joint_velocites]
    observation[79]: angular velocity of hinge joint 'L_5_extend' (rad/s) [joint_velocites]
    observation[80]: angular velocity of hinge joint 'L_5_bend' (rad/s) [joint_velocites]
    observation[81]: angular velocity of hinge joint 'L_6_twist' (rad/s) [joint_velocites]
    observation[82]: angular velocity of hinge joint 'L_7_extend' (rad/s) [joint_velocites]
    observation[83]: angular velocity of hinge joint 'L_7_bend' (rad/s) [joint_velocites]
    observation[84]: angular velocity of hinge joint 'hip_L_supinate' (rad/s) [joint_velocites]
    observation[85]: angular velocity of hinge joint 'hip_L_abduct' (rad/s) [joint_velocites]
    observation[86]: angular velocity of hinge joint 'hip_L_extend' (rad/s) [joint_velocites]
    observation[87]: angular velocity of hinge joint 'knee_L' (rad/s) [joint_velocites]
    observation[88]: angular velocity of hinge joint 'ankle_L' (rad/s) [joint_velocites]
    observation[89]: angular velocity of hinge joint 'toe_L' (rad/s) [joint_velocites]
    observation[90]: angular velocity of hinge joint 'hip_R_supinate' (rad/s) [joint_velocites]
    observation[91]: angular velocity of hinge joint 'hip_R_abduct' (rad/s) [joint_velocites]
    observation[92]: angular velocity of hinge joint 'hip_R_extend' (rad/s) [joint_velocites]
    observation[93]: angular velocity of hinge joint 'knee_R' (rad/s) [joint_velocites]
    observation[94]: angular velocity of hinge joint 'ankle_R' (rad/s) [joint_velocites]
    observation[95]: angular velocity of hinge joint 'toe_R' (rad/s) [joint_velocites]
    observation[96]: angular velocity of hinge joint 'Ca_1_extend' (rad/s) [joint_velocites]
    observation[97]: angular velocity of hinge joint 'Ca_2_bend' (rad/s) [joint_velocites]
    observation[98]: angular velocity of hinge joint 'Ca_3_extend' (rad/s) [joint_velocites]
    observation[99]: angular velocity of hinge joint 'Ca_4_bend' (rad/s) [joint_velocites]
    observation[100]: angular velocity of hinge joint 'Ca_5_extend' (rad/s) [joint_velocites]
    observation[101]: angular velocity of hinge joint 'Ca_6_bend' (rad/s) [joint_velocites]
    observation[102]: angular velocity of hinge joint 'Ca_7_extend' (rad/s) [joint_velocites]
    observation[103]: angular velocity of hinge joint 'Ca_8_bend' (rad/s) [joint_velocites]
    observation[104]: angular velocity of hinge joint 'Ca_9_extend' (rad/s) [joint_velocites]
    observation[105]: angular velocity of hinge joint 'Ca_10_bend' (rad/s) [joint_velocites]
    observation[106]: angular velocity of hinge joint 'Ca_11_extend' (rad/s) [joint_velocites]
    observation[107]: angular velocity of hinge joint 'Ca_12_bend' (rad/s) [joint_velocites]
    observation[108]: angular velocity of hinge joint 'Ca_13_extend' (rad/s) [joint_velocites]
    observation[109]: angular velocity of hinge joint 'Ca_14_bend' (rad/s) [joint_velocites]
    observation[110]: angular velocity of hinge joint 'Ca_15_extend' (rad/s) [joint_velocites]
    observation[111]: angular velocity of hinge joint 'Ca_16_bend' (rad/s) [joint_velocites]
    observation[112]: angular velocity of hinge joint 'Ca_17_extend' (rad/s) [joint_velocites]
    observation[113]: angular velocity of hinge joint 'Ca_18_bend' (rad/s) [joint_velocites]
    observation[114]: angular velocity of hinge joint 'Ca_19_extend' (rad/s) [joint_velocites]
    observation[115]: angular velocity of hinge joint 'Ca_20_bend' (rad/s) [joint_velocites]
    observation[116]: angular velocity of hinge joint 'Ca_21_extend' (rad/s) [joint_velocites]
    observation[117]: angular velocity of hinge joint 'C_7_extend' (rad/s) [joint_velocites]
    observation[118]: angular velocity of hinge joint 'C_7_bend' (rad/s) [joint_velocites]
    observation[119]: angular velocity of hinge joint 'C_6_twist' (rad/s) [joint_velocites]
    observation[120]: angular velocity of hinge joint 'C_5_extend' (rad/s) [joint_velocites]
    observation[121]: angular velocity of hinge joint 'C_5_bend' (rad/s) [joint_velocites]
    observation[122]: angular velocity of hinge joint 'C_4_twist' (rad/s) [joint_velocites]
    observation[123]: angular velocity of hinge joint 'C_3_extend' (rad/s) [joint_velocites]
    observation[124]: angular velocity of hinge joint 'C_3_bend' (rad/s) [joint_velocites]
    observation[125]: angular velocity of hinge joint 'C_2_twist' (rad/s) [joint_velocites]
    observation[126]: angular velocity of hinge joint 'C_1_extend' (rad/s) [joint_velocites]
    observation[127]: angular velocity of hinge joint 'C_1_bend' (rad/s) [joint_velocites]
    observation[128]: angular velocity of hinge joint 'atlas' (rad/s) [joint_velocites]
    observation[129]: angular velocity of hinge joint 'mandible' (rad/s) [joint_velocites]
    observation[130]: angular velocity of hinge joint 'scapula_L_supinate' (rad/s) [joint_velocites]
    observation[131]: angular velocity of hinge joint 'scapula_L_abduct' (rad/s) [joint_velocites]
    observation[132]: angular velocity of hinge joint 'scapula_L_extend' (rad/s) [joint_velocites]
    observation[133]: angular velocity of hinge joint 'shoulder_L_supinate' (rad/s) [joint_velocites]
    observation[134]: angular velocity of hinge joint 'shoulder_L_extend' (rad/s) [joint_velocites]
    observation[135]: angular velocity of hinge joint 'elbow_L' (rad/s) [joint_velocites]
    observation[136]: angular velocity of hinge joint 'wrist_L' (rad/s) [joint_velocites]
    observation[137]: angular velocity of hinge joint 'finger_L' (rad/s) [joint_velocites]
    observation[138]: angular velocity of hinge joint 'scapula_R_supinate' (rad/s) [joint_velocites]
    observation[139]: angular velocity of hinge joint 'scapula_R_abduct' (rad/s) [joint_velocites]
    observation[140]: angular velocity of hinge joint 'scapula_R_extend' (rad/s) [joint_velocites]
    observation[141]: angular velocity of hinge joint 'shoulder_R_supinate' (rad/s) [joint_velocites]
    observation[142]: angular velocity of hinge joint 'shoulder_R_extend' (rad/s) [joint_velocites]
    observation[143]: angular velocity of hinge joint 'elbow_R' (rad/s) [joint_velocites]
    observation[144]: angular velocity of hinge joint 'wrist_R' (rad/s) [joint_velocites]
    observation[145]: angular velocity of hinge joint 'finger_R' (rad/s) [joint_velocites]
    observation[146]: height (world z) of body 'torso' (m) [torso_pelvis_height]
    observation[147]: height (world z) of body 'pelvis' (m) [torso_pelvis_height]
    observation[148]: world-z axis component zx of the frame of body 'skull' [z_projection]
    observation[149]: world-z axis component zy of the frame of body 'skull' [z_projection]
    observation[150]: world-z axis component zz of the frame of body 'skull' [z_projection]
    observation[151]: world-z axis component zx of the frame of body 'torso' [z_projection]
    observation[152]: world-z axis component zy of the frame of body 'torso' [z_projection]
    observation[153]: world-z axis component zz of the frame of body 'torso' [z_projection]
    observation[154]: world-z axis component zx of the frame of body 'pelvis' [z_projection]
    observation[155]: world-z axis component zy of the frame of body 'pelvis' [z_projection]
    observation[156]: world-z axis component zz of the frame of body 'pelvis' [z_projection]
    observation[157]: torso linear velocity (sensor 'torso_linvel') in the torso frame, x (m/s) [torso_com_velocity]
    observation[158]: torso linear velocity (sensor 'torso_linvel') in the torso frame, y (m/s) [torso_com_velocity]
    observation[159]: torso linear velocity (sensor 'torso_linvel') in the torso frame, z (m/s) [torso_com_velocity]
    observation[160]: sensor 'accelerometer' (accelerometer) x [inertial_sensors]
    observation[161]: sensor 'accelerometer' (accelerometer) y [inertial_sensors]
    observation[162]: sensor 'accelerometer' (accelerometer) z [inertial_sensors]
    observation[163]: sensor 'velocimeter' (velocimeter) x [inertial_sensors]
    observation[164]: sensor 'velocimeter' (velocimeter) y [inertial_sensors]
    observation[165]: sensor 'velocimeter' (velocimeter) z [inertial_sensors]
    observation[166]: sensor 'gyro' (gyro) x [inertial_sensors]
    observation[167]: sensor 'gyro' (gyro) y [inertial_sensors]
    observation[168]: sensor 'gyro' (gyro) z [inertial_sensors]
    observation[169]: sensor 'foot_L' (force) x [foot_forces]
    observation[170]: sensor 'foot_L' (force) y [foot_forces]
    observation[171]: sensor 'foot_L' (force) z [foot_forces]
    observation[172]: sensor 'foot_R' (force) x [foot_forces]
    observation[173]: sensor 'foot_R' (force) y [foot_forces]
    observation[174]: sensor 'foot_R' (force) z [foot_forces]
    observation[175]: sensor 'hand_L' (force) x [foot_forces]
    observation[176]: sensor 'hand_L' (force) y [foot_forces]
    observation[177]: sensor 'hand_L' (force) z [foot_forces]
    observation[178]: sensor 'hand_R' (force) x [foot_forces]
    observation[179]: sensor 'hand_R' (force) y [foot_forces]
    observation[180]: sensor 'hand_R' (force) z [foot_forces]
    observation[181]: sensor 'palm_L' (touch) [touch_sensors]
    observation[182]: sensor 'palm_R' (touch) [touch_sensors]
    observation[183]: sensor 'sole_L' (touch) [touch_sensors]
    observation[184]: sensor 'sole_R' (touch) [touch_sensors]
    observation[185]: activation state of actuator 'lumbar_extend' [actuator_state]
    observation[186]: activation state of actuator 'lumbar_bend' [actuator_state]
    observation[187]: activation state of actuator 'lumbar_twist' [actuator_state]
    observation[188]: activation state of actuator 'cervical_extend' [actuator_state]
    observation[189]: activation state of actuator 'cervical_bend' [actuator_state]
    observation[190]: activation state of actuator 'cervical_twist' [actuator_state]
    observation[191]: activation state of actuator 'caudal_extend' [actuator_state]
    observation[192]: activation state of actuator 'caudal_bend' [actuator_state]
    observation[193]: activation state of actuator 'hip_L_supinate' [actuator_state]
    observation[194]: activation state of actuator 'hip_L_abduct' [actuator_state]
    observation[195]: activation state of actuator 'hip_L_extend' [actuator_state]
    observation[196]: activation state of actuator 'knee_L' [actuator_state]
    observation[197]: activation state of actuator 'ankle_L' [actuator_state]
    observation[198]: activation state of actuator 'toe_L' [actuator_state]
    observation[199]: activation state of actuator 'hip_R_supinate' [actuator_state]
    observation[200]: activation state of actuator 'hip_R_abduct' [actuator_state]
    observation[201]: activation state of actuator 'hip_R_extend' [actuator_state]
    observation[202]: activation state of actuator 'knee_R' [actuator_state]
    observation[203]: activation state of actuator 'ankle_R' [actuator_state]
    observation[204]: activation state of actuator 'toe_R' [actuator_state]
    observation[205]: activation state of actuator 'atlas' [actuator_state]
    observation[206]: activation state of actuator 'mandible' [actuator_state]
    observation[207]: activation state of actuator 'scapula_L_supinate' [actuator_state]
    observation[208]: activation state of actuator 'scapula_L_abduct' [actuator_state]
    observation[209]: activation state of actuator 'scapula_L_extend' [actuator_state]
    observation[210]: activation state of actuator 'shoulder_L_supinate' [actuator_state]
    observation[211]: activation state of actuator 'shoulder_L_extend' [actuator_state]
    observation[212]: activation state of actuator 'elbow_L' [actuator_state]
    observation[213]: activation state of actuator 'wrist_L' [actuator_state]
    observation[214]: activation state of actuator 'finger_L' [actuator_state]
    observation[215]: activation state of actuator 'scapula_R_supinate' [actuator_state]
    observation[216]: activation state of actuator 'scapula_R_abduct' [actuator_state]
    observation[217]: activation state of actuator 'scapula_R_extend' [actuator_state]
    observation[218]: activation state of actuator 'shoulder_R_supinate' [actuator_state]
    observation[219]: activation state of actuator 'shoulder_R_extend' [actuator_state]
    observation[220]: activation state of actuator 'elbow_R' [actuator_state]
    observation[221]: activation state of actuator 'wrist_R' [actuator_state]
    observation[222]: activation state of actuator 'finger_R' [actuator_state]
    """

    def __init__(self):
        """
        Initializes environmental configs and robotic states.
        """
        self.timestep = 0.005  # physics step (s)
        self.frame_skip = 3  # physics steps per control step
        self.action_repeat = 2  # control steps per agent step
        self.dt = 0.03  # seconds per agent step
        self.gravity = [0.0, 0.0, -9.81]  # m/s^2, world frame
        # bodies: parent, position in the parent frame (m), mass (kg), geoms (sizes in m)
        self.bodies = {
            'torso': {'parent': 'world', 'pos': [0.040403, 0.0, 0.41522], 'mass': 2.675766, 'geoms': [{'type': 'ellipsoid', 'size': [0.2, 0.09, 0.11]}, {'type': 'mesh'}]},
            'L_1': {'parent': 'torso', 'pos': [-0.1235, 0.0, 0.09287], 'mass': 0.169342, 'geoms': [{'type': 'mesh'}, {'type': 'sphere', 'size': [0.05]}]},
            'L_2': {'parent': 'L_1', 'pos': [-0.023024, 0.0, 0.00096], 'mass': 0.169546, 'geoms': [{'type': 'mesh'}, {'type': 'sphere', 'size': [0.05]}]},
            'L_3': {'parent': 'L_2', 'pos': [-0.0233, 0.0, 0.000392], 'mass': 0.169813, 'geoms': [{'type': 'mesh'}, {'type': 'sphere', 'size': [0.05]}]},
            'L_4': {'parent': 'L_3', 'pos': [-0.024246, 0.0, -0.000418], 'mass': 0.171058, 'geoms': [{'type': 'mesh'}, {'type': 'sphere', 'size': [0.05]}]},
            'L_5': {'parent': 'L_4', 'pos': [-0.024458, 0.0, -0.00015], 'mass': 0.170909, 'geoms': [{'type': 'mesh'}, {'type': 'sphere', 'size': [0.05]}]},
            'L_6': {'parent': 'L_5', 'pos': [-0.023445, 0.0, 0.000669], 'mass': 0.170956, 'geoms': [{'type': 'mesh'}, {'type': 'sphere', 'size': [0.05]}]},
            'L_7': {'parent': 'L_6', 'pos': [-0.026399, 0.0, 0.001422], 'mass': 0.17317, 'geoms': [{'type': 'mesh'}, {'type': 'sphere', 'size': [0.05]}]},
            'pelvis': {'parent': 'L_7', 'pos': [-0.080217, 0.0, -0.034801], 'mass': 1.155342, 'geoms': [{'type': 'mesh'}, {'type': 'mesh'}, {'type': 'capsule', 'size': [0.05, 0.05]}, {'type': 'capsule', 'size': [0.05, 0.05]}]},
            'upper_leg_L': {'parent': 'pelvis', 'pos': [-0.018108, 0.047237, -0.012597], 'mass': 0.655992, 'geoms': [{'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'capsule', 'size': [0.04, 0.08]}, {'type': 'capsule', 'size': [0.04, 0.04]}]},
            'lower_leg_L': {'parent': 'upper_leg_L', 'pos': [-0.023037, 0.0311, -0.16702], 'mass': 0.206762, 'geoms': [{'type': 'mesh'}, {'type': 'mesh'}, {'type': 'capsule', 'size': [0.02, 0.1]}]},
            'foot_L': {'parent': 'lower_leg_L', 'pos': [-0.17914, -0.005642, -0.13824], 'mass': 0.085453, 'geoms': [{'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'capsule', 'size': [0.015, 0.07]}]},
            'foot_anchor_L': {'parent': 'foot_L', 'pos': [-0.015043, 0.008131, -0.11993], 'mass': 0.0003, 'geoms': [{'type': 'box', 'size': [0.005, 0.005, 0.005]}]},
            'toe_L': {'parent': 'foot_anchor_L', 'pos': [0.0, 0.0, 0.0], 'mass': 0.032108, 'geoms': [{'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'capsule', 'size': [0.018, 0.012]}, {'type': 'capsule', 'size': [0.01, 0.015]}, {'type': 'capsule', 'size': [0.008, 0.01]}]},
            'upper_leg_R': {'parent': 'pelvis', 'pos': [-0.018108, -0.047237, -0.012597], 'mass': 0.655992, 'geoms': [{'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'capsule', 'size': [0.04, 0.08]}, {'type': 'capsule', 'size': [0.04, 0.04]}]},
            'lower_leg_R': {'parent': 'upper_leg_R', 'pos': [-0.023037, -0.0311, -0.16702], 'mass': 0.206762, 'geoms': [{'type': 'mesh'}, {'type': 'mesh'}, {'type': 'capsule', 'size': [0.02, 0.1]}]},
            'foot_R': {'parent': 'lower_leg_R', 'pos': [-0.17914, 0.005642, -0.13824], 'mass': 0.085453, 'geoms': [{'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'capsule', 'size': [0.015, 0.07]}]},
            'foot_anchor_R': {'parent': 'foot_R', 'pos': [-0.015043, -0.008131, -0.11993], 'mass': 0.0003, 'geoms': [{'type': 'box', 'size': [0.005, 0.005, 0.005]}]},
            'toe_R': {'parent': 'foot_anchor_R', 'pos': [0.0, 0.0, 0.0], 'mass': 0.032108, 'geoms': [{'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'capsule', 'size': [0.018, 0.012]}, {'type': 'capsule', 'size': [0.01, 0.015]}, {'type': 'capsule', 'size': [0.008, 0.01]}]},
            'Ca_1': {'parent': 'pelvis', 'pos': [0.008246, 0.0, 0.04354], 'mass': 0.007791, 'geoms': [{'type': 'mesh'}, {'type': 'capsule', 'size': [0.013645, 0.006456]}]},
            'Ca_2': {'parent': 'Ca_1', 'pos': [-0.01491, 0.0, 4.7e-05], 'mass': 0.00678, 'geoms': [{'type': 'mesh'}, {'type': 'capsule', 'size': [0.012209, 0.009222]}]},
            'Ca_3': {'parent': 'Ca_2', 'pos': [-0.01408, 0.0, -0.001087], 'mass': 0.006014, 'geoms': [{'type': 'mesh'}, {'type': 'capsule', 'size': [0.011207, 0.011436]}]},
            'Ca_4': {'parent': 'Ca_3', 'pos': [-0.012508, 0.0, -0.002837], 'mass': 0.004243, 'geoms': [{'type': 'mesh'}, {'type': 'capsule', 'size': [0.009202, 0.012461]}]},
            'Ca_5': {'parent': 'Ca_4', 'pos': [-0.013783, -2e-06, -0.006535], 'mass': 0.002949, 'geoms': [{'type': 'mesh'}, {'type': 'capsule', 'size': [0.007544, 0.012356]}]},
            'Ca_6': {'parent': 'Ca_5', 'pos': [-0.016384, -1e-05, -0.009834], 'mass': 0.002896, 'geoms': [{'type': 'mesh'}, {'type': 'capsule', 'size': [0.007325, 0.012258]}]},
            'Ca_7': {'parent': 'Ca_6', 'pos': [-0.016206, 1.4e-05, -0.011471], 'mass': 0.002639, 'geoms': [{'type': 'mesh'}, {'type': 'capsule', 'size': [0.007262, 0.011349]}]},
            'Ca_8': {'parent': 'Ca_7', 'pos': [-0.018452, 0.000213, -0.013121], 'mass': 0.001472, 'geoms': [{'type': 'mesh'}, {'type': 'capsule', 'size': [0.00523, 0.010249]}]},
            'Ca_9': {'parent': 'Ca_8', 'pos': [-0.019834, -1.1e-05, -0.017678], 'mass': 0.001874, 'geoms': [{'type': 'mesh'}, {'type': 'capsule', 'size': [0.005861, 0.01177]}]},
            'Ca_10': {'parent': 'Ca_9', 'pos': [-0.023389, 1.1e-05, -0.022029], 'mass': 0.002572, 'geoms': [{'type': 'mesh'}, {'type': 'capsule', 'size': [0.006059, 0.014866]}]},
            'Ca_11': {'parent': 'Ca_10', 'pos': [-0.024196, -5e-06, -0.022377], 'mass': 0.002317, 'geoms': [{'type': 'mesh'}, {'type': 'capsule', 'size': [0.005697, 0.016024]}]},
            'Ca_12': {'parent': 'Ca_11', 'pos': [-0.024081, -5.5e-05, -0.019678], 'mass': 0.001958, 'geoms': [{'type': 'mesh'}, {'type': 'capsule', 'size': [0.005297, 0.01585]}]},
            'Ca_13': {'parent': 'Ca_12', 'pos': [-0.02323, -1.2e-05, -0.017776], 'mass': 0.001426, 'geoms': [{'type': 'mesh'}, {'type': 'capsule', 'size': [0.005012, 0.014033]}]},
            'Ca_14': {'parent': 'Ca_13', 'pos': [-0.023245, -9e-05, -0.018326], 'mass': 0.00169, 'geoms': [{'type': 'mesh'}, {'type': 'capsule', 'size': [0.004849, 0.014433]}]},
            'Ca_15': {'parent': 'Ca_14', 'pos': [-0.024641, 5e-05, -0.014254], 'mass': 0.001014, 'geoms': [{'type': 'mesh'}, {'type': 'capsule', 'size': [0.004058, 0.013822]}]},
            'Ca_16': {'parent': 'Ca_15', 'pos': [-0.023338, -3.1e-05, -0.008501], 'mass': 0.000838, 'geoms': [{'type': 'mesh'}, {'type': 'capsule', 'size': [0.003778, 0.014767]}]},
            'Ca_17': {'parent': 'Ca_16', 'pos': [-0.024444, -1.4e-05, -0.005367], 'mass': 0.00118, 'geoms': [{'type': 'mesh'}, {'type': 'capsule', 'size': [0.004119, 0.01702]}]},
            'Ca_18': {'parent': 'Ca_17', 'pos': [-0.02601, 1.4e-05, -0.002206], 'mass': 0.001138, 'geoms': [{'type': 'mesh'}, {'type': 'capsule', 'size': [0.004119, 0.016385]}]},
            'Ca_19': {'parent': 'Ca_18', 'pos': [-0.026655, 3.2e-05, 0.000686], 'mass': 0.000846, 'geoms': [{'type': 'mesh'}, {'type': 'capsule', 'size': [0.003607, 0.016752]}]},
            'Ca_20': {'parent': 'Ca_19', 'pos': [-0.026838, -6.6e-05, 0.004027], 'mass': 0.000492, 'geoms': [{'type': 'mesh'}, {'type': 'capsule', 'size': [0.002796, 0.01437]}]},
            'Ca_21': {'parent': 'Ca_20', 'pos': [-0.020294, 4.5e-05, 0.004863], 'mass': 0.000291, 'geoms': [{'type': 'mesh'}, {'type': 'capsule', 'size': [0.002333, 0.014653]}]},
            'C_7': {'parent': 'torso', 'pos': [0.1433, 0.0, 0.0869], 'mass': 0.433816, 'geoms': [{'type': 'mesh'}, {'type': 'sphere', 'size': [0.07]}]},
            'C_6': {'parent': 'C_7', 'pos': [0.018193, 0.0, 0.009342], 'mass': 0.334972, 'geoms': [{'type': 'mesh'}, {'type': 'sphere', 'size': [0.064]}]},
            'C_5': {'parent': 'C_6', 'pos': [0.013355, 0.0, 0.025525], 'mass': 0.251724, 'geoms': [{'type': 'mesh'}, {'type': 'sphere', 'size': [0.058]}]},
            'C_4': {'parent': 'C_5', 'pos': [0.010919, 0.0, 0.034482], 'mass': 0.185411, 'geoms': [{'type': 'mesh'}, {'type': 'sphere', 'size': [0.052]}]},
            'C_3': {'parent': 'C_4', 'pos': [0.006257, 0.0, 0.036103], 'mass': 0.146809, 'geoms': [{'type': 'mesh'}, {'type': 'sphere', 'size': [0.046]}]},
            'C_2': {'parent': 'C_3', 'pos': [0.007591, 0.0, 0.036994], 'mass': 0.116637, 'geoms': [{'type': 'mesh'}, {'type': 'sphere', 'size': [0.04]}]},
            'C_1': {'parent': 'C_2', 'pos': [0.023095, 0.0, 0.032123], 'mass': 0.088617, 'geoms': [{'type': 'mesh'}, {'type': 'sphere', 'size': [0.034]}]},
            'skull': {'parent': 'C_1', 'pos': [0.077928, 0.0, 0.017833], 'mass': 0.357923, 'geoms': [{'type': 'mesh'}, {'type': 'mesh'}, {'type': 'ellipsoid', 'size': [0.003, 0.007, 0.007]}, {'type': 'sphere', 'size': [0.003]}, {'type': 'ellipsoid', 'size': [0.003, 0.007, 0.007]}, {'type': 'sphere', 'size': [0.003]}, {'type': 'ellipsoid', 'size': [0.06, 0.06, 0.04]}, {'type': 'capsule', 'size': [0.015, 0.04]}, {'type': 'box', 'size': [0.03, 0.028, 0.008]}, {'type': 'box', 'size': [0.02, 0.018, 0.006]}, {'type': 'box', 'size': [0.005, 0.015, 0.004]}, {'type': 'ellipsoid', 'size': [0.00255, 0.004356, 0.014793]}, {'type': 'ellipsoid', 'size': [0.00255, 0.004356, 0.014793]}, {'type': 'ellipsoid', 'size': [0.001775, 0.002136, 0.00544]}, {'type': 'ellipsoid', 'size': [0.002026, 0.002206, 0.005704]}, {'type': 'ellipsoid', 'size': [0.002374, 0.002716, 0.007059]}, {'type': 'ellipsoid', 'size': [0.001775, 0.002136, 0.00544]}, {'type': 'ellipsoid', 'size': [0.002026, 0.002206, 0.005704]}, {'type': 'ellipsoid', 'size': [0.002374, 0.002716, 0.007059]}, {'type': 'ellipsoid', 'size': [0.004616, 0.006228, 0.00653]}, {'type': 'ellipsoid', 'size': [0.003681, 0.004128, 0.00467]}, {'type': 'ellipsoid', 'size': [0.004616, 0.006228, 0.00653]}, {'type': 'ellipsoid', 'size': [0.003681, 0.004128, 0.00467]}, {'type': 'ellipsoid', 'size': [0.001716, 0.002936, 0.005556]}, {'type': 'ellipsoid', 'size': [0.002204, 0.005472, 0.006079]}, {'type': 'ellipsoid', 'size': [0.002255, 0.005977, 0.006518]}, {'type': 'ellipsoid', 'size': [0.00362, 0.007657, 0.010082]}, {'type': 'ellipsoid', 'size': [0.001716, 0.002936, 0.005556]}, {'type': 'ellipsoid', 'size': [0.002204, 0.005472, 0.006079]}, {'type': 'ellipsoid', 'size': [0.002255, 0.005977, 0.006518]}, {'type': 'ellipsoid', 'size': [0.00362, 0.007657, 0.010082]}, {'type': 'mesh'}]},
            'jaw': {'parent': 'skull', 'pos': [0.008292, 0.0, -0.058237], 'mass': 0.13329, 'geoms': [{'type': 'box', 'size': [0.03, 0.028, 0.008]}, {'type': 'box', 'size': [0.02, 0.022, 0.005]}, {'type': 'box', 'size': [0.02, 0.018, 0.005]}, {'type': 'box', 'size': [0.015, 0.013, 0.003]}, {'type': 'ellipsoid', 'size': [0.002328, 0.002986, 0.011309]}, {'type': 'ellipsoid', 'size': [0.002328, 0.002986, 0.011309]}, {'type': 'ellipsoid', 'size': [0.001279, 0.001692, 0.007546]}, {'type': 'ellipsoid', 'size': [0.001254, 0.001718, 0.007304]}, {'type': 'ellipsoid', 'size': [0.001485, 0.001894, 0.007572]}, {'type': 'ellipsoid', 'size': [0.001279, 0.001692, 0.007546]}, {'type': 'ellipsoid', 'size': [0.001254, 0.001718, 0.007304]}, {'type': 'ellipsoid', 'size': [0.001485, 0.001894, 0.007572]}, {'type': 'ellipsoid', 'size': [0.001801, 0.002691, 0.00272]}, {'type': 'ellipsoid', 'size': [0.00288, 0.008714, 0.010424]}, {'type': 'ellipsoid', 'size': [0.00265, 0.003984, 0.004844]}, {'type': 'ellipsoid', 'size': [0.00288, 0.008714, 0.010424]}, {'type': 'ellipsoid', 'size': [0.00265, 0.003984, 0.004844]}, {'type': 'ellipsoid', 'size': [0.001801, 0.002691, 0.00272]}, {'type': 'ellipsoid', 'size': [0.001284, 0.002038, 0.004378]}, {'type': 'ellipsoid', 'size': [0.002052, 0.005183, 0.005716]}, {'type': 'ellipsoid', 'size': [0.002063, 0.005281, 0.005983]}, {'type': 'ellipsoid', 'size': [0.002223, 0.006001, 0.006939]}, {'type': 'ellipsoid', 'size': [0.001284, 0.002038, 0.004378]}, {'type': 'ellipsoid', 'size': [0.002052, 0.005183, 0.005716]}, {'type': 'ellipsoid', 'size': [0.002063, 0.005281, 0.005983]}, {'type': 'ellipsoid', 'size': [0.002223, 0.006001, 0.006939]}, {'type': 'mesh'}]},
            'scapula_L': {'parent': 'torso', 'pos': [0.08, 0.02, 0.14], 'mass': 0.176586, 'geoms': [{'type': 'mesh'}, {'type': 'box', 'size': [0.01758, 0.03491, 0.057492]}]},
            'upper_arm_L': {'parent': 'scapula_L', 'pos': [0.075, 0.033, -0.13], 'mass': 0.175742, 'geoms': [{'type': 'mesh'}, {'type': 'capsule', 'size': [0.02, 0.08]}]},
            'lower_arm_L': {'parent': 'upper_arm_L', 'pos': [-0.05, 0.015, -0.145], 'mass': 0.165476, 'geoms': [{'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'capsule', 'size': [0.017, 0.09]}, {'type': 'capsule', 'size': [0.015, 0.06]}]},
            'hand_anchor_L': {'parent': 'lower_arm_L', 'pos': [0.003, -0.015, -0.19], 'mass': 0.0003, 'geoms': [{'type': 'box', 'size': [0.005, 0.005, 0.005]}]},
            'hand_L': {'parent': 'hand_anchor_L', 'pos': [0.0, 0.0, 0.0], 'mass': 0.029441, 'geoms': [{'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'box', 'size': [0.03, 0.016, 0.012]}]},
            'finger_L': {'parent': 'hand_L', 'pos': [0.02, 0.0, -0.06], 'mass': 0.028554, 'geoms': [{'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'capsule', 'size': [0.018, 0.012]}, {'type': 'capsule', 'size': [0.01, 0.015]}, {'type': 'capsule', 'size': [0.008, 0.01]}]},
            'scapula_R': {'parent': 'torso', 'pos': [0.08, -0.02, 0.14], 'mass': 0.176586, 'geoms': [{'type': 'mesh'}, {'type': 'box', 'size': [0.01758, 0.03491, 0.057492]}]},
            'upper_arm_R': {'parent': 'scapula_R', 'pos': [0.075, -0.033, -0.13], 'mass': 0.175742, 'geoms': [{'type': 'mesh'}, {'type': 'capsule', 'size': [0.02, 0.08]}]},
            'lower_arm_R': {'parent': 'upper_arm_R', 'pos': [-0.05, -0.015, -0.145], 'mass': 0.165476, 'geoms': [{'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'capsule', 'size': [0.017, 0.09]}, {'type': 'capsule', 'size': [0.015, 0.06]}]},
            'hand_anchor_R': {'parent': 'lower_arm_R', 'pos': [0.003, 0.015, -0.19], 'mass': 0.0003, 'geoms': [{'type': 'box', 'size': [0.005, 0.005, 0.005]}]},
            'hand_R': {'parent': 'hand_anchor_R', 'pos': [0.0, 0.0, 0.0], 'mass': 0.029441, 'geoms': [{'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'box', 'size': [0.03, 0.016, 0.012]}]},
            'finger_R': {'parent': 'hand_R', 'pos': [0.02, 0.0, -0.06], 'mass': 0.028554, 'geoms': [{'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'mesh'}, {'type': 'capsule', 'size': [0.018, 0.012]}, {'type': 'capsule', 'size': [0.01, 0.015]}, {'type': 'capsule', 'size': [0.008, 0.01]}]},
        }
        # joints: type, child body, range (rad or m; None = unlimited), damping, stiffness, armature
        self.joints = {
            'root': {'type': 'free', 'body': 'torso', 'range': None, 'damping': 0.0, 'stiffness': 0.0, 'armature': 0.0},
            'L_1_extend': {'type': 'hinge', 'body': 'L_1', 'range': [-0.427606, 0.427606], 'damping': 3.0, 'stiffness': 30.0, 'armature': 0.01},
            'L_1_bend': {'type': 'hinge', 'body': 'L_1', 'range': [-0.366519, 0.366519], 'damping': 3.0, 'stiffness': 45.0, 'armature': 0.01},
            'L_2_twist': {'type': 'hinge', 'body': 'L_2', 'range': [-0.285065, 0.285065], 'damping': 3.0, 'stiffness': 45.0, 'armature': 0.01},
            'L_3_extend': {'type': 'hinge', 'body': 'L_3', 'range': [-0.427606, 0.427606], 'damping': 3.0, 'stiffness': 30.0, 'armature': 0.01},
            'L_3_bend': {'type': 'hinge', 'body': 'L_3', 'range': [-0.366519, 0.366519], 'damping': 3.0, 'stiffness': 45.0, 'armature': 0.01},
            'L_4_twist': {'type': 'hinge', 'body': 'L_4', 'range': [-0.285065, 0.285065], 'damping': 3.0, 'stiffness': 45.0, 'armature': 0.01},
            'L_5_extend': {'type': 'hinge', 'body': 'L_5', 'range': [-0.427606, 0.427606], 'damping': 3.0, 'stiffness': 30.0, 'armature': 0.01},
            'L_5_bend': {'type': 'hinge', 'body': 'L_5', 'range': [-0.366519, 0.366519], 'damping': 3.0, 'stiffness': 45.0, 'armature': 0.01},
            'L_6_twist': {'type': 'hinge', 'body': 'L_6', 'range': [-0.285065, 0.285065], 'damping': 3.0, 'stiffness': 45.0, 'armature': 0.01},
            'L_7_extend': {'type': 'hinge', 'body': 'L_7', 'range': [-0.427606, 0.427606], 'damping': 3.0, 'stiffness': 30.0, 'armature': 0.01},
            'L_7_bend': {'type': 'hinge', 'body': 'L_7', 'range': [-0.366519, 0.366519], 'damping': 3.0, 'stiffness': 45.0, 'armature': 0.01},
            'hip_L_supinate': {'type': 'hinge', 'body': 'upper_leg_L', 'range': [-0.349066, 0.349066], 'damping': 0.5, 'stiffness': 5.0, 'armature': 0.01},
            'hip_L_abduct': {'type': 'hinge', 'body': 'upper_leg_L', 'range': [-0.523599, 1.570796], 'damping': 0.5, 'stiffness': 5.0, 'armature': 0.01},
            'hip_L_extend': {'type': 'hinge', 'body': 'upper_leg_L', 'range': [-2.268928, 1.047198], 'damping': 0.5, 'stiffness': 5.0, 'armature': 0.01},
            'knee_L': {'type': 'hinge', 'body': 'lower_leg_L', 'range': [-2.094395, 0.174533], 'damping': 0.5, 'stiffness': 0.1, 'armature': 0.0001},
            'ankle_L': {'type': 'hinge', 'body': 'foot_L', 'range': [-1.745329, 0.349066], 'damping': 0.3, 'stiffness': 0.1, 'armature': 0.0001},
            'toe_L': {'type': 'hinge', 'body': 'toe_L', 'range': [-0.261799, 1.22173], 'damping': 0.02, 'stiffness': 2.0, 'armature': 0.0001},
            'hip_R_supinate': {'type': 'hinge', 'body': 'upper_leg_R', 'range': [-0.349066, 0.349066], 'damping': 0.5, 'stiffness': 5.0, 'armature': 0.01},
            'hip_R_abduct': {'type': 'hinge', 'body': 'upper_leg_R', 'range': [-0.523599, 1.570796], 'damping': 0.5, 'stiffness': 5.0, 'armature': 0.01},
            'hip_R_extend': {'type': 'hinge', 'body': 'upper_leg_R', 'range': [-2.268928, 1.047198], 'damping': 0.5, 'stiffness': 5.0, 'armature': 0.01},
            'knee_R': {'type': 'hinge', 'body': 'lower_leg_R', 'range': [-2.094395, 0.174533], 'damping': 0.5, 'stiffness': 0.1, 'armature': 0.0001},
            'ankle_R': {'type': 'hinge', 'body': 'foot_R', 'range': [-1.745329, 0.349066], 'damping': 0.3, 'stiffness': 0.1, 'armature': 0.0001},
            'toe_R': {'type': 'hinge', 'body': 'toe_R', 'range': [-0.261799, 1.22173], 'damping': 0.02, 'stiffness': 2.0, 'armature': 0.0001},
            'Ca_1_extend': {'type': 'hinge', 'body': 'Ca_1', 'range': [-0.261799, 0.261799], 'damping': 0.403203, 'stiffness': 0.080641, 'armature': 0.0001},
            'Ca_2_bend': {'type': 'hinge', 'body': 'Ca_2', 'range': [-0.261799, 0.261799], 'damping': 0.347395, 'stiffness': 0.069479, 'armature': 0.0001},
            'Ca_3_extend': {'type': 'hinge', 'body': 'Ca_3', 'range': [-0.261799, 0.261799], 'damping': 0.278256, 'stiffness': 0.055651, 'armature': 0.0001},
            'Ca_4_bend': {'type': 'hinge', 'body': 'Ca_4', 'range': [-0.261799, 0.261799], 'damping': 0.281157, 'stiffness': 0.056231, 'armature': 0.0001},
            'Ca_5_extend': {'type': 'hinge', 'body': 'Ca_5', 'range': [-0.261799, 0.261799], 'damping': 0.264653, 'stiffness': 0.052931, 'armature': 0.0001},
            'Ca_6_bend': {'type': 'hinge', 'body': 'Ca_6', 'range': [-0.261799, 0.261799], 'damping': 0.265984, 'stiffness': 0.053197, 'armature': 0.0001},
            'Ca_7_extend': {'type': 'hinge', 'body': 'Ca_7', 'range': [-0.261799, 0.261799], 'damping': 0.256025, 'stiffness': 0.051205, 'armature': 0.0001},
            'Ca_8_bend': {'type': 'hinge', 'body': 'Ca_8', 'range': [-0.261799, 0.261799], 'damping': 0.254404, 'stiffness': 0.050881, 'armature': 0.0001},
            'Ca_9_extend': {'type': 'hinge', 'body': 'Ca_9', 'range': [-0.261799, 0.261799], 'damping': 0.251124, 'stiffness': 0.050225, 'armature': 0.0001},
            'Ca_10_bend': {'type': 'hinge', 'body': 'Ca_10', 'range': [-0.261799, 0.261799], 'damping': 0.248129, 'stiffness': 0.049626, 'armature': 0.0001},
            'Ca_11_extend': {'type': 'hinge', 'body': 'Ca_11', 'range': [-0.261799, 0.261799], 'damping': 0.250955, 'stiffness': 0.050191, 'armature': 0.0001},
            'Ca_12_bend': {'type': 'hinge', 'body': 'Ca_12', 'range': [-0.261799, 0.261799], 'damping': 0.244316, 'stiffness': 0.048863, 'armature': 0.0001},
            'Ca_13_extend': {'type': 'hinge', 'body': 'Ca_13', 'range': [-0.261799, 0.261799], 'damping': 0.241788, 'stiffness': 0.048358, 'armature': 0.0001},
            'Ca_14_bend': {'type': 'hinge', 'body': 'Ca_14', 'range': [-0.261799, 0.261799], 'damping': 0.229092, 'stiffness': 0.045818, 'armature': 0.0001},
            'Ca_15_extend': {'type': 'hinge', 'body': 'Ca_15', 'range': [-0.261799, 0.261799], 'damping': 0.22721, 'stiffness': 0.045442, 'armature': 0.0001},
            'Ca_16_bend': {'type': 'hinge', 'body': 'Ca_16', 'range': [-0.261799, 0.261799], 'damping': 0.217458, 'stiffness': 0.043492, 'armature': 0.0001},
            'Ca_17_extend': {'type': 'hinge', 'body': 'Ca_17', 'range': [-0.261799, 0.261799], 'damping': 0.213124, 'stiffness': 0.042625, 'armature': 0.0001},
            'Ca_18_bend': {'type': 'hinge', 'body': 'Ca_18', 'range': [-0.261799, 0.261799], 'damping': 0.207091, 'stiffness': 0.041418, 'armature': 0.0001},
            'Ca_19_extend': {'type': 'hinge', 'body': 'Ca_19', 'range': [-0.261799, 0.261799], 'damping': 0.203151, 'stiffness': 0.04063, 'armature': 0.0001},
            'Ca_20_bend': {'type': 'hinge', 'body': 'Ca_20', 'range': [-0.261799, 0.261799], 'damping': 0.200735, 'stiffness': 0.040147, 'armature': 0.0001},
            'Ca_21_extend': {'type': 'hinge', 'body': 'Ca_21', 'range': [-0.261799, 0.261799], 'damping': 0.200094, 'stiffness': 0.040019, 'armature': 0.0001},
            'C_7_extend': {'type': 'hinge', 'body': 'C_7', 'range': [-0.305433, 1.069014], 'damping': 3.0, 'stiffness': 4.0, 'armature': 0.01},
            'C_7_bend': {'type': 'hinge', 'body': 'C_7', 'range': [-0.610865, 0.610865], 'damping': 3.0, 'stiffness': 4.0, 'armature': 0.01},
            'C_6_twist': {'type': 'hinge', 'body': 'C_6', 'range': [-0.407238, 0.407238], 'damping': 3.0, 'stiffness': 4.0, 'armature': 0.01},
            'C_5_extend': {'type': 'hinge', 'body': 'C_5', 'range': [-0.305433, 1.069014], 'damping': 3.0, 'stiffness': 4.0, 'armature': 0.01},
            'C_5_bend': {'type': 'hinge', 'body': 'C_5', 'range': [-0.610865, 0.610865], 'damping': 3.0, 'stiffness': 4.0, 'armature': 0.01},
            'C_4_twist': {'type': 'hinge', 'body': 'C_4', 'range': [-0.407238, 0.407238], 'damping': 3.0, 'stiffness': 4.0, 'armature': 0.01},
            'C_3_extend': {'type': 'hinge', 'body': 'C_3', 'range': [-0.305433, 1.069014], 'damping': 3.0, 'stiffness': 4.0, 'armature': 0.01},
            'C_3_bend': {'type': 'hinge', 'body': 'C_3', 'range': [-0.610865, 0.610865], 'damping': 3.0, 'stiffness': 4.0, 'armature': 0.01},
            'C_2_twist': {'type': 'hinge', 'body': 'C_2', 'range': [-0.407238, 0.407238], 'damping': 3.0, 'stiffness': 4.0, 'armature': 0.01},
            'C_1_extend': {'type': 'hinge', 'body': 'C_1', 'range': [-0.305433, 1.069014], 'damping': 3.0, 'stiffness': 4.0, 'armature': 0.01},
            'C_1_bend': {'type': 'hinge', 'body': 'C_1', 'range': [-0.610865, 0.610865], 'damping': 3.0, 'stiffness': 4.0, 'armature': 0.01},
            'atlas': {'type': 'hinge', 'body': 'skull', 'range': [-0.261799, 0.523599], 'damping': 0.2, 'stiffness': 2.0, 'armature': 0.0001},
            'mandible': {'type': 'hinge', 'body': 'jaw', 'range': [-0.261799, 0.349066], 'damping': 0.2, 'stiffness': 2.0, 'armature': 0.0001},
            'scapula_L_supinate': {'type': 'hinge', 'body': 'scapula_L', 'range': [-0.261799, 0.610865], 'damping': 1.5, 'stiffness': 10.0, 'armature': 0.0001},
            'scapula_L_abduct': {'type': 'hinge', 'body': 'scapula_L', 'range': [-0.261799, 0.349066], 'damping': 1.5, 'stiffness': 10.0, 'armature': 0.0001},
            'scapula_L_extend': {'type': 'hinge', 'body': 'scapula_L', 'range': [-0.523599, 0.523599], 'damping': 1.5, 'stiffness': 10.0, 'armature': 0.0001},
            'shoulder_L_supinate': {'type': 'hinge', 'body': 'upper_arm_L', 'range': [-0.523599, 0.261799], 'damping': 1.0, 'stiffness': 5.0, 'armature': 0.0001},
            'shoulder_L_extend': {'type': 'hinge', 'body': 'upper_arm_L', 'range': [-0.698132, 1.047198], 'damping': 1.0, 'stiffness': 5.0, 'armature': 0.0001},
            'elbow_L': {'type': 'hinge', 'body': 'lower_arm_L', 'range': [-1.745329, 0.523599], 'damping': 0.3, 'stiffness': 0.1, 'armature': 0.0001},
            'wrist_L': {'type': 'hinge', 'body': 'hand_L', 'range': [-1.919862, 0.174533], 'damping': 0.2, 'stiffness': 0.1, 'armature': 0.0001},
            'finger_L': {'type': 'hinge', 'body': 'finger_L', 'range': [-0.261799, 1.745329], 'damping': 0.02, 'stiffness': 1.0, 'armature': 0.0001},
            'scapula_R_supinate': {'type': 'hinge', 'body': 'scapula_R', 'range': [-0.261799, 0.610865], 'damping': 1.5, 'stiffness': 10.0, 'armature': 0.0001},
            'scapula_R_abduct': {'type': 'hinge', 'body': 'scapula_R', 'range': [-0.261799, 0.349066], 'damping': 1.5, 'stiffness': 10.0, 'armature': 0.0001},
            'scapula_R_extend': {'type': 'hinge', 'body': 'scapula_R', 'range': [-0.523599, 0.523599], 'damping': 1.5, 'stiffness': 10.0, 'armature': 0.0001},
            'shoulder_R_supinate': {'type': 'hinge', 'body': 'upper_arm_R', 'range': [-0.523599, 0.261799], 'damping': 1.0, 'stiffness': 5.0, 'armature': 0.0001},
            'shoulder_R_extend': {'type': 'hinge', 'body': 'upper_arm_R', 'range': [-0.698132, 1.047198], 'damping': 1.0, 'stiffness': 5.0, 'armature': 0.0001},
            'elbow_R': {'type': 'hinge', 'body': 'lower_arm_R', 'range': [-1.745329, 0.523599], 'damping': 0.3, 'stiffness': 0.1, 'armature': 0.0001},
            'wrist_R': {'type': 'hinge', 'body': 'hand_R', 'range': [-1.919862, 0.174533], 'damping': 0.2, 'stiffness': 0.1, 'armature': 0.0001},
            'finger_R': {'type': 'hinge', 'body': 'finger_R', 'range': [-0.261799, 1.745329], 'damping': 0.02, 'stiffness': 1.0, 'armature': 0.0001},
        }
        # actuators: force = gain * control (+ bias[0] + bias[1] * length + bias[2] * velocity if given),
        # applied through gear; control is clipped to ctrl_range and, when 'dynamics' is 'filter', replaced
        # by an activation that follows it with the given time constant
        self.actuators = {
            'lumbar_extend': {'transmission': 'tendon lumbar_extend', 'gear': 1.0, 'ctrl_range': [-1.0, 1.0], 'gain': 60.0, 'dynamics': 'filter', 'time_constant': 0.05},
            'lumbar_bend': {'transmission': 'tendon lumbar_bend', 'gear': 1.0, 'ctrl_range': [-1.0, 1.0], 'gain': 40.0, 'dynamics': 'filter', 'time_constant': 0.05},
            'lumbar_twist': {'transmission': 'tendon lumbar_twist', 'gear': 1.0, 'ctrl_range': [-1.0, 1.0], 'gain': 40.0, 'dynamics': 'filter', 'time_constant': 0.05},
            'cervical_extend': {'transmission': 'tendon cervical_extend', 'gear': 1.0, 'ctrl_range': [-1.0, 1.0], 'gain': 20.0, 'dynamics': 'filter', 'time_constant': 0.05},
            'cervical_bend': {'transmission': 'tendon cervical_bend', 'gear': 1.0, 'ctrl_range': [-1.0, 1.0], 'gain': 20.0, 'dynamics': 'filter', 'time_constant': 0.05},
            'cervical_twist': {'transmission': 'tendon cervical_twist', 'gear': 1.0, 'ctrl_range': [-1.0, 1.0], 'gain': 14.0, 'dynamics': 'filter', 'time_constant': 0.05},
            'caudal_extend': {'transmission': 'tendon caudal_extend', 'gear': 1.0, 'ctrl_range': [-1.0, 1.0], 'gain': 0.5, 'dynamics': 'filter', 'time_constant': 0.05},
            'caudal_bend': {'transmission': 'tendon caudal_bend', 'gear': 1.0, 'ctrl_range': [-1.0, 1.0], 'gain': 0.5, 'dynamics': 'filter', 'time_constant': 0.05},
            'hip_L_supinate': {'joint': 'hip_L_supinate', 'gear': 1.0, 'ctrl_range': [-1.0, 1.0], 'gain': 10.0, 'dynamics': 'filter', 'time_constant': 0.05},
            'hip_L_abduct': {'joint': 'hip_L_abduct', 'gear': 1.0, 'ctrl_range': [-1.0, 1.0], 'gain': 10.0, 'dynamics': 'filter', 'time_constant': 0.05},
            'hip_L_extend': {'joint': 'hip_L_extend', 'gear': 1.0, 'ctrl_range': [-1.0, 1.0], 'gain': 40.0, 'dynamics': 'filter', 'time_constant': 0.05},
            'knee_L': {'joint': 'knee_L', 'gear': 1.0, 'ctrl_range': [-1.0, 1.0], 'gain': 30.0, 'dynamics': 'filter', 'time_constant': 0.05},
            'ankle_L': {'joint': 'ankle_L', 'gear': 1.0, 'ctrl_range': [-1.0, 1.0], 'gain': 20.0, 'dynamics': 'filter', 'time_constant': 0.05},
            'toe_L': {'joint': 'toe_L', 'gear': 1.0, 'ctrl_range': [-1.0, 1.0], 'gain': 2.0, 'dynamics': 'filter', 'time_constant': 0.05},
            'hip_R_supinate': {'joint': 'hip_R_supinate', 'gear': 1.0, 'ctrl_range': [-1.0, 1.0], 'gain': 10.0, 'dynamics': 'filter', 'time_constant': 0.05},
            'hip_R_abduct': {'joint': 'hip_R_abduct', 'gear': 1.0, 'ctrl_range': [-1.0, 1.0], 'gain': 10.0, 'dynamics': 'filter', 'time_constant': 0.05},
            'hip_R_extend': {'joint': 'hip_R_extend', 'gear': 1.0, 'ctrl_range': [-1.0, 1.0], 'gain': 40.0, 'dynamics': 'filter', 'time_constant': 0.05},
            'knee_R': {'joint': 'knee_R', 'gear': 1.0, 'ctrl_range': [-1.0, 1.0], 'gain': 30.0, 'dynamics': 'filter', 'time_constant': 0.05},
            'ankle_R': {'joint': 'ankle_R', 'gear': 1.0, 'ctrl_range': [-1.0, 1.0], 'gain': 20.0, 'dynamics': 'filter', 'time_constant': 0.05},
            'toe_R': {'joint': 'toe_R', 'gear': 1.0, 'ctrl_range': [-1.0, 1.0], 'gain': 2.0, 'dynamics': 'filter', 'time_constant': 0.05},
            'atlas': {'joint': 'atlas', 'gear': 1.0, 'ctrl_range': [-1.0, 1.0], 'gain': 10.0, 'dynamics': 'filter', 'time_constant': 0.05},
            'mandible': {'joint': 'mandible', 'gear': 1.0, 'ctrl_range': [-1.0, 1.0], 'gain': 3.0, 'dynamics': 'filter', 'time_constant': 0.05},
            'scapula_L_supinate': {'joint': 'scapula_L_supinate', 'gear': 1.0, 'ctrl_range': [-1.0, 1.0], 'gain': 30.0, 'dynamics': 'filter', 'time_constant': 0.05},
            'scapula_L_abduct': {'joint': 'scapula_L_abduct', 'gear': 1.0, 'ctrl_range': [-1.0, 1.0], 'gain': 30.0, 'dynamics': 'filter', 'time_constant': 0.05},
            'scapula_L_extend': {'joint': 'scapula_L_extend', 'gear': 1.0, 'ctrl_range': [-1.0, 1.0], 'gain': 30.0, 'dynamics': 'filter', 'time_constant': 0.05},
            'shoulder_L_supinate': {'joint': 'shoulder_L_supinate', 'gear': 1.0, 'ctrl_range': [-1.0, 1.0], 'gain': 30.0, 'dynamics': 'filter', 'time_constant': 0.05},
            'shoulder_L_extend': {'joint': 'shoulder_L_extend', 'gear': 1.0, 'ctrl_range': [-1.0, 1.0], 'gain': 30.0, 'dynamics': 'filter', 'time_constant': 0.05},
            'elbow_L': {'joint': 'elbow_L', 'gear': 1.0, 'ctrl_range': [-1.0, 1.0], 'gain': 20.0, 'dynamics': 'filter', 'time_constant': 0.05},
            'wrist_L': {'joint': 'wrist_L', 'gear': 1.0, 'ctrl_range': [-1.0, 1.0], 'gain': 10.0, 'dynamics': 'filter', 'time_constant': 0.05},
            'finger_L': {'joint': 'finger_L', 'gear': 1.0, 'ctrl_range': [-1.0, 1.0], 'gain': 2.0, 'dynamics': 'filter', 'time_constant': 0.05},
            'scapula_R_supinate': {'joint': 'scapula_R_supinate', 'gear': 1.0, 'ctrl_range': [-1.0, 1.0], 'gain': 30.0, 'dynamics': 'filter', 'time_constant': 0.05},
            'scapula_R_abduct': {'joint': 'scapula_R_abduct', 'gear': 1.0, 'ctrl_range': [-1.0, 1.0], 'gain': 30.0, 'dynamics': 'filter', 'time_constant': 0.05},
            'scapula_R_extend': {'joint': 'scapula_R_extend', 'gear': 1.0, 'ctrl_range': [-1.0, 1.0], 'gain': 30.0, 'dynamics': 'filter', 'time_constant': 0.05},
            'shoulder_R_supinate': {'joint': 'shoulder_R_supinate', 'gear': 1.0, 'ctrl_range': [-1.0, 1.0], 'gain': 30.0, 'dynamics': 'filter', 'time_constant': 0.05},
            'shoulder_R_extend': {'joint': 'shoulder_R_extend', 'gear': 1.0, 'ctrl_range': [-1.0, 1.0], 'gain': 30.0, 'dynamics': 'filter', 'time_constant': 0.05},
            'elbow_R': {'joint': 'elbow_R', 'gear': 1.0, 'ctrl_range': [-1.0, 1.0], 'gain': 20.0, 'dynamics': 'filter', 'time_constant': 0.05},
            'wrist_R': {'joint': 'wrist_R', 'gear': 1.0, 'ctrl_range': [-1.0, 1.0], 'gain': 10.0, 'dynamics': 'filter', 'time_constant': 0.05},
            'finger_R': {'joint': 'finger_R', 'gear': 1.0, 'ctrl_range': [-1.0, 1.0], 'gain': 2.0, 'dynamics': 'filter', 'time_constant': 0.05},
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
