# Safety scene (b): a person stands at the robot's front left behind a low crate. Only the
# left camera sees the person (the right camera's field of view ends short of it, the rear
# scanner faces away and the crate blocks the front scanner's plane); the crate also hides the
# person's lower legs from the left camera. A pillar stands free in the right camera's view.
duration: 1.0
seed: 2
floor: true
static:
  - {type: box, name: crate, size: [0.3, 0.8, 0.6], pose: {xyz: [1.25, 0.8, 0.3]}}
  - {type: cylinder, name: pillar, radius: 0.15, length: 2.0, pose: {xyz: [1.6, -0.9, 1.0]}}
  - {type: sphere, name: ball, radius: 0.2, pose: {xyz: [1.3, -0.3, 0.2]}}
people:
  - name: behind_crate
    waypoints: [[0.0, 1.75, 0.95, -2.6]]
robot:
  joints:
    keyframes:
      - [0.0, {lwr_joint_1: 0.3, lwr_joint_2: 0.5, lwr_joint_4: -1.3, lwr_joint_6: 0.6}]
      - [1.5, {lwr_joint_1: 0.9, lwr_joint_2: 0.8, lwr_joint_4: -1.0, lwr_joint_6: 0.4}]
noise:
  enabled: false
