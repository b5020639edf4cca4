# Safety scene: the built-in default scene (python/closerange/data/default_scene.yaml) from
# t = 4.5 s to 5.5 s, every time shifted by −4.5 s: the worker has arrived beside the robot's
# left front corner and starts reaching for the arm at t = 0.5 while the arm works; the static
# obstacles stand behind the robot. Noise as in the default scene (tests switch it off for the
# exact checks). lwr_joint_5 is given at the last keyframe too (the default scene names it only
# once, which the simulator's speed check does not accept).
duration: 1.0
seed: 0
depth_encoding: 32FC1
static:
  - {type: box, name: cabinet, size: [0.6, 0.8, 1.0], pose: {xyz: [-2.0, 0.7, 0.5]}}
  - {type: box, name: pallet, size: [1.0, 0.6, 0.8], pose: {xyz: [-1.9, -1.2, 0.4], rpy: [0.0, 0.0, 0.3]}}
  - {type: cylinder, name: pillar, radius: 0.2, length: 2.0, pose: {xyz: [-2.4, -0.2, 1.0]}}
  - {type: box, name: shelf, size: [0.4, 1.2, 1.8], pose: {xyz: [-2.8, 1.8, 0.9]}}
people:
  - name: worker
    waypoints:
      - [-4.5, 3.5, 2.6, -2.5]
      - [-0.5, 1.0, 1.1, -1.5708]
      - [5.5, 1.0, 1.1, -1.5708]
    reach: {t_start: 0.5, t_end: 4.5, target: [0.75, 0.45, 1.05]}
robot:
  joints:
    keyframes:
      - [-4.5, {lwr_joint_1: 0.0, lwr_joint_2: 0.4, lwr_joint_3: 0.0, lwr_joint_4: -1.2, lwr_joint_5: 0.0, lwr_joint_6: 0.8, lwr_joint_7: 0.0}]
      - [-2.0, {lwr_joint_1: 0.8, lwr_joint_2: 0.7, lwr_joint_4: -1.0, lwr_joint_6: 0.6}]
      - [0.5, {lwr_joint_1: -0.6, lwr_joint_2: 0.5, lwr_joint_3: 0.4, lwr_joint_4: -1.5, lwr_joint_6: 1.0, lwr_joint_7: 1.0}]
      - [3.0, {lwr_joint_1: 0.3, lwr_joint_2: 0.9, lwr_joint_3: 0.0, lwr_joint_4: -0.8, lwr_joint_6: 0.4, lwr_joint_7: 0.0}]
      - [5.5, {lwr_joint_1: 0.0, lwr_joint_2: 0.4, lwr_joint_3: 0.0, lwr_joint_4: -1.2, lwr_joint_5: 0.0, lwr_joint_6: 0.8, lwr_joint_7: 0.0}]
noise:
  enabled: true
  depth_camera:
    baseline: 0.075
    focal: 580.0
    disparity_sigma: 0.06
    disparity_step: 0.125
    grazing_angle: 75.0
  laser: {sigma: 0.01}
