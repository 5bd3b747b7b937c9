# Real SNARE from the release's files (CLIP ViT-B/32 features), placed under data/snare/ by hand:
#   data/snare/amt/folds_adversarial/{train,val,test}.json, data/snare/shapenet-clipViT32-frames.json.gz,
#   data/snare/langfeat-512-clipViT32.json.gz; CLIP weights (save_pretrained folder) at data/clip-vit-b32.
# python -m snare_ros.models.training.train --config config/models/snare.yaml --seeds 0-9
name: SNARE (real), CLIP ViT-B/32 features
output: outputs/models/snare
encoder: {kind: clip, path: data/clip-vit-b32}
data:
  folds:
    train: data/snare/amt/folds_adversarial/train.json
    val: data/snare/amt/folds_adversarial/val.json
    test: data/snare/amt/folds_adversarial/test.json
  image_features: data/snare/shapenet-clipViT32-frames.json.gz
  text_features: data/snare/langfeat-512-clipViT32.json.gz
train: {epochs: 50, batch_size: 64, lr_match: 0.001, lr_lagor: 0.00005, dropout: 0.1, label_smoothing: 0.1,
        view_loss_weight: 1.0, referent_loss_weight: 0.2}
rows:
  - {name: zero-shot one, head: zero-shot, views: one, pool: mean}
  - {name: zero-shot all, head: zero-shot, views: all, pool: mean}
  - {name: MATCH one, head: match, views: one, pool: max}
  - {name: MATCH two, head: match, views: two, pool: max}
  - {name: MATCH all, head: match, views: all, pool: max}
  - {name: MATCH all mean, head: match, views: all, pool: mean}
  - {name: LaGOR two, head: lagor, views: two, pool: max, init: MATCH two}
# The paper's five: test labels are hidden, so its test-fold tests come from the leaderboard, not from here.
comparisons:
  - {better: LaGOR two, worse: MATCH two, fold: val}
  - {better: LaGOR two, worse: MATCH all, fold: val}
  - {better: MATCH all mean, worse: MATCH all, fold: val}
ship:
  seed: 0
  heads: {zero-shot: zero-shot all, match: MATCH two, lagor: LaGOR two}
