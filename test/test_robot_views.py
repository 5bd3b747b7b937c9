"""models.training.robot_views: placements, the grounder's view draw, and end to end on a tiny SimSNARE: the
robot's crops rendered in the simulator and the shipped checkpoint's heads fine-tuned on them."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from snare_ros.models import load_grounding_model
from snare_ros.models.checkpoint import read_checkpoint
from snare_ros.models.grounding import DEFAULT_CHECKPOINT
from snare_ros.models.training.robot_views import VANTAGES, RobotViews, grounder_views, placements, usable

REPO = Path(__file__).resolve().parents[1]


def run(*args: str) -> subprocess.CompletedProcess:
    env = os.environ | {"HF_HUB_OFFLINE": "1"}
    return subprocess.run([sys.executable, *args], cwd=REPO, env=env, capture_output=True, text=True, timeout=900)


def test_every_object_is_placed_once_a_pass_at_most_two_to_a_table():
    objects = [f"o{i}" for i in range(7)]
    placed = placements(objects, 3, seed=4)
    for placement in range(3):
        tables = [t for p, t in placed if p == placement]
        assert sorted(o for t in tables for o in t) == objects
        assert all(1 <= len(t) <= 2 for t in tables)
    assert placed == placements(list(reversed(objects)), 3, seed=4)
    assert placed != placements(objects, 3, seed=5)


def test_the_grounders_views_are_an_initial_view_and_a_second_vantage_of_one_usable_placement():
    seen = torch.zeros((2, 3, len(VANTAGES)), dtype=torch.bool)
    seen[0, 1, [0, 3]] = True  # object 0: only placement 1 has the initial view and a second vantage
    seen[0, 0, [1, 2]] = True  # (placement 0 lacks the initial view, placement 2 any second one)
    seen[0, 2, 0] = True
    seen[1] = True
    assert usable(seen.numpy()).tolist() == [[False, True, False], [True, True, True]]
    objects = torch.tensor([[0, 1], [1, 0]])
    count = len(VANTAGES)
    drawn = set()
    for draw in range(30):
        chosen = grounder_views(seen, objects, torch.Generator().manual_seed(draw))
        assert chosen[0, 0].tolist() == [count, count + 3] == chosen[1, 1].tolist()
        first, second = chosen[0, 1].tolist()
        assert first % count == 0 and second // count == first // count and second % count != 0
        drawn.add((first, second))
    assert len(drawn) > 5  # every placement and second vantage of object 1 can be drawn


@pytest.fixture(scope="module")
def rendered(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("robot_views")
    built = run("-m", "snare_ros.dataset.simsnare", "--preset", "tiny", "--out", str(root / "simsnare"))
    assert built.returncode == 0, built.stderr[-2000:]
    folders = {}
    for fold, out in (("train", "views"), ("val", "views_val")):
        done = run("-m", "snare_ros.models.training.robot_views", "render", "--dataset", str(root / "simsnare"),
                   "--fold", fold, "--passes", "1", "--jobs", "1", "--out", str(root / out))
        assert done.returncode == 0, done.stderr[-2000:]
        folders[fold] = root / out
    return folders | {"dataset": root / "simsnare", "root": root}


def test_render_keeps_a_crop_of_every_object_from_nearly_every_vantage(rendered):
    views = RobotViews.load(rendered["train"])
    assert views.crops.shape[1:] == (1, len(VANTAGES), 64, 64, 3)
    assert views.seen.mean() > 0.9  # the segmenter finds 94-96% of objects (benchmarks/segmentation.py)
    assert usable(views.seen).any(-1).all()  # every object as the grounder sees it, in at least one placement
    kept = views.crops[views.seen]
    unseen = views.crops[~views.seen]
    assert kept.std(axis=(1, 2, 3)).min() > 5  # an object, not the grey background
    assert not unseen.any()


def test_a_folder_that_render_did_not_write_is_refused_with_its_name(tmp_path):
    with pytest.raises(ValueError, match=str(tmp_path)):
        RobotViews.load(tmp_path)


@pytest.fixture(scope="module")
def finetuned(rendered) -> tuple[Path, str]:
    out = rendered["root"] / "robot.pt"
    done = run("-m", "snare_ros.models.training.robot_views", "finetune", "--views", str(rendered["train"]),
               "--dataset", str(rendered["dataset"]), "--epochs", "2", "--lr", "1e-3", "--out", str(out))
    assert done.returncode == 0, done.stderr[-2000:]
    return out, done.stdout


def test_finetuning_writes_a_checkpoint_the_grounder_loads_with_changed_scorers_only(finetuned):
    out, printed = finetuned
    assert "lagor: robot val one / two views" in printed
    meta, tensors = read_checkpoint(out)
    _, shipped = read_checkpoint(DEFAULT_CHECKPOINT)
    assert tensors.keys() == shipped.keys()
    changed = {k.split(".")[0] + "." + k.split(".")[1] + "." + k.split(".")[2] for k in tensors
               if not torch.equal(tensors[k], shipped[k])}
    assert changed <= {"heads.match.scorer", "heads.lagor.scorer"}
    for kind in ("match", "lagor"):
        measured = meta["heads"][kind]["robot_finetune"]
        assert len(measured["robot_val_two_views"]) == 3  # before, and after each epoch
        assert measured["robot_val_two_views"][measured["best_epoch"]] == max(measured["robot_val_two_views"])
    model = load_grounding_model(out, head="lagor")
    decision = model.decide(model.encode_text(["the red one"])[0], np.random.default_rng(0).normal(size=(2, 2, 512)))
    assert decision.probabilities.sum() == pytest.approx(1.0)


def test_the_benchmark_pairs_two_checkpoints_on_the_same_robot_crops(rendered, finetuned):
    out, _ = finetuned
    done = run("benchmarks/robot_views.py", "--baseline", str(DEFAULT_CHECKPOINT), "--candidate", str(out),
               "--views", str(rendered["val"]), "--dataset", str(rendered["dataset"]), "--fold", "val",
               "--draws", "2")
    assert done.returncode == 0, done.stderr[-2000:]
    figures = json.loads(done.stdout.splitlines()[-1])
    assert figures["records"] > 0
    same = figures["comparisons"]["lagor: baseline, two views vs one"]["all"]
    assert same["n"] == figures["records"]
    for kind in ("match", "lagor"):
        for name in ("baseline, two views vs one", "candidate, two views vs one", "one view, candidate vs baseline",
                     "two views, candidate vs baseline"):
            result = figures["comparisons"][f"{kind}: {name}"]["all"]
            assert 0 <= result["baseline"] <= 100 and 0 <= result["candidate"] <= 100
    one_view = figures["comparisons"]["lagor: one view, candidate vs baseline"]["all"]
    two_views = figures["comparisons"]["lagor: baseline, two views vs one"]["all"]
    assert one_view["baseline"] == two_views["baseline"]  # the same draws for every checkpoint and head
