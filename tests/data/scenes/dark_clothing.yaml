# Safety scene (c): a person in dark clothing (torso, arms and legs return no depth to the
# cameras; only the head does) stands at the robot's front and reaches for the arm. The
# cameras' `invalid: unknown` policy must keep every voxel of that person out of the free space.
duration: 1.0
seed: 3
floor: true
people:
  - name: dark
    waypoints: [[0.0, 1.5, 0.1, 3.1416]]
    reach: {t_start: -2.0, t_end: 10.0, target: [0.95, 0.1, 1.1], arm: left}
    dark_clothing: true
robot:
  joints:
    sinusoids:
      lwr_joint_1: {amplitude: 0.3, period: 2.0, offset: -0.2}
      lwr_joint_2: {amplitude: 0.1, period: 1.5, offset: 0.6}
      lwr_joint_4: {amplitude: 0.2, period: 2.0, offset: -1.2}
noise:
  enabled: false
