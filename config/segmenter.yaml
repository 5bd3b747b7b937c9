# Parameters of the segmenter node (the defaults, spelled out to edit; "/**/": in any namespace).
/**/segmenter:
  ros__parameters:
    ground_truth: false            # instances from the sim's segmentation buffer: evaluation only
    association_tolerance_m: 0.04  # same object in two views if the tops of its 3D boxes are this close
    crop_size: 224                 # side of the square masked crops (the model's input size)
    queue_size: 1                  # complete frames waiting; when behind, the oldest is dropped
    sync_cache_size: 10            # frames waiting for missing parts (colour, depth, info, pose)
    min_depth_m: 0.05              # depth outside (min, max) is no return, like NaN and 0
    max_depth_m: 2.5
    plane_inlier_m: 0.005          # table plane RANSAC: inlier distance, candidates, largest tilt
    plane_iterations: 150
    max_table_tilt_deg: 25.0
    min_table_fraction: 0.05       # share of valid pixels the table must cover
    min_height_m: 0.003            # above the table: lower is table
    max_height_m: 0.30             # above the table: higher is ignored (the gripper)
    table_margin_m: 0.02           # objects may stand this far past the visible table edge
    depth_jump_m: 0.01             # a depth step > depth_jump_m + depth_jump_ratio * depth separates
    depth_jump_ratio: 0.02
    chroma_jump: 0.06              # a chromaticity step above this separates (1.0: never)
    support_m: 0.01                # a colour region lower than both of these above the table
    support_ratio: 0.35            #   stands on it; higher ones (lids, bands, shades) join
    min_contact_px: 5              #   the region they touch without a depth jump
    min_support_overlap: 0.5       #   or the region under their footprint
    enclosed_share: 0.5            # a region with this share of its border on one other region is a patch on it
    min_object_pixels: 80          # smaller instances are specks
