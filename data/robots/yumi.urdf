<?xml version="1.0"?>
<!--
  ABB YuMi IRB 14000 kinematic model for clearview, written from shared/reference/yumi-kinematics.md
  (public yumi_description numbers with the corrected elbow origin of chain joint 4: -0.0405 0 0.07867).

  Frames: base = yumi_body. Each arm is the chain yumi_link_1..7 in chain order; the ABB axis of each chain joint
  is named in the comment above it (chain order = ABB axes 1 2 7 3 4 5 6). Every joint rotates about its local z.
  Limits are the figures usually quoted from ABB's datasheet. URDF holds no acceleration limits: they live in the
  companion yumi.ini. Effort is not modelled (0).

  Camera (right arm): yumi_camera_r is the optical frame of a small USB webcam (e.g. Microsoft LifeCam, 640x480)
  clamped to the right gripper housing beside the fingers: eMc = translation (0.045, 0, 0.030) m from tool0,
  rotation identity (optical axis z_c along the flange axis, x_c along tool0 x). Replace it with your own
  hand-eye calibration (for example from ViSP's vpHandEyeCalibration) when you mount a real camera.
-->
<robot name="abb_yumi_irb14000">
  <link name="yumi_body"/>

  <!-- ===== right arm (camera arm by default) ===== -->
  <link name="yumi_link_1_r"/>
  <!-- chain joint 1 = ABB axis 1; limits -168.5 .. 168.5 deg, 180 deg/s -->
  <joint name="yumi_joint_1_r" type="revolute">
    <parent link="yumi_body"/>
    <child link="yumi_link_1_r"/>
    <origin xyz="0.05355 -0.0725 0.41492" rpy="-0.9795 -0.5682 -2.3155"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.940879790" upper="2.940879790" velocity="3.141592654" effort="0"/>
  </joint>
  <link name="yumi_link_2_r"/>
  <!-- chain joint 2 = ABB axis 2; limits -143.5 .. 43.5 deg, 180 deg/s -->
  <joint name="yumi_joint_2_r" type="revolute">
    <parent link="yumi_link_1_r"/>
    <child link="yumi_link_2_r"/>
    <origin xyz="0.03 0 0.1" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.504547477" upper="0.759218225" velocity="3.141592654" effort="0"/>
  </joint>
  <link name="yumi_link_3_r"/>
  <!-- chain joint 3 = ABB axis 7; limits -168.5 .. 168.5 deg, 180 deg/s -->
  <joint name="yumi_joint_7_r" type="revolute">
    <parent link="yumi_link_2_r"/>
    <child link="yumi_link_3_r"/>
    <origin xyz="-0.03 0.17283 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.940879790" upper="2.940879790" velocity="3.141592654" effort="0"/>
  </joint>
  <link name="yumi_link_4_r"/>
  <!-- chain joint 4 = ABB axis 3; limits -123.5 .. 80 deg, 180 deg/s -->
  <joint name="yumi_joint_3_r" type="revolute">
    <parent link="yumi_link_3_r"/>
    <child link="yumi_link_4_r"/>
    <origin xyz="-0.0405 0 0.07867" rpy="1.5707963267948966 -1.5707963267948966 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.155481626" upper="1.396263402" velocity="3.141592654" effort="0"/>
  </joint>
  <link name="yumi_link_5_r"/>
  <!-- chain joint 5 = ABB axis 4; limits -290 .. 290 deg, 400 deg/s -->
  <joint name="yumi_joint_4_r" type="revolute">
    <parent link="yumi_link_4_r"/>
    <child link="yumi_link_5_r"/>
    <origin xyz="0.0405 0.16461 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-5.061454831" upper="5.061454831" velocity="6.981317008" effort="0"/>
  </joint>
  <link name="yumi_link_6_r"/>
  <!-- chain joint 6 = ABB axis 5; limits -88 .. 138 deg, 400 deg/s -->
  <joint name="yumi_joint_5_r" type="revolute">
    <parent link="yumi_link_5_r"/>
    <child link="yumi_link_6_r"/>
    <origin xyz="-0.027 0 0.10039" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.535889742" upper="2.408554368" velocity="6.981317008" effort="0"/>
  </joint>
  <link name="yumi_link_7_r"/>
  <!-- chain joint 7 = ABB axis 6; limits -229 .. 229 deg, 400 deg/s -->
  <joint name="yumi_joint_6_r" type="revolute">
    <parent link="yumi_link_6_r"/>
    <child link="yumi_link_7_r"/>
    <origin xyz="0.027 0.029 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.996803987" upper="3.996803987" velocity="6.981317008" effort="0"/>
  </joint>
  <!-- ABB tool0 (flange): link_7 . Trans(0, 0, 0.007) . Rz(pi) -->
  <link name="yumi_tool0_r"/>
  <joint name="yumi_joint_tool0_r" type="fixed">
    <parent link="yumi_link_7_r"/>
    <child link="yumi_tool0_r"/>
    <origin xyz="0 0 0.007" rpy="0 0 3.141592653589793"/>
  </joint>
  <!-- TCP between the servo gripper fingertips: 0.13 m along tool0 z -->
  <link name="yumi_tcp_r"/>
  <joint name="yumi_joint_tcp_r" type="fixed">
    <parent link="yumi_tool0_r"/>
    <child link="yumi_tcp_r"/>
    <origin xyz="0 0 0.13" rpy="0 0 0"/>
  </joint>
  <!-- eye-in-hand camera on the right gripper: eMc = (0.045, 0, 0.030) m, identity rotation -->
  <link name="yumi_camera_r"/>
  <joint name="yumi_joint_camera_r" type="fixed">
    <parent link="yumi_tool0_r"/>
    <child link="yumi_camera_r"/>
    <origin xyz="0.045 0 0.030" rpy="0 0 0"/>
  </joint>

  <!-- ===== left arm (teleoperated by default) ===== -->
  <link name="yumi_link_1_l"/>
  <!-- chain joint 1 = ABB axis 1; limits -168.5 .. 168.5 deg, 180 deg/s -->
  <joint name="yumi_joint_1_l" type="revolute">
    <parent link="yumi_body"/>
    <child link="yumi_link_1_l"/>
    <origin xyz="0.05355 0.0725 0.41492" rpy="0.9781 -0.5716 2.3180"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.940879790" upper="2.940879790" velocity="3.141592654" effort="0"/>
  </joint>
  <link name="yumi_link_2_l"/>
  <!-- chain joint 2 = ABB axis 2; limits -143.5 .. 43.5 deg, 180 deg/s -->
  <joint name="yumi_joint_2_l" type="revolute">
    <parent link="yumi_link_1_l"/>
    <child link="yumi_link_2_l"/>
    <origin xyz="0.03 0 0.1" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.504547477" upper="0.759218225" velocity="3.141592654" effort="0"/>
  </joint>
  <link name="yumi_link_3_l"/>
  <!-- chain joint 3 = ABB axis 7; limits -168.5 .. 168.5 deg, 180 deg/s -->
  <joint name="yumi_joint_7_l" type="revolute">
    <parent link="yumi_link_2_l"/>
    <child link="yumi_link_3_l"/>
    <origin xyz="-0.03 0.17283 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.940879790" upper="2.940879790" velocity="3.141592654" effort="0"/>
  </joint>
  <link name="yumi_link_4_l"/>
  <!-- chain joint 4 = ABB axis 3; limits -123.5 .. 80 deg, 180 deg/s -->
  <joint name="yumi_joint_3_l" type="revolute">
    <parent link="yumi_link_3_l"/>
    <child link="yumi_link_4_l"/>
    <origin xyz="-0.0405 0 0.07867" rpy="1.5707963267948966 -1.5707963267948966 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.155481626" upper="1.396263402" velocity="3.141592654" effort="0"/>
  </joint>
  <link name="yumi_link_5_l"/>
  <!-- chain joint 5 = ABB axis 4; limits -290 .. 290 deg, 400 deg/s -->
  <joint name="yumi_joint_4_l" type="revolute">
    <parent link="yumi_link_4_l"/>
    <child link="yumi_link_5_l"/>
    <origin xyz="0.0405 0.16461 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-5.061454831" upper="5.061454831" velocity="6.981317008" effort="0"/>
  </joint>
  <link name="yumi_link_6_l"/>
  <!-- chain joint 6 = ABB axis 5; limits -88 .. 138 deg, 400 deg/s -->
  <joint name="yumi_joint_5_l" type="revolute">
    <parent link="yumi_link_5_l"/>
    <child link="yumi_link_6_l"/>
    <origin xyz="-0.027 0 0.10039" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.535889742" upper="2.408554368" velocity="6.981317008" effort="0"/>
  </joint>
  <link name="yumi_link_7_l"/>
  <!-- chain joint 7 = ABB axis 6; limits -229 .. 229 deg, 400 deg/s -->
  <joint name="yumi_joint_6_l" type="revolute">
    <parent link="yumi_link_6_l"/>
    <child link="yumi_link_7_l"/>
    <origin xyz="0.027 0.029 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.996803987" upper="3.996803987" velocity="6.981317008" effort="0"/>
  </joint>
  <!-- ABB tool0 (flange): link_7 . Trans(0, 0, 0.007) . Rz(pi) -->
  <link name="yumi_tool0_l"/>
  <joint name="yumi_joint_tool0_l" type="fixed">
    <parent link="yumi_link_7_l"/>
    <child link="yumi_tool0_l"/>
    <origin xyz="0 0 0.007" rpy="0 0 3.141592653589793"/>
  </joint>
  <!-- TCP between the servo gripper fingertips: 0.13 m along tool0 z -->
  <link name="yumi_tcp_l"/>
  <joint name="yumi_joint_tcp_l" type="fixed">
    <parent link="yumi_tool0_l"/>
    <child link="yumi_tcp_l"/>
    <origin xyz="0 0 0.13" rpy="0 0 0"/>
  </joint>
</robot>
