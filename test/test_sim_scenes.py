"""Scenes as a library: everything wrong with a scene is found before the table changes."""

import json
import os

import pytest

from snare_ros.sim.objects import build_object
from snare_ros.sim.scene import Scene, SceneError, SceneObject, read_scene_file
from snare_ros.sim.world import SimWorld, Vantage, check_scene

BOX = SceneObject("box", 0.5, -0.08, 0.3, "box", (0.06, 0.04, 0.12))
CAN = SceneObject("can", 0.5, 0.08, 0.0, "cylinder", (0.07, 0.07, 0.09))
MUG = build_object("mug", 0)


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    """A one-object SimSNARE index: load_object rebuilds the mug from its category and seed."""
    path = tmp_path_factory.mktemp("dataset")
    (path / "objects.json").write_text(json.dumps({MUG.object_id: {"category": "mug", "seed": 0}}))
    return path


@pytest.fixture(scope="module")
def world():
    w = SimWorld()
    yield w
    w.close()


def test_a_clear_scene_loads_without_warnings(dataset):
    mug = SceneObject("mug", 0.6, 0.0, 1.0, dataset_id=MUG.object_id)
    spawners, warnings = check_scene(Scene((BOX, CAN, mug), str(dataset)))
    assert len(spawners) == 3 and warnings == []


@pytest.mark.parametrize("objects,reason", [
    ((BOX, SceneObject("inside", 0.52, -0.07)), "objects 'box' and 'inside' overlap by"),
    ((SceneObject("far", 1.5, 0.0),), r"object 'far' at \(1.50, 0.00\) is off the table"),
    ((SceneObject("behind", 0.1, 0.0),), "off the table"),
    ((BOX, SceneObject("inside", 0.5, -0.08), SceneObject("gone", 0.5, 0.7)),
     "object 'gone' .* off the table.*; objects 'box' and 'inside' overlap by"),
])
def test_overlapping_and_off_table_objects_are_refused(objects, reason):
    with pytest.raises(SceneError, match=reason):
        check_scene(Scene(objects))


@pytest.mark.parametrize("objects,warning", [
    ((BOX, SceneObject("close", 0.5, -0.02)), "'box' and 'close' are 0.7 cm apart"),
    ((BOX, SceneObject("touching", 0.5, 0.0, 0.0, "box", (0.06, 0.1, 0.05))), "are 0.2 cm apart"),
    ((SceneObject("edge", 0.94, 0.0, 0.0, "box", (0.1, 0.1, 0.1)),), "'edge' overhangs the table edge"),
])
def test_touching_and_overhanging_objects_load_with_a_warning(objects, warning):
    _, warnings = check_scene(Scene(objects))
    assert len(warnings) == 1 and warning in warnings[0]


@pytest.mark.parametrize("dataset_dir,dataset_id,reason", [
    (None, MUG.object_id, "names dataset_id .* the scene no dataset_dir"),
    ("/nonexistent/simsnare", MUG.object_id, "dataset_dir /nonexistent/simsnare has no objects.json"),
    ("DATASET", "mug_0099", "'mug_0099' is not in"),
])
def test_dataset_objects_that_cannot_be_built_are_refused(dataset, dataset_dir, dataset_id, reason):
    scene = Scene((BOX, SceneObject("mug", 0.6, 0.0, dataset_id=dataset_id)),
                  str(dataset) if dataset_dir == "DATASET" else dataset_dir)
    with pytest.raises(SceneError, match=reason):
        check_scene(scene)


def test_a_refused_scene_leaves_the_table_and_its_ground_truth_as_they_were(world):
    world.load_scene(Scene((BOX, CAN)))
    truth, bodies = world.ground_truth(), dict(world.objects)
    refused = Scene((SceneObject("ball", 0.4, 0.0, shape="sphere", size=(0.05,) * 3),
                     SceneObject("mug", 0.6, 0.0, dataset_id=MUG.object_id)))
    with pytest.raises(SceneError, match="no dataset_dir"):
        world.load_scene(refused)
    assert world.objects == bodies and world.ground_truth() == truth and world.scene.objects == (BOX, CAN)
    world.reset()
    assert [t["name"] for t in world.ground_truth()] == ["box", "can"]


@pytest.mark.parametrize("text,reason", [
    ("[1, 2]", "a JSON object with a list of objects"),
    ('{"objects": {"a": 1}}', "a list of objects"),
    ('{"objects": [{"name": "a", "x": "0.5", "y": 0}]}', "must be finite numbers"),
    ('{"objects": [{"name": "a", "x": NaN, "y": 0}]}', "must be finite numbers"),
    ('{"objects": [{"name": "a", "x": 0.5, "y": 0, "size": [0.1, 0.1]}]}', "three sizes"),
    ('{"objects": [{"name": "a", "x": 0.5, "y": 0}, {"name": "a", "x": 0.6, "y": 0}]}', "repeated: a"),
    ('{"objects": [{"name": "", "x": 0.5, "y": 0}]}', "non-empty strings"),
    ('{"objects": [{"name": "a", "x": 0.5, "y": 0, "mass": 3}]}', "unexpected keyword"),
    ('{"dataset_dir": 7, "objects": []}', "dataset_dir must be a path"),
    ('{"objects": [{"name": "a", "x": 0.5, "y": 0, "size": [3, 3, 3]}]}', r"sizes must be in \(0, 1.0\] m"),
    (json.dumps({"objects": [{"name": str(i), "x": 0.5, "y": 0} for i in range(101)]}), "at most 100 objects"),
    ("{", "cannot read scene file"),
    ("[" * 100000, "cannot read scene file"),
])
def test_malformed_scene_files_are_refused_with_the_reason(tmp_path, text, reason):
    (tmp_path / "bad.json").write_text(text)
    with pytest.raises(ValueError, match=reason):
        read_scene_file(str(tmp_path / "bad.json"), [str(tmp_path)])


def test_scene_files_are_read_only_from_the_scene_directories(tmp_path):
    allowed, outside = tmp_path / "scenes", tmp_path / "elsewhere"
    allowed.mkdir(), outside.mkdir()
    (allowed / "ok.json").write_text(Scene((BOX,)).to_json())
    (outside / "ok.json").write_text(Scene((BOX,)).to_json())
    assert read_scene_file(str(allowed / "ok.json"), [str(allowed)]).objects == (BOX,)
    (allowed / "link.json").symlink_to(outside / "ok.json")
    (allowed / "loop_a.json").symlink_to(allowed / "loop_b.json")
    (allowed / "loop_b.json").symlink_to(allowed / "loop_a.json")
    os.mkfifo(allowed / "fifo.json")
    for path, reason in ((outside / "ok.json", "outside the scene directories"),
                         (allowed / ".." / "elsewhere" / "ok.json", "outside the scene directories"),
                         (allowed / "link.json", "outside the scene directories"),
                         ("/etc/passwd", "outside the scene directories"),
                         (allowed / "fifo.json", "not a regular file"),
                         (allowed / "missing.json", "does not exist"),
                         (allowed / "loop_a.json", "Symlink loop"),
                         (allowed / ("a" * 5000), "File name too long"),
                         (allowed / "nul\x00.json", "embedded null byte")):
        with pytest.raises(SceneError, match=reason):
            read_scene_file(str(path), [str(allowed)])


@pytest.mark.parametrize("values,reason", [
    ([10.0, 50.0], "three finite numbers"),
    ([10.0, float("nan"), 0.4], "three finite numbers"),
    ([10.0, 95.0, 0.4], "elevation 95.0 is outside"),
    ([10.0, 50.0, 0.0], r"distance 0.0 is outside \(0, 2.0\]"),
])
def test_malformed_vantages_are_refused(values, reason):
    with pytest.raises(ValueError, match=reason):
        Vantage.parse(values)
    assert Vantage.parse([10.0, 50.0, 0.4]) == Vantage(10.0, 50.0, 0.4)
