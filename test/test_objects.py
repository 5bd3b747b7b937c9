"""The procedural object library: deterministic, within the robot's size limits, loadable into pybullet."""

import numpy as np
import pybullet as p
import pytest

from snare_ros.sim.objects import CATEGORIES, FAMILIES, build_object, spawn_object
from snare_ros.sim.objects.model import MAX_FOOTPRINT_M, MAX_HEIGHT_M

SEEDS = range(3)


def test_enough_categories_each_in_one_family():
    assert len(CATEGORIES) >= 30
    members = [c for family in FAMILIES.values() for c in family]
    assert sorted(members) == sorted(CATEGORIES)


@pytest.mark.parametrize("category", sorted(CATEGORIES))
def test_same_seed_same_object_and_within_limits(category):
    for seed in SEEDS:
        a, b = build_object(category, seed), build_object(category, seed)
        assert a.object_id == b.object_id and a.attributes == b.attributes
        assert all(np.array_equal(x.mesh.vertices, y.mesh.vertices) and x.color == y.color
                   for x, y in zip(a.parts, b.parts, strict=True))
        lo, hi = a.bounds
        assert lo[2] == pytest.approx(0.0, abs=1e-9)
        assert hi[2] <= MAX_HEIGHT_M + 1e-6
        assert max(hi[0] - lo[0], hi[1] - lo[1]) <= MAX_FOOTPRINT_M + 1e-6
        assert a.attributes["color"] in a.attributes["colors"]


def test_seeds_give_different_objects():
    attributes = [build_object("chair", seed).attributes for seed in range(6)]
    assert len({repr(a) for a in attributes}) == 6


@pytest.fixture()
def plane_world():
    client = p.connect(p.DIRECT)
    p.setGravity(0, 0, -9.81, physicsClientId=client)
    plane = p.createMultiBody(0, p.createCollisionShape(p.GEOM_PLANE, physicsClientId=client),
                              physicsClientId=client)
    yield client, plane
    p.disconnect(client)


@pytest.mark.parametrize("category", ["mug", "chair", "lamp", "bottle", "drawer_unit", "hammer", "bookshelf"])
def test_spawned_object_rests_upright_and_segments_as_one_body(plane_world, category):
    client, plane = plane_world
    model = build_object(category, 1)
    body = spawn_object(client, model, (0.5, 0.0), 0.7)
    for _ in range(480):
        p.stepSimulation(physicsClientId=client)
    position, orientation = p.getBasePositionAndOrientation(body, physicsClientId=client)
    up = np.asarray(p.getMatrixFromQuaternion(orientation)).reshape(3, 3)[:, 2]
    assert up[2] > 0.99, f"{category} tipped over: up axis {up}"
    assert np.hypot(position[0] - 0.5, position[1]) < 0.01
    lowest = min(p.getAABB(body, link, physicsClientId=client)[0][2] for link in range(-1, len(model.parts) - 1))
    assert -0.003 < lowest < 0.005

    view = p.computeViewMatrix([0.9, 0.0, 0.35], [0.5, 0.0, 0.05], [0, 0, 1])
    projection = p.computeProjectionMatrixFOV(45, 1.0, 0.05, 3.0)
    _, _, _, _, seg = p.getCameraImage(160, 160, view, projection, renderer=p.ER_TINY_RENDERER,
                                       flags=p.ER_SEGMENTATION_MASK_OBJECT_AND_LINKINDEX, physicsClientId=client)
    ids = np.asarray(seg, np.int64)
    ids = np.where(ids >= 0, ids & ((1 << 24) - 1), -1)
    assert (ids == body).sum() > 50
    assert set(np.unique(ids)) <= {-1, plane, body}
