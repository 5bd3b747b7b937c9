# Parameters of the segmenter node(s): their defaults, with range and whether they change
# at run time. Written from the config dataclasses by `python -m snare_ros.parameter_docs`: edit a copy
# (--params-file) or override one value (-p name:=value). Keys /**/<node> apply in any namespace.
/**/segmenter:
  ros__parameters:
    ground_truth: false  # Take instances from the sim's segmentation buffer (evaluation only)
    association_tolerance_m: 0.04  # Largest world distance between an object's anchors (middle of its 3D box's top) in two views that still counts as the same object ([0.001, 1]; run time)
    sync_cache_size: 10  # Frames kept waiting for their missing parts ([1, 1000])
    queue_size: 1  # Complete frames waiting for segmentation; older ones are dropped ([1, 100])
    min_depth_m: 0.05  # Nearer depth is no return ([0, 100])
    max_depth_m: 2.5  # Farther depth is no return ([0, 100])
    plane_inlier_m: 0.005  # Distance from the table plane that still counts as table ([0.0001, 0.1])
    plane_iterations: 150  # RANSAC candidate planes per frame ([1, 10000])
    max_table_tilt_deg: 25.0  # Planes tilted more than this from level are not the table ([0, 90])
    min_table_fraction: 0.05  # Share of the valid pixels the table must cover to be found ([0, 1])
    min_height_m: 0.003  # Lower points above the table are table ([0, 1])
    max_height_m: 0.3  # Higher points above the table are ignored (the gripper) ([0, 10])
    table_margin_m: 0.02  # How far past the visible table edge an object may stand ([0, 1])
    crop_size: 224  # Side of the square crops, pixels ([8, 4096])
    depth_jump_m: 0.01  # A depth step above this (plus depth_jump_ratio * depth) separates objects ([0, 1])
    depth_jump_ratio: 0.02  # Depth-proportional part of the depth step that separates objects ([0, 1])
    chroma_jump: 0.06  # A chromaticity (r, g, b over r + g + b) step above this separates objects (1.0: never) ([0, 1])
    support_m: 0.01  # A colour region whose lowest point is higher above the table (and higher than support_ratio of its top) is part of the object it touches ([0, 1])
    support_ratio: 0.35  # See support_m ([0, 1])
    min_contact_px: 5  # Neighbour pixel pairs without a depth jump that join such a region to the region it touches ([1, 1000000])
    min_support_overlap: 0.5  # Share of such a region's footprint over another region that joins them (the region stands on it) ([0, 1])
    attach_m: 0.01  # A thin colour region off the table this close in 3D to another region is attached to it, even seen behind it (a handle whose joint the body hides) ([0, 1])
    enclosed_share: 0.5  # A colour region with this share of its border touching one other region without a depth jump is a patch on it (a label, a stripe) ([0, 1])
    min_object_pixels: 80  # Smaller instances are dropped as specks ([1, 1000000])
