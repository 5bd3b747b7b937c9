"""SimSNARE: a SNARE-style benchmark rendered from the project's procedural objects.

Build it with `python -m snare_ros.dataset.simsnare [--preset tiny|medium|default] [--out DIR]`
(resumable: rerunning continues a partial render). Layout of DIR (default data/simsnare/):

- train.json, val.json, test.json: SNARE records {"visual", "annotation", "objects", "ans"} (read
  them with snare_format.load_records); folds split by category family, so no category is in two folds.
  Unlike the real test fold, SimSNARE's test records keep "ans" and "visual".
- views/<object id>-<k>.png: RGB crops (square_crop style, image_size square, 224 by default) for
  k = 6..13 = view 0..7 (snare_format.view_key); view i has the camera at azimuth i*45 degrees around
  the object, view 0 at its canonical front (+x), elevation 30-55 degrees, 0.4-0.55 m away.
- objects.json: id -> {category, fold, seed, attributes, visible, countable, camera}; visible and
  countable map each part role to the views showing some / all of its parts.
  snare_ros.sim.objects.catalogue.load_object rebuilds the ObjectModel for spawning it in the robot's scene.
- manifest.json (preset, seed, image size), rendered.jsonl (resume log), summary.json (fold table,
  word shares, seconds, bytes), gallery.png (objects by views with their expressions).
"""
