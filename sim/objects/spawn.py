"""Loading an ObjectModel into a pybullet client as one multibody with a link per part."""

from __future__ import annotations

import numpy as np
import pybullet as p

from .model import ObjectModel

BODY_DENSITY_KG_M3 = 300.0
FILL_FRACTION = 0.5  # of a part's bounding box; a cheap stand-in for its volume
MIN_PART_MASS_KG = 0.005
DROP_CLEARANCE_M = 0.001


def spawn_object(client_id: int, model: ObjectModel, xy: tuple[float, float], yaw: float) -> int:
    """Load model standing on the plane z = 0 at xy turned by yaw (radians); returns the body id.

    Every part has its own colour and convex collision shape; all parts are fixed to the first, so
    the segmentation buffer shows the one body id on every pixel of the object. The base's inertial
    frame sits on the object's vertical axis, so getBasePositionAndOrientation gives the object's
    x, y and yaw (its z is the first part's mid-height, not 0).

    Meshes go to pybullet as arrays, not lists: pybullet keeps a reference to every row of a mesh
    argument. Rows of a list are lists, which the garbage collector scans in every full collection (a
    scene load left 14,000 of them, and the sim process's full collections grew to 0.17 s); rows of an
    array are not scanned.
    """
    visuals, collisions, masses, centres = [], [], [], []
    for part in model.parts:
        vertices, indices, normals = part.render_arrays()
        visuals.append(p.createVisualShape(p.GEOM_MESH, vertices=vertices, indices=indices, normals=normals,
                                           rgbaColor=part.rgba, physicsClientId=client_id))
        collisions.append(p.createCollisionShape(p.GEOM_MESH, vertices=np.asarray(part.mesh.vertices, float),
                                                 physicsClientId=client_id))
        masses.append(max(float(np.prod(part.mesh.extents)) * FILL_FRACTION * BODY_DENSITY_KG_M3, MIN_PART_MASS_KG))
        centres.append(np.asarray(part.mesh.bounds).mean(axis=0).tolist())
    links = len(model.parts) - 1
    return p.createMultiBody(
        baseMass=masses[0], baseCollisionShapeIndex=collisions[0], baseVisualShapeIndex=visuals[0],
        basePosition=[xy[0], xy[1], DROP_CLEARANCE_M], baseOrientation=p.getQuaternionFromEuler([0, 0, yaw]),
        baseInertialFramePosition=[0.0, 0.0, centres[0][2]],
        linkMasses=masses[1:], linkCollisionShapeIndices=collisions[1:], linkVisualShapeIndices=visuals[1:],
        linkPositions=[[0, 0, 0]] * links, linkOrientations=[[0, 0, 0, 1]] * links,
        linkInertialFramePositions=centres[1:], linkInertialFrameOrientations=[[0, 0, 0, 1]] * links,
        linkParentIndices=[0] * links, linkJointTypes=[p.JOINT_FIXED] * links,
        linkJointAxis=[[0, 0, 1]] * links, physicsClientId=client_id)
