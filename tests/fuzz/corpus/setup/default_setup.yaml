# The built-in setup (SPEC §2): the paper's mobile manipulator (Fetzner et al., ISR/ROBOTIK 2014,
# §3.4). Frame B = base_link: origin on the floor at the centre of the platform, x forward,
# y left, z up. Platform footprint 1.2 m (x) × 0.7 m (y), top at 0.6 m; the 7-DoF arm
# (KUKA LWR 4 class, lwr_link_0..7, ~1.1 m reach) stands at the front of the platform top.
# Units: m, s, Hz; `fov`/`angle` in degrees (data-sheet style), `pose.rpy` in radians (URDF).
robot:
  urdf: robots/omni_lwr.urdf
  package_paths: {}
  base_frame: base_link
  platform:
    # Omnidirectional platform of the paper's class (KUKA omniRob: ~1 m/s); the yaw rate is
    # what such a base reaches in practice. Deliberately not lower: the close range grows with it.
    max_velocity: {x: 1.0, y: 1.0, yaw: 1.5}   # m/s, m/s, rad/s
  joint_velocity: {}         # the URDF carries the LWR 4's joint velocity limits
  # Self-filter inflation: a Kinect's 3σ at the far end of the arm (~2.5 m) is ~5 cm, so a
  # smaller padding would leave the robot's own noisy surface points as obstacles at distance 0.
  padding: 0.05
  sample_spacing: 0.05       # gives well over the paper's 462 sample points on this robot
close_range:
  horizon: 0.5               # s (paper §4.1)
  resolution: 0.10           # m (paper §5)
  # Holds the close range: arm base ~0.35 m ahead of B + 1.1 m reach + 0.5 s × 1 m/s of
  # platform travel (and the yaw sweep) stays within ±2.5 m; the arm cannot rise above ~1.8 m.
  bounds: {min: [-2.5, -2.5, 0.0], max: [2.5, 2.5, 2.2]}
sensors:
  # Two Kinect-class depth cameras high on masts (1.9 m) at the platform's rear corners, each
  # looking forward over the platform at (1.2, ±0.6, 0.8): 31.8° down and 9.7° outward, image rows
  # level. Together they see the arm's workspace above the front of the platform (its centre
  # line from both), and each sees a person standing beside the robot on its own side.
  # `pose` is the optical frame (z along the view, x right, y down) in base_link.
  - name: kinect_left
    type: depth_camera
    frame: base_link
    pose: {xyz: [-0.55, 0.30, 1.90], rpy: [-2.1255, 0.0, -1.4010]}
    width: 640
    height: 480
    fov: {horizontal: 57.0, vertical: 43.0}
    range: {min: 0.6, max: 7.0}
    topic: /kinect_left/depth/image_raw
    invalid: unknown         # a Kinect returns nothing on dark, absorbing clothing: proves nothing
    noise: {sigma: [0.0, 0.0, 0.0029], k: 3.0}   # σ = 0.0029·z² (structured-light disparity noise)
    rate: 15.0               # Hz (paper §5)
    timeout: 0.2             # s: three frame periods
  - name: kinect_right
    type: depth_camera
    frame: base_link
    pose: {xyz: [-0.55, -0.30, 1.90], rpy: [-2.1255, 0.0, -1.7406]}
    width: 640
    height: 480
    fov: {horizontal: 57.0, vertical: 43.0}
    range: {min: 0.6, max: 7.0}
    topic: /kinect_right/depth/image_raw
    invalid: unknown
    noise: {sigma: [0.0, 0.0, 0.0029], k: 3.0}
    rate: 15.0
    timeout: 0.2
  # Two SICK S300-class safety laser scanners at diagonally opposite corners of the platform,
  # 0.15 m above the floor, each in its corner's chamfer cut-out (origin on the footprint's corner,
  # ~6 cm outside the chamfer face) and facing 45° outward: its 270° runs from along one face to
  # along the other, so the front-left one covers the front and the left side, the rear-right one
  # the rear and the right side; together they see all round. Laser frame: x forward, z up.
  - name: laser_front_left
    type: laser_scanner
    frame: base_link
    pose: {xyz: [0.60, 0.35, 0.15], rpy: [0.0, 0.0, 0.7854]}
    angle: {min: -135.0, max: 135.0, increment: 0.5}   # 541 beams
    # 8 m is the S300's warning-field range (it scans to ~30 m); no box corner is farther than ~4.7 m.
    range: {min: 0.05, max: 8.0}
    topic: /laser_front_left/scan
    invalid: free            # a safety scanner's no-return means nothing within range
    noise: {sigma: 0.02, k: 3.0}   # σ = 2 cm, constant over range
    rate: 12.5               # Hz (paper §5)
    timeout: 0.24            # s: three scan periods
  - name: laser_rear_right
    type: laser_scanner
    frame: base_link
    pose: {xyz: [-0.60, -0.35, 0.15], rpy: [0.0, 0.0, -2.3562]}
    angle: {min: -135.0, max: 135.0, increment: 0.5}
    range: {min: 0.05, max: 8.0}
    topic: /laser_rear_right/scan
    invalid: free
    noise: {sigma: 0.02, k: 3.0}
    rate: 12.5
    timeout: 0.24
floor: {z: 0.0, margin: 0.05}
fusion:
  free_space: strict
separation:                  # ISO/TS 15066 / ISO 13855 defaults
  human_speed: 1.6           # m/s; also the data-age margin: anything may have moved 1.6 m/s × a_i
  reaction_time: 0.1         # s
  stopping_time: 0.3         # s
  unseen: ignore             # the paper's rule: only O(t) drives the speed factor
topics:
  joint_states: /joint_states
  # The platform's odometry places each aged sensor frame in the current B (SPEC §1.10). Without
  # it, the platform's possible motion (1.41 m/s + 1.5 rad/s × 3.5 m) × data age is added to the
  # margin: about 0.5 m for a 67 ms old Kinect frame, which stops the robot most of the time.
  odometry: /odom
