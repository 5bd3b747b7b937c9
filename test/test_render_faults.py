"""Render faults a person saw in SimSNARE's views, checked on every category: speckle where two parts'
faces coincide (z-fighting: chest lids, the flat ends of curved lids), a part's face lying in another's
(shelves showing through side walls, trim lines on bookshelf tops), and parts that float free; and
the per-category sheets a person checks them on."""

import math

import cv2
import numpy as np
import pybullet as p
import pytest

from snare_ros.dataset.simsnare.render import ViewRenderer
from snare_ros.dataset.simsnare.sheets import TEXT_H, label_lines, write_sheet
from snare_ros.sim.objects import CATEGORIES, build_object, spawn_object
from snare_ros.sim.objects.model import ObjectModel
from snare_ros.sim.objects.spawn import DROP_CLEARANCE_M as DROP_M

SEEDS = range(3)
RENDER_SEEDS = range(2)
IMAGE_PX = 128
AZIMUTHS_DEG = (0, 45, 90, 135, 180)
MAX_ISOLATED_PX = 3
NEAR_M, FAR_M = 0.05, 2.0
TIE_M = 3e-5  # depth-buffer resolution at these distances is about 1e-7 m; parts sit 5e-4 m apart
AWAY = [100.0, 0.0, 0.0]
PLANE_TOL_M = 2e-5
TOUCH_TOL_M = 1e-4
MIN_SHARED_AREA_M2 = 1e-8  # 0.01 mm^2: a band 0.5 mm wide shows as a line of flicker


def coincident_faces(model: ObjectModel) -> list[str]:
    """Pairs of parts with faces in one plane, facing the same way and overlapping: the depth test
    cannot tell them apart, so which shows flickers from pixel to pixel."""
    normals = np.vstack([part.mesh.face_normals for part in model.parts])
    triangles = np.vstack([part.mesh.triangles for part in model.parts])
    owner = np.concatenate([np.full(len(part.mesh.faces), k) for k, part in enumerate(model.parts)])
    offsets = np.einsum("ij,ij->i", normals, triangles[:, 0])
    keys = np.column_stack([np.round(normals * 1000), np.round(offsets / PLANE_TOL_M)]).astype(np.int64)
    _, group = np.unique(keys, axis=0, return_inverse=True)
    group = group.reshape(-1)
    pairs = np.unique(np.column_stack([group, owner]), axis=0)
    shared = np.unique(pairs[1:, 0][pairs[1:, 0] == pairs[:-1, 0]])
    found = set()
    for g in shared:
        members = np.nonzero(group == g)[0]
        a, b = np.meshgrid(members, members, indexing="ij")
        a, b = a[owner[a] < owner[b]], b[owner[a] < owner[b]]
        flat = _in_plane(triangles[members], normals[members[0]])
        where = {m: k for k, m in enumerate(members)}
        ia, ib = np.array([where[m] for m in a]), np.array([where[m] for m in b])
        lo, hi = flat.min(axis=1), flat.max(axis=1)
        boxes_meet = np.all((lo[ia] < hi[ib]) & (lo[ib] < hi[ia]), axis=1)
        found |= {(int(owner[a[k]]), int(owner[b[k]])) for k in np.nonzero(boxes_meet)[0]
                  if _shared_area(flat[ia[k]], flat[ib[k]]) > MIN_SHARED_AREA_M2}
    return [f"{model.parts[a].role}#{a} and {model.parts[b].role}#{b}" for a, b in sorted(found)]


def _in_plane(triangles: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """(n, 3, 2) coordinates of triangles in their common plane."""
    u = np.cross(normal, [1.0, 0, 0] if abs(normal[0]) < 0.9 else [0, 1.0, 0])
    u /= np.linalg.norm(u)
    return np.stack([triangles @ u, triangles @ np.cross(normal, u)], axis=-1)


def _shared_area(ta: np.ndarray, tb: np.ndarray) -> float:
    """Area of the intersection of two 2D triangles (ta clipped by each edge of tb)."""
    def ccw(t: np.ndarray) -> np.ndarray:
        (x0, y0), (x1, y1), (x2, y2) = t
        return t if (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0) > 0 else t[::-1]

    polygon, clip = list(ccw(ta)), ccw(tb)
    for k in range(3):
        a, b = clip[k], clip[(k + 1) % 3]
        side = [float((b[0] - a[0]) * (q[1] - a[1]) - (b[1] - a[1]) * (q[0] - a[0])) for q in polygon]
        kept = []
        for n in range(len(polygon)):
            q, r, sq, sr = polygon[n], polygon[(n + 1) % len(polygon)], side[n], side[(n + 1) % len(polygon)]
            if sq >= 0:
                kept.append(q)
            if sq * sr < 0:
                kept.append(q + (r - q) * sq / (sq - sr))
        polygon = kept
        if len(polygon) < 3:
            return 0.0
    xs, ys = np.array(polygon).T
    return float(abs(np.dot(xs, np.roll(ys, -1)) - np.dot(ys, np.roll(xs, -1))) / 2)


def floating_parts(model: ObjectModel) -> list[str]:
    """Parts whose box touches no other part's box."""
    boxes = [part.mesh.bounds for part in model.parts]
    return [f"{part.role}#{k}" for k, part in enumerate(model.parts) if len(model.parts) > 1 and not any(
        np.all(boxes[k][0] <= other[1] + TOUCH_TOL_M) and np.all(other[0] <= boxes[k][1] + TOUCH_TOL_M)
        for j, other in enumerate(boxes) if j != k)]


@pytest.mark.parametrize("category", sorted(CATEGORIES))
def test_no_coincident_faces_or_floating_parts(category):
    for seed in SEEDS:
        model = build_object(category, seed)
        assert not coincident_faces(model), f"{model.object_id}: coincident faces {coincident_faces(model)}"
        assert not floating_parts(model), f"{model.object_id}: floating {floating_parts(model)}"


def isolated_pixels(seg: np.ndarray, body: int) -> int:
    """Object pixels of one part whose four neighbours all belong to one other part of the object:
    the salt-and-pepper of z-fighting (a clean edge between parts has runs, not single pixels)."""
    link = np.where((seg >= 0) & ((seg & ((1 << 24) - 1)) == body), seg >> 24, -1)
    centre = link[1:-1, 1:-1]
    up, down, left, right = link[:-2, 1:-1], link[2:, 1:-1], link[1:-1, :-2], link[1:-1, 2:]
    same = (up == down) & (up == left) & (up == right)
    return int(np.sum((centre >= 0) & (up >= 0) & same & (up != centre)))


def tied_blocks(part_depths: np.ndarray) -> int:
    """2x2 pixel blocks where the nearest surface of two parts lie at the same depth: coincident
    faces, which flicker, or a part that reaches a wall's outer face and shows through it. (Parts
    meeting at an edge tie along a line one pixel wide; that is not a fault.)"""
    if len(part_depths) < 2:
        return 0
    nearest = np.sort(part_depths, axis=0)
    tied = (nearest[0] < FAR_M * 0.99) & (nearest[1] - nearest[0] < TIE_M)
    return int(np.sum(tied[1:, 1:] & tied[:-1, 1:] & tied[1:, :-1] & tied[:-1, :-1]))


@pytest.fixture(scope="module")
def client():
    cid = p.connect(p.DIRECT)
    yield cid
    p.disconnect(cid)


def cameras(model: ObjectModel) -> list[tuple[int, list[float]]]:
    """(azimuth, view matrix): the object from 40 degrees up, filling most of the image."""
    lo, hi = model.bounds
    distance = float(np.linalg.norm(hi - lo)) / 2 / math.tan(math.radians(15))
    target = [0.0, 0.0, float(hi[2]) / 2]
    views = []
    for azimuth in AZIMUTHS_DEG:
        a, e = math.radians(azimuth), math.radians(40)
        eye = [distance * math.cos(e) * math.cos(a), distance * math.cos(e) * math.sin(a),
               target[2] + distance * math.sin(e)]
        views.append((azimuth, p.computeViewMatrix(eye, target, [0, 0, 1])))
    return views


def render_faults(client: int, model: ObjectModel) -> dict[int, tuple[int, int]]:
    """Per azimuth: isolated part pixels of the whole object's segmentation, and tied blocks of the
    parts rendered one at a time (their depths)."""
    projection = p.computeProjectionMatrixFOV(35, 1.0, NEAR_M, FAR_M)
    p.resetSimulation(physicsClientId=client)
    body = spawn_object(client, model, (0.0, 0.0), 0.0)
    alone = []
    for part in model.parts:
        vertices, indices, normals = part.render_arrays()
        shape = p.createVisualShape(p.GEOM_MESH, vertices=vertices.tolist(), indices=indices.tolist(),
                                    normals=normals.tolist(), physicsClientId=client)
        alone.append(p.createMultiBody(0, -1, shape, AWAY, physicsClientId=client))
    found = {}
    for azimuth, view in cameras(model):
        def image(v=view):
            return p.getCameraImage(IMAGE_PX, IMAGE_PX, v, projection, renderer=p.ER_TINY_RENDERER,
                                    flags=p.ER_SEGMENTATION_MASK_OBJECT_AND_LINKINDEX, physicsClientId=client)
        seg = np.asarray(image()[4], np.int64).reshape(IMAGE_PX, IMAGE_PX)
        p.resetBasePositionAndOrientation(body, AWAY, [0, 0, 0, 1], physicsClientId=client)
        depths = []
        for part_body in alone:
            p.resetBasePositionAndOrientation(part_body, [0, 0, 0], [0, 0, 0, 1], physicsClientId=client)
            buffer = np.asarray(image()[3]).reshape(IMAGE_PX, IMAGE_PX)
            depths.append(FAR_M * NEAR_M / (FAR_M - (FAR_M - NEAR_M) * buffer))
            p.resetBasePositionAndOrientation(part_body, AWAY, [0, 0, 0, 1], physicsClientId=client)
        p.resetBasePositionAndOrientation(body, [0, 0, DROP_M], [0, 0, 0, 1], physicsClientId=client)
        found[azimuth] = (isolated_pixels(seg, body), tied_blocks(np.stack(depths)))
    return found


@pytest.mark.parametrize("category", sorted(CATEGORIES))
def test_no_speckle_or_show_through_in_renders(client, category):
    for seed in RENDER_SEEDS:
        model = build_object(category, seed)
        found = render_faults(client, model)
        assert max(i for i, _ in found.values()) <= MAX_ISOLATED_PX and max(t for _, t in found.values()) == 0, \
            f"{model.object_id}: (isolated part pixels, tied blocks) by azimuth {found}"


def test_a_category_sheet_shows_every_view_of_each_object_under_its_label(tmp_path):
    with ViewRenderer(32) as renderer:
        path = write_sheet(renderer, "chest", range(2), tmp_path)
    sheet = cv2.imread(str(path))
    assert sheet.shape[:2] == (2 * (TEXT_H + 32), 8 * 32)
    lines = label_lines(build_object("chest", 0))
    assert lines[0].startswith("chest_00000") and "lid" in lines[1] and "latch" in lines[1]
