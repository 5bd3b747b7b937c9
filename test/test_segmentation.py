"""Segmentation library without ROS: geometry, table plane, instance splitting, ids, frame assembly, bad input."""

import numpy as np
import pybullet as p
import pytest
from scipy.spatial.transform import Rotation

from snare_ros.parameters import build, schema
from snare_ros.perception import ObjectTracker, Segmenter, SegmenterConfig
from snare_ros.perception.geometry import world_points
from snare_ros.perception.instances import SplitConfig, split_instances
from snare_ros.perception.segmenter import ground_truth_masks
from snare_ros.perception.sync import DropOldestQueue, StampMatcher
from snare_ros.perception.table import fit_table_plane
from snare_ros.sim.camera import render
from snare_ros.sim.geometry import Pose
from snare_ros.sim.scene import Scene, SceneObject
from snare_ros.sim.world import SimWorld

SCENE = Scene((SceneObject("red", 0.5, -0.08, 0.3, "box", (0.06, 0.04, 0.12), (0.8, 0.1, 0.1)),
               SceneObject("blue", 0.55, 0.06, 0.0, "cylinder", (0.07, 0.07, 0.09), (0.1, 0.2, 0.8)),
               SceneObject("green", 0.42, 0.05, 0.0, "sphere", (0.05,) * 3, (0.1, 0.7, 0.2))))


@pytest.fixture(scope="module")
def world():
    w = SimWorld()
    w.load_scene(SCENE)
    w.move_camera(w.vantage_pose("initial"))
    yield w
    w.close()


@pytest.fixture(scope="module")
def frame(world):
    return world.capture()


def segment(world, frame, depth=None, body_ids=None):
    return Segmenter().segment(frame.rgb, frame.depth if depth is None else depth, world.config.camera.matrix,
                               frame.camera_pose, body_ids)


def test_world_points_invert_the_projection(world, frame):
    k = world.config.camera.matrix
    pose = frame.camera_pose
    v, u = 300, 410
    target = world_points(frame.depth, k, pose)[v, u]
    camera = pose.rotation.T @ (target - pose.position)
    projected = k @ camera / camera[2]
    assert projected[:2] == pytest.approx([u, v], abs=1e-3)
    assert camera[2] == pytest.approx(frame.depth[v, u], abs=1e-4)


def plane_points(rng, normal, offset, count):
    normal = np.asarray(normal, float) / np.linalg.norm(normal)
    basis = np.linalg.svd(normal[None, :])[2][1:]
    uv = rng.uniform(-0.5, 0.5, size=(count, 2))
    return uv @ basis - offset * normal


def test_table_plane_is_found_tilted_and_raised_among_clutter():
    rng = np.random.default_rng(1)
    normal = Rotation.from_euler("x", 8, degrees=True).apply([0, 0, 1])
    table = plane_points(rng, normal, -0.2, 6000)
    clutter = rng.uniform([-0.5, -0.5, 0.2], [0.5, 0.5, 0.5], size=(3000, 3))
    plane = fit_table_plane(np.vstack([table, clutter]), 0.005, 150, 25.0, 0.05, rng)
    assert np.degrees(np.arccos(plane.normal @ normal)) < 0.5
    assert plane.height(np.array([0.0, 0.0, 0.3])) == pytest.approx(0.3 - 0.2 / normal[2], abs=0.003)


def test_a_wall_is_no_table():
    rng = np.random.default_rng(2)
    wall = plane_points(rng, [1.0, 0.0, 0.0], 0.3, 5000)
    assert fit_table_plane(wall, 0.005, 150, 25.0, 0.05, rng) is None


def test_table_moved_down_is_still_the_table():
    w = SimWorld()
    try:
        p.resetBasePositionAndOrientation(w.table, [0.45, 0.0, -0.025 - 0.05], [0, 0, 0, 1], physicsClientId=w.client)
        w.load_scene(SCENE)
        w.move_camera(w.vantage_pose("initial"))
        f = w.capture()
        result = segment(w, f)
        assert result.table.height(np.array([0.0, 0.0, -0.05])) == pytest.approx(0.0, abs=0.003)
        assert len(result.detections) == 3
    finally:
        w.close()


def test_camera_rolled_about_its_axis_sees_the_same_objects(world, frame):
    rolled = frame.camera_pose * Pose.of((0, 0, 0), Rotation.from_euler("z", 35, degrees=True).as_quat())
    result = segment(world, render(world.client, world.config.camera, rolled))
    assert len(result.detections) == 3


def grid_points(shape, height):
    """World points on a 1 mm grid at the given heights above the table (at z = 0)."""
    ys, xs = np.mgrid[:shape[0], :shape[1]].astype(np.float32) * 0.001
    return np.stack([xs, ys, height], axis=-1)


def standing(candidate):
    """Heights of things standing on the table seen from the side: 8 cm at candidate's top row, 4 mm at its bottom."""
    rows = np.flatnonzero(candidate.any(axis=1))
    heights = np.zeros(candidate.shape[0], np.float32)
    heights[rows[0]:rows[-1] + 1] = np.linspace(0.08, 0.004, rows[-1] + 1 - rows[0])
    return np.where(candidate, heights[:, None], 0.0).astype(np.float32)


def flat_scene(colour_right, depth_right):
    """Two 40x40 squares side by side on a 100x120 image, at depth 0.5 (left) and depth_right."""
    depth = np.full((100, 120), 0.6, np.float32)
    rgb = np.full((100, 120, 3), (150, 120, 100), np.uint8)
    candidate = np.zeros((100, 120), bool)
    candidate[30:70, 20:100] = True
    depth[30:70, 20:60], depth[30:70, 60:100] = 0.5, depth_right
    rgb[30:70, 20:60], rgb[30:70, 60:100] = (200, 30, 30), colour_right
    return candidate, depth, rgb


@pytest.mark.parametrize(("colour", "depth", "count"), [
    ((30, 30, 200), 0.5, 2),  # touching, another colour: colour separates
    ((200, 30, 30), 0.45, 2),  # touching, same colour, nearer: the depth jump separates
    ((100, 15, 15), 0.5, 1),  # same hue, darker (a shaded face of one object): stays one
    ((200, 30, 30), 0.5, 1),  # same colour, same depth: nothing tells them apart
])
def test_touching_objects_split_where_depth_or_colour_allows(colour, depth, count):
    candidate, depth_image, rgb = flat_scene(colour, depth)
    height = standing(candidate)
    masks = split_instances(candidate, depth_image, rgb, grid_points(candidate.shape, height), height, SplitConfig())
    assert len(masks) == count
    assert sum(int(m.sum()) for m in masks) == int(candidate.sum())
    if count == 2:
        assert {int(m[:, 20:60].sum()) for m in masks} == {0, 1600}


def test_a_part_that_does_not_reach_the_table_joins_what_it_touches():
    candidate, depth, rgb = flat_scene((30, 30, 200), 0.5)  # a blue lid at 10-12 cm on a red jar
    height = np.zeros(candidate.shape, np.float32)
    height[30:70, 20:60], height[30:70, 60:100] = 0.05, 0.11
    height[30:70, 20:22] = 0.004
    masks = split_instances(candidate, depth, rgb, grid_points(candidate.shape, height), height, SplitConfig())
    assert len(masks) == 1 and masks[0].sum() == candidate.sum()


def test_a_part_held_from_below_joins_its_support():
    candidate, depth, rgb = flat_scene((30, 30, 200), 0.4)  # a lamp shade seen in front of its base
    height = np.where(candidate, 0.004, 0.0).astype(np.float32)
    height[30:70, 60:100] = 0.2
    points = grid_points(candidate.shape, height)
    points[30:70, 60:100, :2] = points[30:70, 20:60, :2]  # the shade's footprint lies over the base
    assert len(split_instances(candidate, depth, rgb, points, height, SplitConfig())) == 1
    points[30:70, 60:100, 0] += 0.1  # not over it: two objects
    assert len(split_instances(candidate, depth, rgb, points, height, SplitConfig())) == 2


def test_a_patch_inside_one_region_joins_it():
    candidate, depth, rgb = flat_scene((200, 30, 30), 0.5)  # one red object with a blue label on it
    rgb[45:55, 70:85] = (30, 30, 200)
    height = standing(candidate)
    masks = split_instances(candidate, depth, rgb, grid_points(candidate.shape, height), height, SplitConfig())
    assert len(masks) == 1


def test_a_flat_part_on_the_table_joins_what_it_touches():
    candidate, depth, rgb = flat_scene((30, 30, 200), 0.5)  # a red handle 8 mm high, a blue blade 3-5 mm
    height = np.where(candidate, 0.008, 0.0).astype(np.float32)
    height[30:70, 60:100] = np.linspace(0.003, 0.005, 40)[None, :]
    masks = split_instances(candidate, depth, rgb, grid_points(candidate.shape, height), height, SplitConfig())
    assert len(masks) == 1 and masks[0].sum() == candidate.sum()


def test_a_thin_part_off_the_table_joins_the_body_it_hangs_from_across_a_depth_jump():
    candidate, depth, rgb = flat_scene((30, 30, 200), 0.5)  # a red body, and a blue handle 2 mm beside it
    candidate[:, 60:] = False
    candidate[35:55, 62:68] = True
    depth[35:55, 62:68] = 0.45
    rgb[35:55, 62:68] = (30, 30, 200)
    height = standing(candidate)
    height[35:55, 62:68] = np.linspace(0.06, 0.03, 20)[:, None]
    points = grid_points(candidate.shape, height)
    masks = split_instances(candidate, depth, rgb, points, height, SplitConfig())
    assert len(masks) == 1 and masks[0].sum() == candidate.sum()
    points[35:55, 62:68, 0] += 0.06  # 6 cm away: another thing, not a handle of this body
    assert len(split_instances(candidate, depth, rgb, points, height, SplitConfig())) == 2


def test_a_thin_part_seen_behind_the_body_joins_it_where_they_touch_in_3d():
    candidate, depth, rgb = flat_scene((30, 30, 200), 0.5)  # a red body, a blue handle behind its edge
    candidate[:, 60:] = False
    candidate[35:55, 60:66] = True
    depth[35:55, 60:66] = 0.56
    rgb[35:55, 60:66] = (30, 30, 200)
    height = standing(candidate)
    height[35:55, 60:66] = height[35:55, 59:60]
    points = grid_points(candidate.shape, height)
    masks = split_instances(candidate, depth, rgb, points, height, SplitConfig())
    assert len(masks) == 1 and masks[0].sum() == candidate.sum()
    points[35:55, 60:66, 0] += 0.03  # 3 cm behind: the top of another thing that the body hides
    assert len(split_instances(candidate, depth, rgb, points, height, SplitConfig())) == 2


def test_a_leg_joins_the_seat_standing_over_its_top():
    candidate, depth, rgb = flat_scene((200, 30, 30), 0.5)  # a red seat on a red front leg
    candidate[40:, :] = False
    height = np.where(candidate, 0.085, 0.0).astype(np.float32)
    candidate[40:70, 30:34] = True
    height[40:70, 30:34] = np.linspace(0.08, 0.004, 30)[:, None]
    candidate[43:70, 80:84] = True  # a blue back leg behind the seat, its top hidden 3 cm under it
    depth[43:70, 80:84] = 0.55
    rgb[43:70, 80:84] = (30, 30, 200)
    height[43:70, 80:84] = np.linspace(0.055, 0.004, 27)[:, None]
    points = grid_points(candidate.shape, height)
    points[43:70, 80:84, 1] = 0.035
    masks = split_instances(candidate, depth, rgb, points, height, SplitConfig())
    assert len(masks) == 1 and masks[0].sum() == candidate.sum()
    points[43:70, 80:84, 1] = 0.09  # 5 cm past the seat's edge: a post of its own
    assert len(split_instances(candidate, depth, rgb, points, height, SplitConfig())) == 2


def test_a_region_seen_through_an_opening_within_the_footprint_is_the_inside():
    candidate, depth, rgb = flat_scene((200, 30, 30), 0.5)  # a red vase, its dark inside seen through the neck
    candidate[:, 60:] = False
    height = standing(candidate)
    depth[40:60, 30:54] = 0.6
    rgb[40:60, 30:54] = (40, 30, 60)
    height[40:60, 30:54] = np.linspace(0.025, 0.004, 20)[:, None]
    points = grid_points(candidate.shape, height)
    masks = split_instances(candidate, depth, rgb, points, height, SplitConfig())
    assert len(masks) == 1 and masks[0].sum() == candidate.sum()
    points[40:60, 30:54, 0] += 0.1  # far behind the vase, seen past it: another object
    assert len(split_instances(candidate, depth, rgb, points, height, SplitConfig())) == 2


def test_specks_are_dropped():
    candidate = np.zeros((50, 50), bool)
    candidate[10:15, 10:15] = True
    rgb = np.full((50, 50, 3), 200, np.uint8)
    height = np.where(candidate, 0.05, 0.0).astype(np.float32)
    assert split_instances(candidate, np.full((50, 50), 0.5, np.float32), rgb, grid_points((50, 50), height),
                           height, SplitConfig(min_pixels=80)) == []


def test_the_config_is_a_parameter_schema_with_the_node_names_and_checks():
    names = {e.name for e in schema(SegmenterConfig)}
    assert {"min_object_pixels", "enclosed_share", "depth_jump_m", "crop_size", "min_depth_m"} <= names
    assert build(SegmenterConfig, {"min_object_pixels": 50}).split.min_pixels == 50
    with pytest.raises(ValueError, match="min_depth_m"):
        build(SegmenterConfig, {"min_depth_m": 3.0})
    with pytest.raises(ValueError, match=r"enclosed_share must be in \[0, 1\]"):
        build(SegmenterConfig, {"enclosed_share": 1.5})


def test_segmenting_a_sim_view_finds_every_object_with_its_true_mask(world, frame):
    result = segment(world, frame)
    assert len(result.detections) == 3
    for detection in result.detections:
        bodies, counts = np.unique(frame.segmentation[detection.mask], return_counts=True)
        truth = frame.segmentation == bodies[np.argmax(counts)]
        assert (truth & detection.mask).sum() / (truth | detection.mask).sum() > 0.95
        assert detection.crop.shape == (224, 224, 3)
        assert not detection.truncated


def test_empty_table_gives_no_objects_but_a_table():
    w = SimWorld()
    try:
        w.move_camera(w.vantage_pose("initial"))
        result = segment(w, w.capture())
        assert result.table is not None
        assert result.detections == []
    finally:
        w.close()


def test_objects_cut_by_the_border_are_flagged(world, frame):
    panned = frame.camera_pose * Pose.of((0, 0, 0), Rotation.from_euler("y", 28, degrees=True).as_quat())
    view = render(world.client, world.config.camera, panned)
    border = np.concatenate([view.segmentation[[0, -1]].ravel(), view.segmentation[:, [0, -1]].ravel()])
    result = segment(world, view)
    assert len(result.detections) == 3
    for detection in result.detections:
        bodies, counts = np.unique(view.segmentation[detection.mask], return_counts=True)
        assert detection.truncated == (bodies[np.argmax(counts)] in border)
    assert sum(d.truncated for d in result.detections) == 2


def test_floating_and_off_table_things_are_ignored():
    w = SimWorld()
    try:
        w.load_scene(Scene((SCENE.objects[0],)))
        box = p.createVisualShape(p.GEOM_BOX, halfExtents=[0.03] * 3, rgbaColor=[0.9, 0.9, 0.1, 1],
                                  physicsClientId=w.client)
        p.createMultiBody(0, -1, box, [0.5, 0.1, 0.42], physicsClientId=w.client)  # above the table
        p.createMultiBody(0, -1, box, [1.05, 0.0, 0.03], physicsClientId=w.client)  # beside it
        w.move_camera(w.vantage_pose("top"))
        top = w.capture()
        w.move_camera(w.vantage_pose("initial"))
        initial = w.capture()
        assert len(np.unique(top.segmentation)) > 3 or len(np.unique(initial.segmentation)) > 3
        assert len(segment(w, top).detections) == 1
        assert len(segment(w, initial).detections) == 1
    finally:
        w.close()


@pytest.mark.parametrize("corrupt", ["nan", "zero", "negative", "inf", "far"])
def test_bad_depth_values_are_no_returns(world, frame, corrupt):
    rng = np.random.default_rng(3)
    depth = frame.depth.copy()
    value = {"nan": np.nan, "zero": 0.0, "negative": -1.0, "inf": np.inf, "far": 1e6}[corrupt]
    depth[rng.random(depth.shape) < 0.05] = value
    assert len(segment(world, frame, depth).detections) == 3


def test_no_usable_depth_gives_no_table_and_no_objects(world, frame):
    result = segment(world, frame, np.full_like(frame.depth, np.nan))
    assert result.table is None and result.detections == []


def test_frames_whose_sizes_differ_are_refused(world, frame):
    with pytest.raises(ValueError, match="depth image is"):
        segment(world, frame, frame.depth[:-10])
    with pytest.raises(ValueError, match="segmentation image"):
        segment(world, frame, body_ids=frame.segmentation[:, :-1])


def test_ground_truth_mode_uses_the_body_masks_and_skips_table_and_robot(world, frame):
    result = segment(world, frame, body_ids=frame.segmentation)
    truth = {name: frame.segmentation == body for name, body in world.objects.items()}
    assert len(result.detections) == 3
    assert all(any((d.mask == mask).all() for mask in truth.values()) for d in result.detections)
    masks = ground_truth_masks(frame.segmentation, np.ones_like(frame.depth, bool), 80)
    assert len(masks) > 3  # with everything a candidate, table/background come back: the height test matters


def test_tracker_keeps_ids_for_near_positions_and_gives_new_ones_otherwise():
    tracker = ObjectTracker(0.03)
    first = tracker.assign([np.array([0.5, 0.0, 0.1]), np.array([0.5, 0.1, 0.1])])
    assert first == [1, 2]
    assert tracker.assign([np.array([0.51, 0.1, 0.1]), np.array([0.49, 0.0, 0.1]), np.array([0.3, 0.0, 0.1])]) \
        == [2, 1, 3]
    assert tracker.assign([np.array([0.5, 0.05, 0.1])]) == [4]  # between two objects, near neither
    tracker.reset()
    assert tracker.assign([np.array([0.5, 0.0, 0.1])]) == [1]


def test_tracker_never_gives_one_id_twice_in_a_view():
    tracker = ObjectTracker(0.05)
    tracker.assign([np.array([0.5, 0.0, 0.1])])
    assert sorted(tracker.assign([np.array([0.5, 0.01, 0.1]), np.array([0.5, -0.01, 0.1])])) == [1, 2]


def test_stamp_matcher_joins_parts_and_stays_bounded():
    matcher = StampMatcher(("color", "depth"), capacity=3)
    assert matcher.add("color", 1, "c1") is None
    for stamp in range(2, 7):
        matcher.add("color", stamp, f"c{stamp}")
    assert len(matcher.pending) == 3 and matcher.discarded == 3
    assert matcher.add("depth", 5, "d5") == {"color": "c5", "depth": "d5"}
    assert list(matcher.pending) == [6]  # 4 was older than the completed frame: it will not complete
    assert matcher.last_missing == {"depth"}
    with pytest.raises(KeyError):
        matcher.add("pose", 6, "p6")


def test_queue_drops_the_oldest_when_full():
    queue = DropOldestQueue(2)
    for item in range(5):
        queue.put(item)
    assert queue.dropped == 3
    assert [queue.get(0.0), queue.get(0.0), queue.get(0.0)] == [3, 4, None]
