"""SimSNARE: a SNARE-style benchmark rendered from the project's procedural objects.

Build it with `python -m snare_ros.dataset.simsnare [--preset tiny|medium|default] [--out DIR]`
(resumable: rerunning continues a partial render). Layout of DIR (default data/simsnare/):

- train.json, val.json, test.json: SNARE records {"visual", "annotation", "objects", "ans"} (read
  them with snare_format.load_records); folds split by category family, so no category is in two folds.
  Unlike the real test fold, SimSNARE's test records keep "ans" and "visual".
- views/<object id>-<k>.png: RGB crops (square_crop style, image_size square, 224 by default) for
  k = 6..13 = view 0..7 (snare_format.view_key); view i has the camera at azimuth i*45 degrees around
  the object, view 0 at its canonical front (+x), elevation 35-82 degrees, 0.4-0.55 m away, aimed 4-11 cm
  beside the object as the robot's camera is (render.ViewCamera).
- parts/<object id>-<k>.png: at each pixel of the view's crop, the index + 1 of the object's part it
  shows (0 where the crop shows no object), from pybullet's segmentation; objects.json's part_roles
  names the parts. Pre-training's dense part read-out learns from them (contrastive.part_map_weight).
- {fold}_claims.json: aligned with {fold}.json, the claims of each record's expression ({"kind", "value",
  "role", "number", "direction", "telling"}; expressions.Claim), telling marking those the views show
  false of the other object.
- objects.json: id -> {category, fold, seed, attributes, camera, part_roles} and what the views show
  (visibility.Look): shown (= visible) and countable map each part role to the views in which some / all
  of its parts can be made out; seen_count, part_share, color_share, proportion. The attributes' color and
  colors are the colours the views show. snare_ros.sim.objects.catalogue.load_object rebuilds the
  ObjectModel for spawning it in the robot's scene.
- manifest.json (version, preset, seed, image size; data of another version is refused),
  rendered.jsonl (resume log with each view's measurements), summary.json (fold table, word shares,
  claims each visibility rule rejected, seconds, bytes), gallery.png (objects by views with their
  expressions).

Every claim of an expression is checked against the rendered views (visibility.py, expressions.py):
the views are scaled to fill the crop, as SNARE's renders are, so comparatives are about proportions
(taller for its width: the object's own height/width, and its silhouettes showing it too), never absolute
size.
"""
