# Parameters of the `sim` executable's nodes (the defaults, spelled out to edit). Keys "/**/<node>" apply
# in any namespace (the launcher's --namespace); a plain "sim:" would match the root namespace only.
/**/sim:
  ros__parameters:
    real_time_factor: 1.0        # simulated seconds per wall second
    scene_file: ""               # JSON scene (see config/scenes/); empty: a clear table
    # scene_dirs, the directories scene files may be read from, defaults to this package's config/scenes
    # (an absolute path, so it is not spelled out here); a scene_file outside them is refused.
/**/camera:
  ros__parameters:
    rate_hz: 5.0                 # TinyRenderer on the CPU: ~130 ms per 640x480 frame
    width: 640
    height: 480
    vertical_fov_deg: 58.0       # RealSense D435 colour stream
    near: 0.1
    far: 3.0
    publish_segmentation: false  # ground truth for evaluation only
    stream_while_moving: false   # no frames while the arm moves (the sim shares one CPU-bound process)
/**/arm:
  ros__parameters:
    initial_vantage: initial
    pregrasp: true               # move the gripper above each chosen object
    pregrasp_height: 0.12
    motion_timeout: 20.0
    # The vantage points are sim/world.py's DEFAULT_VANTAGES (initial, left, right, left_high, right_high, top,
    # far_left, far_right); override one as azimuth (deg, 0 = away from the robot), elevation (deg), distance (m)
    # from the workspace centre, e.g.
    # vantages.left: [120.0, 50.0, 0.45]
