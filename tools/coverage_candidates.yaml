sensors:                 # candidate mounts: sensors as in a setup's `sensors` (SPEC §3.1)
  - name: head_cam       # a whole sensor entry; `topic` may be left out (/coverage/<name>)
    type: depth_camera
    frame: lwr_link_7    # any robot link: a camera on the arm moves with it
    pose: {xyz: [0.0, 0.0, 0.1], rpy: [0.0, 0.0, 0.0]}
    width: 640
    height: 480
    fov: {horizontal: 57.0, vertical: 43.0}
    range: {min: 0.6, max: 7.0}
  - like: kinect_left    # or a copy of a setup sensor (or an earlier candidate) with changes
    name: kinect_rear
    pose: {xyz: [0.55, 0.0, 1.9], rpy: [-2.1255, 0.0, 1.5708]}
sets:                    # whole candidate sets to rank, by sensor name (setup or candidates)
  - {name: three_cams, sensors: [kinect_left, kinect_right, kinect_rear]}
  - {name: head_only, sensors: [head_cam, laser_front_left, laser_rear_right]}
