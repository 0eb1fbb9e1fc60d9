# How the page draws the Sawyer. Kinematics always come from sawyer.urdf; this adds the
# gripper's two fingers (display only: prismatic along the gripper's y, open or closed with
# the pinch gripper state) and, when Rethink's meshes are there (handsfree robots fetch
# sawyer, or the packages on ROS_PACKAGE_PATH), puts them in place of the simple shapes.
# Lengths in [m], angles in [rad], colours RGBA in [0, 1]. The gripper's parts are placed
# as robosuite 1.5.2 mounts Rethink's electric gripper (rethink_gripper.xml).
description: sawyer
colours:
  red: [0.5, 0.1, 0.1, 1.0]
  grey: [0.75, 0.75, 0.75, 1.0]
  dark: [0.2, 0.2, 0.22, 1.0]
  black: [0.05, 0.05, 0.05, 1.0]
meshes:
  right_arm_base_link: [{mesh: package://sawyer_description/meshes/base.stl, colour: red}]
  right_l0: [{mesh: package://sawyer_description/meshes/l0.stl, colour: red}]
  right_l1: [{mesh: package://sawyer_description/meshes/l1.stl, colour: red}]
  right_l2: [{mesh: package://sawyer_description/meshes/l2.stl, colour: red}]
  right_l3: [{mesh: package://sawyer_description/meshes/l3.stl, colour: red}]
  right_l4: [{mesh: package://sawyer_description/meshes/l4.stl, colour: red}]
  right_l5: [{mesh: package://sawyer_description/meshes/l5.stl, colour: red}]
  right_l6: [{mesh: package://sawyer_description/meshes/l6.stl, colour: red}]
  pedestal: [{mesh: package://rethink_mount/meshes/pedestal.stl, colour: dark}]
  right_gripper_base:
    - {mesh: package://rethink_gripper/meshes/connector_plate.stl, xyz: [0, 0, 0.0018],
       colour: dark}
    - {mesh: package://rethink_gripper/meshes/electric_gripper_base.stl, xyz: [0, 0, 0.0194],
       colour: grey}
fingers:
  parent: right_gripper_base
  axis: [0, 1, 0]
  list:
    - name: right_gripper_l_finger
      xyz: [0, 0.01, 0.0444]
      open_m: 0.020833
      closed_m: -0.0115
      mesh: {mesh: package://rethink_gripper/meshes/standard_narrow.stl, rpy: [0, 0, 3.14159265359],
             colour: black}
      shape: {box: [0.01, 0.0135, 0.075], xyz: [0, 0.01725, 0.04], colour: black}
      tip:
        xyz: [0, 0.01725, 0.075]
        mesh: {mesh: package://rethink_gripper/meshes/half_round_tip.stl,
               rpy: [0, 0, 3.14159265359], colour: black}
        shape: {box: [0.008, 0.008, 0.037], xyz: [0, -0.0045, -0.015], colour: black}
    - name: right_gripper_r_finger
      xyz: [0, -0.01, 0.0444]
      open_m: -0.020833
      closed_m: 0.0115
      mesh: {mesh: package://rethink_gripper/meshes/standard_narrow.stl, colour: black}
      shape: {box: [0.01, 0.0135, 0.075], xyz: [0, -0.01725, 0.04], colour: black}
      tip:
        xyz: [0, -0.01725, 0.075]
        mesh: {mesh: package://rethink_gripper/meshes/half_round_tip.stl, colour: black}
        shape: {box: [0.008, 0.008, 0.037], xyz: [0, 0.0045, -0.015], colour: black}
