# Parameters of the grounder node (the defaults, spelled out to edit).
grounder:
  ros__parameters:
    checkpoint: ""               # empty: the shipped offline model (models/checkpoints/default.pt)
    model: lagor                 # zero-shot, match or lagor
    num_views: 2                 # most views of the candidates per answer
    view_policy: fixed           # fixed, random or next-best-view
    initial_vantage: initial
    fixed_vantage: left_high     # the paper's second look: above the workspace, to one side
    second_vantages: [left_high, right_high, left, right, far_left, far_right]
    confidence_threshold: 0.6    # below this, the result's status is UNSURE
    stop_confidence: 0.9         # next-best-view answers without moving once this confident
    view_timeout: 10.0           # seconds to wait for a segmented view before giving up
    move_timeout: 60.0
    max_expression_chars: 1000
    seed: 0                      # of the random view policy
    autostart: true              # configure (load the model) and activate at start; false: wait for a lifecycle manager
