"""Segmentation against the simulated Panda's camera: touching and stacked objects, multi-coloured SimSNARE objects."""

import numpy as np
import pybullet as p
import pytest

from snare_ros.perception import Segmenter
from snare_ros.perception.evaluation import evaluate_scene, evaluate_views, place_procedural, random_scene
from snare_ros.sim.objects.categories import build_object
from snare_ros.sim.objects.model import ObjectModel
from snare_ros.sim.scene import Scene, SceneObject
from snare_ros.sim.world import SimWorld

SECOND_VANTAGES = ("left", "right", "left_high", "right_high", "top")


@pytest.fixture(scope="module")
def world():
    w = SimWorld()
    yield w
    w.close()


@pytest.mark.parametrize("seed", range(4))
def test_random_scene_with_touching_objects(world, seed):
    rng = np.random.default_rng(100 + seed)
    scene = random_scene(rng, count=2 + seed % 4, touching=True)
    vantages = ["initial", SECOND_VANTAGES[(seed + 1) % len(SECOND_VANTAGES)]]
    result = evaluate_scene(world, Segmenter(), scene, vantages, tolerance_m=0.04)
    first, second = (world.objects[o.name] for o in scene.objects[:2])
    assert p.getClosestPoints(first, second, 0.005, physicsClientId=world.client), "the pair must touch"
    for view in result.views:
        assert view.predicted == view.visible, f"{view.vantage}: {view.predicted} found, {view.visible} visible"
        assert min(view.ious) > 0.8 and np.mean(view.ious) > 0.9, f"{view.vantage}: IoUs {view.ious}"
        assert np.median(view.centroid_errors) < 0.01
    assert result.changed_id == 0 and result.same_id >= len(scene.objects) - 1


def test_a_block_stacked_on_another_is_a_second_object(world):
    scene = Scene((SceneObject("base", 0.5, 0.0, 0.3, "box", (0.08, 0.08, 0.06), (0.2, 0.3, 0.8)),))
    world.load_scene(scene)
    block = p.createMultiBody(0, -1, p.createVisualShape(p.GEOM_BOX, halfExtents=[0.025, 0.025, 0.02],
                                                         rgbaColor=[0.9, 0.7, 0.1, 1], physicsClientId=world.client),
                              [0.5, 0.0, 0.06 + 0.02], p.getQuaternionFromEuler([0, 0, 0.8]),
                              physicsClientId=world.client)
    bodies = {world.objects["base"]: "box", block: "box"}
    result = evaluate_views(world, Segmenter(), bodies, ["initial", "left"], tolerance_m=0.04)
    # The block is no scene object, so clear_scene would leave it floating into the next test's scene.
    p.removeBody(block, physicsClientId=world.client)
    for view in result.views:
        assert [pieces for _, pieces in view.pieces] == [1, 1], f"{view.vantage}: {view.predicted} found"
    assert result.changed_id == 0


def multi_coloured(category: str) -> ObjectModel:
    """The first object of category whose parts are not all one colour."""
    return next(m for m in (build_object(category, seed) for seed in range(100)) if len({p.color for p in m.parts}) > 1)


@pytest.mark.parametrize("categories", [("spatula", "kettle", "mug"), ("pitcher", "chair"),
                                        ("lamp", "hammer", "watering_can")])
def test_multi_coloured_objects_come_back_one_candidate_each(world, categories):
    bodies = place_procedural(world, np.random.default_rng(3), [multi_coloured(c) for c in categories])
    result = evaluate_views(world, Segmenter(), bodies, ["initial", "left_high"], tolerance_m=0.04)
    for view in result.views:
        assert all(pieces == 1 for _, pieces in view.pieces), f"{view.vantage}: {view.pieces}"
        assert np.mean(view.ious) > 0.9, f"{view.vantage}: IoUs {view.ious}"
    assert result.changed_id == 0
