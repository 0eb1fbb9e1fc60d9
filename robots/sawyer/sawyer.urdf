<?xml version="1.0"?>
<!--
  Rethink Robotics Sawyer, written for Hands-Free from the kinematic facts of the public
  sawyer_description package (joint origins, axes, limits; right_hand as in Rethink's
  sawyer_base.urdf.xacro). tests/robot/test_kinematics.py checks its flange against Rethink's
  URDF (handsfree robots fetch sawyer) to 1e-6 m / 1e-6 rad.
  Visuals are simple shapes in Sawyer's colours; inertials are rough volume estimates, good
  enough for kinematics (they only keep pinocchio/PlaCo's model well formed).
  Frames: base (robot frame R, on top of the pedestal; x forward, z up), right_hand (tool
  flange), right_gripper_tip (the tool point, between the gripper's fingertips).
  Lengths in [m], angles in [rad], velocities in [rad/s], efforts in [N m].
-->
<robot name="sawyer">
  <material name="sawyer_red"><color rgba="0.5 0.1 0.1 1"/></material>
  <material name="sawyer_grey"><color rgba="0.75 0.75 0.75 1"/></material>
  <material name="sawyer_dark"><color rgba="0.2 0.2 0.22 1"/></material>
  <material name="sawyer_screen"><color rgba="0.08 0.12 0.2 1"/></material>

  <link name="base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
  </link>

  <!-- Pedestal under the arm: a column on a wide foot, the top flush with base. -->
  <link name="pedestal">
    <visual>
      <origin xyz="0 0 -0.44" rpy="0 0 0"/>
      <geometry><cylinder radius="0.11" length="0.84"/></geometry>
      <material name="sawyer_dark"/>
    </visual>
    <visual>
      <origin xyz="0 0 -0.89" rpy="0 0 0"/>
      <geometry><box size="0.62 0.62 0.06"/></geometry>
      <material name="sawyer_dark"/>
    </visual>
    <visual>
      <origin xyz="0 0 -0.015" rpy="0 0 0"/>
      <geometry><cylinder radius="0.13" length="0.03"/></geometry>
      <material name="sawyer_grey"/>
    </visual>
    <inertial>
      <origin xyz="0 0 -0.5" rpy="0 0 0"/>
      <mass value="30.0"/>
      <inertia ixx="2.5" ixy="0" ixz="0" iyy="2.5" iyz="0" izz="0.4"/>
    </inertial>
  </link>
  <joint name="pedestal_fixed" type="fixed">
    <parent link="base"/>
    <child link="pedestal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <link name="right_arm_base_link">
    <visual>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <geometry><cylinder radius="0.08" length="0.08"/></geometry>
      <material name="sawyer_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.12" rpy="0 0 0"/>
      <geometry><cylinder radius="0.08" length="0.24"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.0064"/>
    </inertial>
  </link>
  <joint name="right_arm_mount" type="fixed">
    <parent link="base"/>
    <child link="right_arm_base_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <!-- right_l0: the turret column and the shoulder housing. -->
  <link name="right_l0">
    <visual>
      <origin xyz="0 0 0.12" rpy="0 0 0"/>
      <geometry><cylinder radius="0.085" length="0.24"/></geometry>
      <material name="sawyer_red"/>
    </visual>
    <visual>
      <origin xyz="0.081 0 0.237" rpy="0 0 0"/>
      <geometry><sphere radius="0.09"/></geometry>
      <material name="sawyer_red"/>
    </visual>
    <visual>
      <origin xyz="0.081 0.055 0.237" rpy="1.57079632679 0 0"/>
      <geometry><cylinder radius="0.075" length="0.07"/></geometry>
      <material name="sawyer_grey"/>
    </visual>
    <collision>
      <origin xyz="0.081 0 0.237" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0.024 0.01 0.15" rpy="0 0 0"/>
      <mass value="5.3"/>
      <inertia ixx="0.053" ixy="0" ixz="0" iyy="0.057" iyz="0" izz="0.024"/>
    </inertial>
  </link>
  <joint name="right_j0" type="revolute">
    <parent link="right_arm_base_link"/>
    <child link="right_l0"/>
    <origin xyz="0 0 0.08" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0503" upper="3.0503" velocity="1.74" effort="80"/>
  </joint>

  <!-- The head: a screen on a short neck above j0, facing forward; not actuated here. -->
  <link name="head">
    <visual>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.06"/></geometry>
      <material name="sawyer_grey"/>
    </visual>
    <visual>
      <origin xyz="0.02 0 0.13" rpy="0 0.2 0"/>
      <geometry><box size="0.04 0.25 0.17"/></geometry>
      <material name="sawyer_grey"/>
    </visual>
    <visual>
      <origin xyz="0.042 0 0.13" rpy="0 0.2 0"/>
      <geometry><box size="0.004 0.22 0.14"/></geometry>
      <material name="sawyer_screen"/>
    </visual>
    <inertial>
      <origin xyz="0.02 0 0.12" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.011" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.008"/>
    </inertial>
  </link>
  <joint name="head_fixed" type="fixed">
    <parent link="right_l0"/>
    <child link="head"/>
    <origin xyz="0 0 0.2965" rpy="0 0 0"/>
  </joint>

  <link name="right_l1">
    <visual>
      <origin xyz="0 0 0.1225" rpy="0 0 0"/>
      <geometry><sphere radius="0.075"/></geometry>
      <material name="sawyer_red"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.12"/></geometry>
      <material name="sawyer_red"/>
    </visual>
    <visual>
      <origin xyz="0 -0.075 0.1425" rpy="1.57079632679 0 0"/>
      <geometry><cylinder radius="0.062" length="0.03"/></geometry>
      <material name="sawyer_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.1225" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 -0.02 0.1" rpy="0 0 0"/>
      <mass value="4.5"/>
      <inertia ixx="0.022" ixy="0" ixz="0" iyy="0.022" iyz="0" izz="0.012"/>
    </inertial>
  </link>
  <joint name="right_j1" type="revolute">
    <parent link="right_l0"/>
    <child link="right_l1"/>
    <origin xyz="0.081 0.05 0.237" rpy="-1.57079632679 1.57079632679 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.8183" upper="2.2824" velocity="1.328" effort="80"/>
  </joint>

  <link name="right_l2">
    <visual>
      <origin xyz="0 0 0.14" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.35"/></geometry>
      <material name="sawyer_red"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.14" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.35"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0.14" rpy="0 0 0"/>
      <mass value="1.7"/>
      <inertia ixx="0.019" ixy="0" ixz="0" iyy="0.019" iyz="0" izz="0.003"/>
    </inertial>
  </link>
  <joint name="right_j2" type="revolute">
    <parent link="right_l1"/>
    <child link="right_l2"/>
    <origin xyz="0 -0.14 0.1425" rpy="1.57079632679 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0514" upper="3.0514" velocity="1.957" effort="40"/>
  </joint>

  <link name="right_l3">
    <visual>
      <origin xyz="0 -0.01 -0.12" rpy="0 0 0"/>
      <geometry><sphere radius="0.065"/></geometry>
      <material name="sawyer_red"/>
    </visual>
    <visual>
      <origin xyz="0 -0.01 -0.06" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
      <material name="sawyer_red"/>
    </visual>
    <visual>
      <origin xyz="0 0.035 0" rpy="1.57079632679 0 0"/>
      <geometry><cylinder radius="0.058" length="0.02"/></geometry>
      <material name="sawyer_grey"/>
    </visual>
    <collision>
      <origin xyz="0 -0.01 -0.12" rpy="0 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 -0.01 -0.1" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.012" ixy="0" ixz="0" iyy="0.012" iyz="0" izz="0.004"/>
    </inertial>
  </link>
  <joint name="right_j3" type="revolute">
    <parent link="right_l2"/>
    <child link="right_l3"/>
    <origin xyz="0 -0.042 0.26" rpy="-1.57079632679 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0514" upper="3.0514" velocity="1.957" effort="40"/>
  </joint>

  <link name="right_l4">
    <visual>
      <origin xyz="0 0 0.14" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.36"/></geometry>
      <material name="sawyer_red"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.14" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.36"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 0.14" rpy="0 0 0"/>
      <mass value="1.1"/>
      <inertia ixx="0.013" ixy="0" ixz="0" iyy="0.013" iyz="0" izz="0.0011"/>
    </inertial>
  </link>
  <joint name="right_j4" type="revolute">
    <parent link="right_l3"/>
    <child link="right_l4"/>
    <origin xyz="0 -0.125 -0.1265" rpy="1.57079632679 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9842" upper="2.9842" velocity="3.485" effort="9"/>
  </joint>

  <link name="right_l5">
    <visual>
      <origin xyz="0.01 0 0.09" rpy="0 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
      <material name="sawyer_red"/>
    </visual>
    <visual>
      <origin xyz="0 -0.04 0.1053" rpy="1.57079632679 0 0"/>
      <geometry><cylinder radius="0.05" length="0.03"/></geometry>
      <material name="sawyer_grey"/>
    </visual>
    <collision>
      <origin xyz="0.01 0 0.09" rpy="0 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0.01 0 0.09" rpy="0 0 0"/>
      <mass value="1.6"/>
      <inertia ixx="0.0023" ixy="0" ixz="0" iyy="0.0023" iyz="0" izz="0.0023"/>
    </inertial>
  </link>
  <joint name="right_j5" type="revolute">
    <parent link="right_l4"/>
    <child link="right_l5"/>
    <origin xyz="0 0.031 0.275" rpy="-1.57079632679 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9842" upper="2.9842" velocity="3.485" effort="9"/>
  </joint>

  <link name="right_l6">
    <visual>
      <origin xyz="0 0 -0.005" rpy="0 0 0"/>
      <geometry><cylinder radius="0.065" length="0.05"/></geometry>
      <material name="sawyer_grey"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.022" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.004"/></geometry>
      <material name="sawyer_dark"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.005" rpy="0 0 0"/>
      <geometry><cylinder radius="0.065" length="0.05"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 -0.005" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.0004" ixy="0" ixz="0" iyy="0.0004" iyz="0" izz="0.0006"/>
    </inertial>
  </link>
  <joint name="right_j6" type="revolute">
    <parent link="right_l5"/>
    <child link="right_l6"/>
    <origin xyz="0 -0.11 0.1053" rpy="-1.57079632679 -0.17453 3.1416"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.7104" upper="4.7104" velocity="4.545" effort="9"/>
  </joint>

  <!-- Tool flange (Rethink's right_hand). -->
  <link name="right_hand">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/>
    </inertial>
  </link>
  <joint name="right_hand_fixed" type="fixed">
    <parent link="right_l6"/>
    <child link="right_hand"/>
    <origin xyz="0 0 0.0245" rpy="0 0 1.570796"/>
  </joint>

  <!-- Rethink electric gripper on the flange (placement as robosuite 1.5.2 mounts it):
       connector plate and gripper body as simple shapes; the page adds the fingers
       (robots/sawyer/display.yaml) and Rethink's meshes when they are fetched. -->
  <link name="right_gripper_base">
    <visual>
      <origin xyz="0 0 0.0103" rpy="0 0 0"/>
      <geometry><cylinder radius="0.038" length="0.0296"/></geometry>
      <material name="sawyer_dark"/>
    </visual>
    <visual>
      <origin xyz="0.0086 0 0.0436" rpy="0 0 0"/>
      <geometry><box size="0.066 0.1055 0.0534"/></geometry>
      <material name="sawyer_grey"/>
    </visual>
    <inertial>
      <origin xyz="0 0 0.04" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0003" iyz="0" izz="0.0003"/>
    </inertial>
  </link>
  <joint name="right_gripper_base_fixed" type="fixed">
    <parent link="right_hand"/>
    <child link="right_gripper_base"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <!-- Tool point: between the fingertips (robosuite's grip site); the frame teleoperation
       moves, its +z pointing out of the gripper like the flange's. -->
  <link name="right_gripper_tip">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-7" ixy="0" ixz="0" iyy="1e-7" iyz="0" izz="1e-7"/>
    </inertial>
  </link>
  <joint name="right_gripper_tip_fixed" type="fixed">
    <parent link="right_gripper_base"/>
    <child link="right_gripper_tip"/>
    <origin xyz="0 0 0.109" rpy="0 0 0"/>
  </joint>
</robot>
