# Parameters of the grounder node(s): their defaults, with range and whether they change
# at run time. Written from the config dataclasses by `python -m snare_ros.parameter_docs`: edit a copy
# (--params-file) or override one value (-p name:=value). Keys /**/<node> apply in any namespace.
/**/grounder:
  ros__parameters:
    checkpoint: ""  # Grounding checkpoint; empty: the shipped offline model (models/checkpoints/default.pt). A checkpoint names its encoder
    model: "lagor"  # Grounding head: zero-shot, match or lagor
    view_fusion: "features"  # How a candidate's views combine: features (pooled before the head scores, the paper's) or scores (the head scores each view, the scores averaged)
    view_timeout: 10.0  # Longest wait for a segmented view, s ([0.1, 300]; run time)
    move_timeout: 60.0  # Longest wait for an arm move, s ([1, 600]; run time)
    seed: 0  # Seed of the random view policy ([0, 2147483647])
    autostart: true  # Configure (load the model) and activate at start; false: wait for a lifecycle manager
    num_views: 2  # Most views of the candidates per answer (1: the paper's one-view baselines) ([1, 8]; run time)
    view_policy: "fixed"  # How the next vantage is chosen: fixed (fixed_vantage), random (one of second_vantages) or next-best-view (run time)
    initial_vantage: "initial"  # Vantage of the first look (run time)
    fixed_vantage: "left_high"  # The fixed policy's second vantage (run time)
    second_vantages: ["left_high", "right_high", "left", "right", "far_left", "far_right"]  # Vantages the random and next-best-view policies choose from (run time)
    confidence_threshold: 0.6  # Below this probability the answer is UNSURE ([0, 1]; run time)
    stop_confidence: 0.9  # next-best-view answers without moving once this confident ([0, 1]; run time)
    max_expression_chars: 1000  # Longer expressions are cut (the answer says so) ([1, 100000]; run time)
    metric_size: true  # Read whole-object size words (taller, smaller, narrower) from the segmenter's measured sizes too, not only from the views (run time)
