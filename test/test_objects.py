"""The procedural object library: deterministic, within the robot's size limits, loadable into pybullet."""

import gc

import numpy as np
import pybullet as p
import pytest

from snare_ros.sim.objects import CATEGORIES, FAMILIES, build_object, spawn_object
from snare_ros.sim.objects.checks import LOOKS, check_look, look_faults
from snare_ros.sim.objects.model import MAX_FOOTPRINT_M, MAX_HEIGHT_M

SEEDS = range(3)
LOOK_SEEDS = range(40)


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


def test_every_category_has_a_look():
    assert sorted(LOOKS) == sorted(CATEGORIES)


@pytest.mark.parametrize("category", sorted(CATEGORIES))
def test_every_seed_looks_like_its_category(category):
    for seed in LOOK_SEEDS:
        model = build_object(category, seed)
        assert look_faults(model) == [], model.object_id


@pytest.mark.parametrize(("built", "called", "fault"), [
    ("bucket", "kettle", "no spout"), ("pot", "bowl", "has a handle"), ("box", "chest", "no latch"),
    ("bowl", "pan", "no handle"), ("pot", "pan", "body_aspect"), ("chest", "box", "flat_lid"),
    ("pitcher", "mug", "has a spout"), ("bottle", "can", "neck")])
def test_an_object_that_looks_like_another_category_is_refused(built, called, fault):
    model = next(m for m in (build_object(built, seed) for seed in range(20))
                 if any(fault in f for f in look_faults(_renamed(m, called))))
    with pytest.raises(ValueError, match=fault):
        check_look(_renamed(model, called))


def _renamed(model, category):
    model.category = category
    return model


def test_parts_of_one_role_have_the_colour_the_attributes_give():
    model = build_object("chair", 0)
    legs = [p for p in model.parts if p.role == "leg"]
    legs[0].color = next(c for c in ("red", "blue") if c != legs[1].color)
    with pytest.raises(ValueError, match="leg drawn"):
        check_look(model)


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


def test_spawning_leaves_nothing_for_the_garbage_collector_to_scan(plane_world):
    """pybullet keeps a reference to every row of a mesh argument; as list rows they piled up in every
    process that loads scenes and made each full collection slower (0.17 s after five scenes)."""
    client, _ = plane_world
    model = build_object("drawer_unit", 3)
    spawn_object(client, model, (0.5, 0.0), 0.0)
    gc.collect()
    before = len(gc.get_objects())
    for _ in range(5):
        spawn_object(client, model, (0.5, 0.0), 0.0)
    gc.collect()
    vertices = sum(len(part.render_arrays()[0]) for part in model.parts)
    assert len(gc.get_objects()) - before < 0.05 * 5 * vertices
