# SimSNARE with the offline encoder pair (MiniLM + projection, small CNN), the shipped default model.
# python -m snare_ros.models.training.train --config config/models/simsnare.yaml --seeds 0-9 --jobs 2 --set train.epochs=8 \
#     --ship models/checkpoints/default.pt
name: SimSNARE, offline encoders (MiniLM + CNN)
output: outputs/models/simsnare
encoder: {kind: minilm-cnn, resolution: 64}
encoder_seed: 0
contrastive: {epochs: 5, batch_size: 64, lr: 0.001, weight_decay: 0.0001, max_shift: 3, captions_per_view: 3,
              part_loss_weight: 5.0}
data:
  folds: {train: data/simsnare_full/train.json, val: data/simsnare_full/val.json, test: data/simsnare_full/test.json}
  views: data/simsnare_full/views
  objects: data/simsnare_full/objects.json
  features_dir: data/features/simsnare-full-part-pool
  # The views of another seed's objects (every category, as CLIP's web data holds every SNARE category):
  # python -m snare_ros.dataset.simsnare --preset medium --seed 1 --out data/simsnare_pool
  caption_pools: [{objects: data/simsnare_pool/objects.json, views: data/simsnare_pool/views}]
  cache_dir: data/cache
# Trained for fewer epochs than the paper's 50 (CPU time), LaGOR's view estimator (trained from scratch) would
# get a fraction of the paper's updates at the authors' 5e-5: it gets MATCH's rate. It shares no weights with
# the referent scorer (as in the authors' code), so this changes no referent score.
train: {epochs: 50, batch_size: 64, lr_match: 0.001, lr_lagor: 0.00005, lr_view: 0.001, dropout: 0.1,
        label_smoothing: 0.1, view_loss_weight: 1.0, referent_loss_weight: 0.2}
rows:
  - {name: zero-shot one, head: zero-shot, views: one, pool: mean}
  - {name: zero-shot two, head: zero-shot, views: two, pool: mean}
  - {name: zero-shot all, head: zero-shot, views: all, pool: mean}
  - {name: MATCH one, head: match, views: one, pool: max}
  - {name: MATCH two, head: match, views: two, pool: max}
  - {name: MATCH all, head: match, views: all, pool: max}
  - {name: LaGOR two, head: lagor, views: two, pool: max, init: MATCH two}
  # Beyond the paper: the view estimate feeds the scorer (heads.ViewFedLagorHead), trained from scratch.
  - {name: LaGOR view-fed two, head: lagor-view, views: two, pool: max}
  # Beyond the paper: a trained row's head as it is plus the zero-shot logits, their weight fitted on val
  # (heads.MatchHead.prior_weight); nothing is retrained.
  - {name: MATCH two + prior, head: match, views: two, pool: max, init: MATCH two, prior: true}
  - {name: MATCH all + prior, head: match, views: all, pool: max, init: MATCH all, prior: true}
  - {name: LaGOR two + prior, head: lagor, views: two, pool: max, init: LaGOR two, prior: true}
  # Beyond the paper: four MATCH heads on all views, member k trained as the MATCH all row with seed + 1000 k (member
  # 0 is that row's head), their log-probabilities averaged (heads.EnsembleHead).
  - {name: MATCH all ensemble, head: match, views: all, pool: max, members: 4}
# Four of the paper's five tests (LaGOR vs two-view and all-view MATCH, val and test; its fifth, meanpool vs
# maxpool, is in snare.yaml) plus the two the acceptance asks for on both folds, and MATCH against zero-shot on
# all views as in the paper's table (added after the first two seeds of the 39k-train run were seen), and
# the view-fed LaGOR against the paper's (added with that row), and each prior row against its row (added with
# them), and the ensemble against its first member's row (added with it); Bonferroni over all twenty.
comparisons:
  - {better: LaGOR two, worse: MATCH two, fold: val}
  - {better: LaGOR two, worse: MATCH two, fold: test}
  - {better: LaGOR two, worse: MATCH all, fold: val}
  - {better: LaGOR two, worse: MATCH all, fold: test}
  - {better: MATCH one, worse: zero-shot one, fold: val}
  - {better: MATCH one, worse: zero-shot one, fold: test}
  - {better: MATCH all, worse: zero-shot all, fold: val}
  - {better: MATCH all, worse: zero-shot all, fold: test}
  - {better: MATCH all, worse: MATCH one, fold: val}
  - {better: MATCH all, worse: MATCH one, fold: test}
  - {better: LaGOR view-fed two, worse: LaGOR two, fold: val}
  - {better: LaGOR view-fed two, worse: LaGOR two, fold: test}
  - {better: MATCH two + prior, worse: MATCH two, fold: val}
  - {better: MATCH two + prior, worse: MATCH two, fold: test}
  - {better: MATCH all + prior, worse: MATCH all, fold: val}
  - {better: MATCH all + prior, worse: MATCH all, fold: test}
  - {better: LaGOR two + prior, worse: LaGOR two, fold: val}
  - {better: LaGOR two + prior, worse: LaGOR two, fold: test}
  - {better: MATCH all ensemble, worse: MATCH all, fold: val}
  - {better: MATCH all ensemble, worse: MATCH all, fold: test}
ship:
  seed: 0
  heads: {zero-shot: zero-shot two, match: MATCH two + prior, lagor: LaGOR two + prior}
