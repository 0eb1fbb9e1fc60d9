# Rethink Robotics Sawyer for Hands-Free. Lengths in [m], angles in [rad],
# velocities in [rad/s], accelerations in [rad/s^2], speeds in [m/s].
# The robot frame R is the URDF's root link `base` (on top of the pedestal): x forward,
# y to the robot's left, z up.
name: sawyer
urdf: sawyer.urdf
tool_frame: right_gripper_tip   # between the gripper's fingertips; +z points out of the tool
joint_names: [right_j0, right_j1, right_j2, right_j3, right_j4, right_j5, right_j6]
# Ready pose: the tool point (between the fingertips) 0.10 m in front of the centre of W,
# pointing into the pane.
home_q: [-0.2452, -0.9458, -0.2308, 2.2617, -0.4375, -1.3839, 3.3161]
# The URDF's joint speed limits (sawyer_description).
velocity_limits: [1.74, 1.328, 1.957, 1.957, 3.485, 3.485, 4.545]
# Sawyer publishes no acceleration limits; these are conservative choices for teleoperation.
acceleration_limits: [3.0, 3.0, 4.0, 4.0, 6.0, 6.0, 8.0]
# Cartesian speed cap of the tool point: 250 mm/s, the reduced speed of ISO 10218-1.
tool_speed_limit: 0.25
# Default robot workspace W: a vertical 0.45 m wide x 0.70 m high pane 0.70 m in front of
# the robot, centred left-right. W's frame (expressed in R):
#   origin  the pane's lower corner on the robot's left (as seen from the robot)
#   x_W     horizontal, toward the robot's right (-y of R), 0.45 m
#   y_W     vertical, up (+z of R), 0.70 m
#   z_W     = x_W x y_W, the pane's normal, pointing back toward the robot (-x of R)
# A target's z_W is its stand-off from the pane on the robot's side.
workspace:
  origin_m: [0.70, 0.225, -0.10]
  x_axis: [0.0, -1.0, 0.0]
  y_axis: [0.0, 0.0, 1.0]
  size_m: [0.45, 0.70]
  normal_range_m: [0.0, 0.20]   # allowed stand-off from the pane (never through it)
  margin_m: 0.01                # allowed overshoot of the edges before clipping
