"""Training and research on the grounding models: encoder pre-training, feature files, head training,
evaluation and reports. The grounder never imports this package; it loads checkpoints written here.

    python -m snare_ros.models.training.train --config config/models/simsnare.yaml --seeds 0-9
    python -m snare_ros.models.training.evaluate --config config/models/snare.yaml --leaderboard out/
"""
