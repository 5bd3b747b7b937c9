"""Segmentation against the simulated Panda's camera: random scenes with touching objects, two vantages."""

import numpy as np
import pybullet as p
import pytest

from snare_ros.perception import Segmenter
from snare_ros.perception.evaluation import evaluate_scene, random_scene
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
