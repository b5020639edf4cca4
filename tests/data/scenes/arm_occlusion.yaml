# Safety scene (a): a person stands in front of the robot, on the platform's centre line,
# reaching towards the arm; the arm, leaning forward between the cameras and the person,
# hides part of the person from the left camera (13–17 % of the person's pixels, measured by
# rendering without the robot) while the right camera sees it (under 0.2 % hidden).
# Format: python/closerange/data/default_scene.yaml. The person holds still (the reach
# is under way before t = 0), so the ground truth is the same at every sensor's capture time.
duration: 1.0
seed: 1
floor: true
people:
  - name: facing
    waypoints: [[0.0, 1.55, -0.05, 3.1416]]
    reach: {t_start: -2.0, t_end: 10.0, target: [1.0, 0.05, 1.15], arm: right}
robot:
  joints:
    sinusoids:
      lwr_joint_1: {amplitude: 0.25, period: 3.0, offset: 0.1}
      lwr_joint_2: {amplitude: 0.15, period: 2.0, offset: -0.9}
      lwr_joint_4: {amplitude: 0.2, period: 2.5, offset: 1.0}
noise:
  enabled: false
