robot:
  urdf: robots/omni_lwr.urdf
  base_frame: base_link
  platform: {max_velocity: {x: 1.0, y: 1.0, yaw: 1.5}}
  padding: 0.05
close_range:
  horizon: 0.2
  resolution: 0.1
  bounds: {min: [-2.5, -2.5, 0.0], max: [2.5, 2.5, 2.2]}
sensors:
  - name: cam
    type: depth_camera
    frame: base_link
    pose: {xyz: [-0.55, 0.0, 1.9], rpy: [-2.1255, 0.0, -1.5708]}
    width: 64
    height: 48
    fov: {horizontal: 57.0, vertical: 43.0}
    range: {min: 0.6, max: 7.0}
    topic: /cam/depth/image_raw
    invalid: unknown
    timeout: 0.25
  - name: laser
    type: laser_scanner
    frame: base_link
    pose: {xyz: [0.6, 0.35, 0.15], rpy: [0.0, 0.0, 0.7854]}
    angle: {min: -135.0, max: 135.0, increment: 1.0}
    range: {min: 0.05, max: 8.0}
    topic: /laser/scan
    invalid: free
    timeout: 0.25
  - name: lidar
    type: lidar
    frame: base_link
    pose: {xyz: [-0.5, 0.0, 0.8], rpy: [0.0, 0.0, 0.0]}
    angle: {min: -180.0, max: 170.0, increment: 10.0}
    elevation: {min: -10.0, max: 10.0, increment: 10.0}
    range: {min: 0.2, max: 10.0}
    topic: /lidar/points
    invalid: free
    timeout: 0.25
floor: {z: 0.0, margin: 0.05}
topics:
  joint_states: /joint_states
