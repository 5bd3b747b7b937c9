"""benchmarks/view_redraw.py end to end on a tiny SimSNARE: the same records, the objects seen from new cameras."""

import json
import os
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from snare_ros.dataset.snare_format import load_records, view_key

REPO = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.integration


def run(*args: str) -> subprocess.CompletedProcess:
    env = os.environ | {"HF_HUB_OFFLINE": "1"}
    return subprocess.run([sys.executable, *args], cwd=REPO, env=env, capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def redrawn(tmp_path_factory) -> tuple[Path, Path, dict]:
    root = tmp_path_factory.mktemp("redraw")
    built = run("-m", "snare_ros.dataset.simsnare", "--preset", "tiny", "--out", str(root / "simsnare"))
    assert built.returncode == 0, built.stderr[-2000:]
    done = run("benchmarks/view_redraw.py", "--dataset", str(root / "simsnare"), "--camera-seed", "3",
               "--heads", "zero-shot,lagor", "--out", str(root / "redrawn"))
    assert done.returncode == 0, done.stderr[-2000:]
    return root / "simsnare", root / "redrawn", json.loads(done.stdout.splitlines()[-1])


def test_the_redrawn_dataset_holds_the_same_records_and_new_views_of_their_objects(redrawn):
    dataset, out, _ = redrawn
    records = load_records(dataset / "test.json")
    assert load_records(out / "test.json") == records
    for object_id in {o for r in records for o in r.objects}:
        first, again = (cv2.imread(str(d / "views" / f"{view_key(object_id, 2)}.png")) for d in (dataset, out))
        assert first.shape == again.shape and not np.array_equal(first, again)


def test_each_head_is_paired_on_every_record_and_by_claim_kind_on_the_blind_ones(redrawn):
    dataset, _, figures = redrawn
    records = load_records(dataset / "test.json")
    for head in ("zero-shot", "lagor"):
        groups = figures["figures"][head]
        assert groups["all"]["n"] == len(records)
        assert groups["blind"]["n"] == sum(not r.visual for r in records)
        kinds = [g for g in groups if g.startswith("blind, ")]
        assert kinds and all(groups[k]["n"] <= groups["blind"]["n"] for k in kinds)
        assert all(0 <= groups[g]["baseline"] <= 100 and 0 <= groups[g]["candidate"] <= 100 for g in groups)
