"""Features of every view and expression of a dataset, written in the real SNARE files' format, cached.

The cache is valid while the encoder's weights, the fold files and the dataset version are unchanged (a
fingerprint of them is kept beside the features).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from snare_ros.constants import NUM_VIEWS
from snare_ros.dataset.snare_format import load_records, view_key

from ..encoders import MiniLMCNNEncoder
from .contrastive import load_view_images, views_fingerprint
from .features import IMAGE_FILE, TEXT_FILE, FeatureData, file_fingerprint, write_feature_file

BATCH = 256


def encoder_fingerprint(encoder: MiniLMCNNEncoder) -> str:
    digest = hashlib.sha256(json.dumps(encoder.spec(), sort_keys=True).encode())
    for key, value in encoder.state_dict().items():
        digest.update(key.encode())
        digest.update(value.detach().cpu().numpy().tobytes())
    return digest.hexdigest()[:16]


def extract_features(encoder: MiniLMCNNEncoder, folds: dict[str, Path], views_dir: Path, out_dir: Path,
                     cache_dir: Path | None = None, progress: bool = True,
                     dataset_version: int | None = None) -> FeatureData:
    """Write <out_dir>/{image,text}_features.json.gz for all objects and annotations of the folds."""
    out_dir = Path(out_dir)
    data = FeatureData(folds=dict(folds), image_features=out_dir / IMAGE_FILE, text_features=out_dir / TEXT_FILE)
    records = [r for path in folds.values() for r in load_records(path)]
    objects = sorted({o for r in records for o in r.objects})
    stamp = {"encoder": encoder_fingerprint(encoder), "folds": file_fingerprint(list(folds.values())),
             "views": views_fingerprint(views_dir, objects), "dataset_version": dataset_version}
    stamp_file = out_dir / "fingerprint.json"
    if stamp_file.is_file() and json.loads(stamp_file.read_text()) == stamp \
            and data.image_features.is_file() and data.text_features.is_file():
        return data
    annotations = sorted({r.annotation for r in records})
    images = load_view_images(views_dir, objects, encoder.resolution, cache_dir)
    encoder.eval()
    with torch.no_grad():
        flat = torch.from_numpy(images.reshape(-1, *images.shape[2:]))
        batches = tqdm(flat.split(BATCH), desc="image features", disable=not progress, leave=False)
        view_features = torch.cat([encoder.image_net(b) for b in batches]).view(len(objects), NUM_VIEWS, -1)
    text_features = np.concatenate([encoder.encode_text(annotations[i:i + BATCH])
                                    for i in tqdm(range(0, len(annotations), BATCH), desc="text features",
                                                  disable=not progress, leave=False)])
    write_feature_file(data.image_features, {view_key(o, v): view_features[i, v].numpy()
                                             for i, o in enumerate(objects) for v in range(NUM_VIEWS)})
    write_feature_file(data.text_features, dict(zip(annotations, text_features, strict=True)))
    stamp_file.write_text(json.dumps(stamp))
    return data
