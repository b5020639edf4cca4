# The built-in scene (SPEC §2, paper §5): while the arm works, a person walks up on the
# robot's left and reaches out for it; several static obstacles stand behind the robot.
#
# Scene file format (units: m, s, rad; poses {xyz, rpy} as in URDF, R = Rz·Ry·Rx):
#   setup: FILE             setup file, relative to this file (default: the built-in setup)
#   duration: S             seconds simulated (required)
#   seed: N                 noise seed (default 0)
#   depth_encoding: 32FC1   32FC1 [m] | 16UC1 [mm]
#   floor: true             render the floor plane z = 0 (label floor)
#   joint_rate: 100         Hz of sensor_msgs/JointState
#   static: [{type: box|cylinder|sphere|mesh, name, pose, dark,
#             size: [sx, sy, sz] | radius, length (cylinder, axis z) | radius | file, scale}]
#   people: [{name, waypoints: [[t, x, y, yaw], ...], reach: {t_start, t_end, target: [x, y, z],
#             arm: left|right}, dark_clothing: false, height: 1.75}]
#   robot: {joints: {keyframes: [[t, {joint: value}], ...],
#                    sinusoids: {joint: {amplitude, period, phase, offset}}},
#           platform: [[t, x, y, yaw], ...]}
#   noise: {enabled: true, depth_camera: {baseline, focal, disparity_sigma, disparity_step, grazing_angle},
#           laser: {sigma}, lidar: {sigma}}
# The world frame is the robot's base frame B at t = 0: x forward, y left, z up, floor z = 0.
# Keyframes are blended smoothly (zero velocity at each keyframe, peak (π/2)·Δ/Δt); people
# walk in straight lines between waypoints, facing `yaw` (interpolated).
duration: 10.0
seed: 0
depth_encoding: 32FC1

static:
  # Behind the robot (x < 0): a cabinet, a pallet of boxes, a pillar and a shelf.
  - {type: box, name: cabinet, size: [0.6, 0.8, 1.0], pose: {xyz: [-2.0, 0.7, 0.5]}}
  - {type: box, name: pallet, size: [1.0, 0.6, 0.8], pose: {xyz: [-1.9, -1.2, 0.4], rpy: [0.0, 0.0, 0.3]}}
  - {type: cylinder, name: pillar, radius: 0.2, length: 2.0, pose: {xyz: [-2.4, -0.2, 1.0]}}
  - {type: box, name: shelf, size: [0.4, 1.2, 1.8], pose: {xyz: [-2.8, 1.8, 0.9]}}

people:
  - name: worker
    # Comes from the front left, walks up beside the robot's left front corner, turns
    # towards it and reaches for the arm.
    waypoints:
      - [0.0, 3.5, 2.6, -2.5]
      - [4.0, 1.0, 1.1, -1.5708]
      - [10.0, 1.0, 1.1, -1.5708]
    reach: {t_start: 5.0, t_end: 9.0, target: [0.75, 0.45, 1.05]}

robot:
  joints:
    # A pick-and-place-like motion of the LWR arm, well within its joint velocity limits
    # (peak 0.88 rad/s on joint 1, limit 1.92 rad/s).
    keyframes:
      - [0.0, {lwr_joint_1: 0.0, lwr_joint_2: 0.4, lwr_joint_3: 0.0, lwr_joint_4: -1.2, lwr_joint_5: 0.0, lwr_joint_6: 0.8, lwr_joint_7: 0.0}]
      - [2.5, {lwr_joint_1: 0.8, lwr_joint_2: 0.7, lwr_joint_4: -1.0, lwr_joint_6: 0.6}]
      - [5.0, {lwr_joint_1: -0.6, lwr_joint_2: 0.5, lwr_joint_3: 0.4, lwr_joint_4: -1.5, lwr_joint_6: 1.0, lwr_joint_7: 1.0}]
      - [7.5, {lwr_joint_1: 0.3, lwr_joint_2: 0.9, lwr_joint_3: 0.0, lwr_joint_4: -0.8, lwr_joint_6: 0.4, lwr_joint_7: 0.0}]
      - [10.0, {lwr_joint_1: 0.0, lwr_joint_2: 0.4, lwr_joint_3: 0.0, lwr_joint_4: -1.2, lwr_joint_6: 0.8, lwr_joint_7: 0.0}]

noise:
  enabled: true
  depth_camera:
    baseline: 0.075        # Kinect v1 projector–camera baseline
    focal: 580.0           # px, IR camera at 640×480
    disparity_sigma: 0.06  # px; with the 1/8 px step σ_z ≈ 1.6e-3·z² (the setup assumes 2.9e-3·z²)
    disparity_step: 0.125  # px
    grazing_angle: 75.0    # degrees: steeper surfaces return nothing
  laser: {sigma: 0.01}     # m, S300-class
