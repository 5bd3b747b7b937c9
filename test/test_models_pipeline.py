"""The training CLI end to end: SimSNARE layout (images -> encoder -> features -> heads -> checkpoint) and
the real SNARE layout (feature files in the release's format -> heads -> leaderboard predictions)."""

import json

import numpy as np
import pytest
import torch
import yaml
from fixtures.synthetic import COLOURS, draw_view, synthetic_simsnare, synthetic_snare

from snare_ros.crops import square_crop
from snare_ros.models import load_grounding_model
from snare_ros.models.checkpoint import read_checkpoint
from snare_ros.models.training.evaluate import evaluate_checkpoint
from snare_ros.models.training.loop import PRIOR_WEIGHTS
from snare_ros.models.training.train import main

pytestmark = pytest.mark.integration  # the training CLI end to end (minutes of training on one core)

torch.set_num_threads(1)  # the machine is shared; one thread is faster than two contended ones


def write_config(path, base, **changes):
    config = yaml.safe_load(open(base))
    for key, value in changes.items():
        node = config
        *parents, leaf = key.split(".")
        for part in parents:
            node = node[part]
        node[leaf] = value
    path.write_text(yaml.safe_dump(config))
    return path


@pytest.fixture(scope="module")
def simsnare_output(tmp_path_factory):
    root = tmp_path_factory.mktemp("simsnare")
    folds = synthetic_simsnare(root / "data")
    config = write_config(root / "config.yaml", "config/models/simsnare.yaml", **{
        "output": str(root / "out"), "data.folds": {k: str(v) for k, v in folds.items()},
        "data.views": str(root / "data" / "views"),
        "data.objects": str(root / "data" / "objects.json"), "data.features_dir": str(root / "features"),
        "data.cache_dir": str(root / "cache"), "encoder.resolution": 32, "contrastive.epochs": 3,
        "train.epochs": 2, "data.caption_pools": []})  # a pool's reading is test_models_contrastive.py's
    assert main(["--config", str(config), "--seeds", "0", "--no-progress",
                 "--ship", str(root / "shipped.pt")]) == 0
    return root


def test_simsnare_run_writes_table_results_and_plot(simsnare_output):
    out = simsnare_output / "out"
    results = json.loads((out / "results.json").read_text())
    assert set(results["LaGOR two"]) == {"0"}
    assert {"view_exact", "view_within_one"} <= set(results["LaGOR two"]["0"]["test"])
    assert results["LaGOR two + prior"]["0"]["prior_weight"] in PRIOR_WEIGHTS
    assert "prior_weight" not in results["LaGOR two"]["0"]
    table = (out / "table.md").read_text()
    comparisons = yaml.safe_load(open("config/models/simsnare.yaml"))["comparisons"]
    assert "| MATCH one | one |" in table and f"Bonferroni over {len(comparisons)} tests" in table
    assert (out / "plot.png").stat().st_size > 1000
    summary = json.loads((out / "summary.json").read_text())
    assert len(summary["tests"]) == len(comparisons) and summary["seeds"] == [0]
    assert (simsnare_output / "features" / "image_features.json.gz").is_file()


def crops_of(kinds, views):
    """Robot-style crops: a drawn object pasted on a larger image, cut out with its mask."""
    crops = []
    for colour, shape in kinds:
        for view in views:
            frame = np.zeros((120, 160, 3), np.uint8)
            frame[30:94, 50:114] = draw_view(COLOURS[colour], shape, view, 64)
            mask = np.zeros((120, 160), bool)
            mask[30:94, 50:114] = True
            crops.append(square_crop(frame, mask))
    return crops


@pytest.mark.parametrize("head", ["zero-shot", "match", "lagor"])
def test_shipped_checkpoint_decides_for_any_table(simsnare_output, head):
    model = load_grounding_model(simsnare_output / "shipped.pt", head=head)
    text = model.encode_text(["a red thing", "the bowl"])
    assert text.shape == (2, 512)
    kinds = [("red", "box"), ("blue", "bowl"), ("green", "vase")]
    three_once = model.encode_images(crops_of(kinds, [0]))
    assert three_once.shape == (3, 512)
    decision = model.decide(text[0], three_once[:, None])
    assert decision.probabilities.shape == (3,) and decision.probabilities.sum() == pytest.approx(1.0)
    two_twice = model.encode_images(crops_of(kinds[:2], [0, 3])).reshape(2, 2, 512)
    decision = model.decide(text[1], two_twice)
    assert decision.estimated_views.shape == (2, 2)
    assert ((decision.estimated_views == -1).all()) == (head != "lagor")
    assert 0 <= decision.choice < 2 and 0.5 <= decision.confidence <= 1.0
    with pytest.raises(ValueError, match="decide"):
        model.decide(text[0], two_twice[0])


def test_shipped_checkpoint_describes_itself(simsnare_output):
    meta, tensors = read_checkpoint(simsnare_output / "shipped.pt")
    assert meta["encoder"] == {"kind": "minilm-cnn", "resolution": 32}
    assert set(meta["heads"]) == {"zero-shot", "match", "lagor"}
    assert meta["heads"]["lagor"]["row"] == "LaGOR two + prior" and "view_exact" in meta["heads"]["lagor"]["test"]
    assert meta["heads"]["lagor"]["prior_weight"] in PRIOR_WEIGHTS and meta["heads"]["zero-shot"]["prior_weight"] == 0
    assert len(meta["data_fingerprint"]) == 16 and "--seeds 0" in meta["reproduce"]
    assert all(t.dtype in (torch.float16, torch.int64) for t in tensors.values())
    gains = meta["heads"]["lagor"]["second_view_gain"]
    assert sorted(gains) == [str(k) for k in range(1, 8)]
    model = load_grounding_model(simsnare_output / "shipped.pt")
    assert model.view_gain(11) == pytest.approx(gains["3"]) and model.view_gain(0) == 0.0


def test_stored_encoder_is_reused_only_for_its_own_settings(simsnare_output):
    config = simsnare_output / "config.yaml"
    stored = read_checkpoint(simsnare_output / "out" / "encoder.pt")[0]["pretraining"]
    assert stored["epochs"] == 3 and stored["resolution"] == 32 and stored["encoder_seed"] == 0
    assert main(["--config", str(config), "--stages", "features", "--no-progress"]) == 0
    for change, named in (("contrastive.epochs=4", "epochs 3 -> 4"), ("encoder_seed=1", "encoder_seed 0 -> 1"),
                          ("encoder.pooled=true", "pooled False -> True")):
        with pytest.raises(ValueError, match=f"other settings than the config's \\({named}\\)"):
            main(["--config", str(config), "--stages", "features", "--no-progress", "--set", change])


def test_real_snare_layout_trains_evaluates_and_writes_leaderboard(tmp_path):
    data = synthetic_snare(tmp_path / "snare", objects=40, records={"train": 300, "val": 60, "test": 40})
    config = write_config(tmp_path / "config.yaml", "config/models/snare.yaml", **{
        "output": str(tmp_path / "out"), "data.folds": {k: str(v) for k, v in data.folds.items()},
        "data.image_features": str(data.image_features), "data.text_features": str(data.text_features),
        "train.epochs": 2})
    assert main(["--config", str(config), "--seeds", "0-1", "--no-progress"]) == 0
    results = json.loads((tmp_path / "out" / "results.json").read_text())
    assert results["MATCH two"]["1"]["val"]["all"] > 0
    assert results["MATCH two"]["1"]["test"] == {}  # hidden labels: predictions only
    board = json.loads((tmp_path / "out" / "leaderboard" / "LaGOR_two_test_results.json").read_text())
    assert sorted(board) == [str(v) for v in range(8)] and len(board["0"]) == 40
    first = board["3"][0]
    assert set(first) == {"annotation", "objects", "pred_ans", "num_steps"} and first["num_steps"] == 2
    assert first["pred_ans"] in (0, 1) and len(first["objects"]) == 2
    meta, _ = read_checkpoint(tmp_path / "out" / "checkpoint.pt")
    assert meta["encoder"]["kind"] == "clip" and meta["heads"]["match"]["row"] == "MATCH two"
    evaluated = evaluate_checkpoint(tmp_path / "out" / "checkpoint.pt", data, seed=0,
                                    leaderboard=tmp_path / "board")
    trained = results["MATCH two"]["0"]["val"]["all"]
    assert abs(evaluated["match"]["val"]["all"] - trained) < 2.0  # float16 storage moves few decisions
    assert (tmp_path / "board" / "lagor_test_results.json").is_file()


def test_parallel_seeds_give_the_same_results_as_one_process(tmp_path):
    data = synthetic_snare(tmp_path / "snare", objects=30, records={"train": 200, "val": 40, "test": 20})
    results = {}
    for jobs in (1, 2):
        config = write_config(tmp_path / f"config{jobs}.yaml", "config/models/snare.yaml", **{
            "output": str(tmp_path / f"out{jobs}"), "data.folds": {k: str(v) for k, v in data.folds.items()},
            "data.image_features": str(data.image_features), "data.text_features": str(data.text_features),
            "train.epochs": 1})
        assert main(["--config", str(config), "--seeds", "0-1", "--jobs", str(jobs), "--no-progress"]) == 0
        results[jobs] = json.loads((tmp_path / f"out{jobs}" / "results.json").read_text())
    for row, seeds in results[1].items():
        for seed, record in seeds.items():
            assert results[2][row][seed]["val"] == record["val"], (row, seed)
    extra = {"better": "MATCH one", "worse": "zero-shot one", "fold": "val"}
    config = yaml.safe_load((tmp_path / "config1.yaml").read_text())
    config["comparisons"].append(extra)
    (tmp_path / "config1.yaml").write_text(yaml.safe_dump(config))
    assert main(["--config", str(tmp_path / "config1.yaml"), "--report-only"]) == 0
    summary = json.loads((tmp_path / "out1" / "summary.json").read_text())
    assert {k: summary["tests"][-1][k] for k in extra} == extra and summary["seeds"] == [0, 1]
    assert json.loads((tmp_path / "out1" / "results.json").read_text()) == results[1]
    config["rows"].append({"name": "MATCH one + prior", "head": "match", "views": "one", "pool": "max",
                           "init": "MATCH one", "prior": True})
    (tmp_path / "config1.yaml").write_text(yaml.safe_dump(config))
    with pytest.raises(ValueError, match=r"results.json has no results for the config's rows \['MATCH one \+ prior'\]"):
        main(["--config", str(tmp_path / "config1.yaml"), "--report-only"])
