# The built-in scene (SPEC §2, paper §5): the platform drives 1 m toward a human coworker
# (t = 0–2.5 s) while a second person crosses in front of it; then, while the arm works, the
# coworker walks up on the robot's left and reaches out for it. Several static obstacles stand
# behind the robot's start: they stay in the world, so in B they recede as it drives.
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
  # Behind the robot's start (x < 0 in W): a cabinet, a pallet of boxes, a pillar and a shelf.
  # The paper's layout moved 0.3 m toward the robot's start: 0.8 m behind the platform at t = 0,
  # 1.8 m after the drive (B = W shifted 1 m along x), partly leaving the map box.
  - {type: box, name: cabinet, size: [0.6, 0.8, 1.0], pose: {xyz: [-1.7, 0.7, 0.5]}}
  - {type: box, name: pallet, size: [1.0, 0.6, 0.8], pose: {xyz: [-1.6, -1.2, 0.4], rpy: [0.0, 0.0, 0.3]}}
  - {type: cylinder, name: pillar, radius: 0.2, length: 2.0, pose: {xyz: [-2.1, -0.2, 1.0]}}
  - {type: box, name: shelf, size: [0.4, 1.2, 1.8], pose: {xyz: [-2.5, 1.8, 0.9]}}

people:
  - name: worker
    # The coworker the robot drives to: comes from the front left, walks up beside the robot's
    # left front corner (where it stops after its drive), turns towards it and reaches for the arm.
    waypoints:
      - [0.0, 4.5, 2.6, -2.5]
      - [4.0, 2.0, 1.1, -1.5708]
      - [10.0, 2.0, 1.1, -1.5708]
    reach: {t_start: 5.0, t_end: 9.0, target: [1.75, 0.45, 1.05]}
  - name: passer_by
    # Crosses the platform's path from right to left, 1.5–2 m ahead of it, during the drive.
    waypoints:
      - [0.0, 3.0, -3.0, 1.5708]
      - [4.0, 3.0, 3.0, 1.5708]
      - [10.0, 3.0, 3.0, 1.5708]

robot:
  # The drive toward the coworker: 1 m along x in 2.5 s (peak (π/2)·1/2.5 = 0.63 m/s, limit 1 m/s).
  platform:
    - [0.0, 0.0, 0.0, 0.0]
    - [2.5, 1.0, 0.0, 0.0]
    - [10.0, 1.0, 0.0, 0.0]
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
