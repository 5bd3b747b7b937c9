# Parameters of the sim, arm, camera node(s): their defaults, with range and whether they change
# at run time. Written from the config dataclasses by `python -m snare_ros.parameter_docs`: edit a copy
# (--params-file) or override one value (-p name:=value). Keys /**/<node> apply in any namespace.
/**/sim:
  ros__parameters:
    real_time_factor: 1.0  # Simulated seconds per wall second ([0.01, 100]; run time)
    scene_file: ""  # JSON scene to load (empty: a clear table) (run time)
    # scene_dirs: the package's config/scenes  # Directories scene files may be read from; any other scene_file is refused
/**/arm:
  ros__parameters:
    initial_vantage: "initial"  # Vantage point the arm starts at
    pregrasp: true  # Move the gripper above each chosen object (run time)
    pregrasp_height: 0.12  # Height of the fingertips above a chosen object's centroid, metres ([0.03, 0.5]; run time)
    motion_timeout: 20.0  # Longest a motion may take, seconds ([1, 300]; run time)
    vantages.initial: [180.0, 55.0, 0.45]  # Vantage point 'initial': azimuth and elevation (degrees) and distance (metres) from the workspace centre (run time)
    vantages.left: [120.0, 50.0, 0.45]  # Vantage point 'left': azimuth and elevation (degrees) and distance (metres) from the workspace centre (run time)
    vantages.right: [-120.0, 50.0, 0.45]  # Vantage point 'right': azimuth and elevation (degrees) and distance (metres) from the workspace centre (run time)
    vantages.left_high: [100.0, 70.0, 0.45]  # Vantage point 'left_high': azimuth and elevation (degrees) and distance (metres) from the workspace centre (run time)
    vantages.right_high: [-100.0, 70.0, 0.45]  # Vantage point 'right_high': azimuth and elevation (degrees) and distance (metres) from the workspace centre (run time)
    vantages.top: [180.0, 85.0, 0.5]  # Vantage point 'top': azimuth and elevation (degrees) and distance (metres) from the workspace centre (run time)
    vantages.far_left: [45.0, 60.0, 0.45]  # Vantage point 'far_left': azimuth and elevation (degrees) and distance (metres) from the workspace centre (run time)
    vantages.far_right: [-45.0, 60.0, 0.45]  # Vantage point 'far_right': azimuth and elevation (degrees) and distance (metres) from the workspace centre (run time)
/**/camera:
  ros__parameters:
    rate_hz: 2.0  # Frames per second to render and publish while the arm rests (a frame comes as soon as it reaches a vantage point, whatever the rate) ([0.01, 120]; run time)
    publish_segmentation: false  # Also publish pybullet's body-id segmentation (ground truth, for evaluation only)
    stream_while_moving: false  # Render frames while the arm moves too (for a viewer; slows the simulated arm on a small CPU) (run time)
    width: 640  # Image width in pixels ([1, 4096])
    height: 480  # Image height in pixels ([1, 4096])
    vertical_fov_deg: 58.0  # Vertical field of view, degrees ([1, 170])
    near: 0.1  # Nearest valid depth, metres ([0.001, 10])
    far: 3.0  # Farthest valid depth, metres (NaN beyond) ([0.01, 100])
