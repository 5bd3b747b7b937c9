"""A dataset's objects side by side in front of the Panda at random orientations, as the paper's robot
experiment sets them out: the robot benchmarks and the robot-view training data place them the same way."""

from __future__ import annotations

import math
import random
from collections.abc import Sequence
from pathlib import Path

from .scene import Scene, SceneError, SceneObject
from .world import SimWorld

TABLE_X_M = 0.5
PLACES_Y_M = (-0.085, 0.085)
PLACEMENT_DRAWS = 20


def tabletop_scene(objects: Sequence[str], rng: random.Random, dataset: Path) -> Scene:
    """The objects (at most two) at their places, each turned by a yaw drawn from rng."""
    if len(objects) > len(PLACES_Y_M):
        raise ValueError(f"at most {len(PLACES_Y_M)} objects fit the table's places, got {len(objects)}")
    yaws = [rng.uniform(-math.pi, math.pi) for _ in objects]
    placed = zip(objects, PLACES_Y_M, yaws, strict=False)
    return Scene(tuple(SceneObject(o, TABLE_X_M, y, yaw, dataset_id=o) for o, y, yaw in placed),
                 str(dataset.resolve()))


def load_tabletop(world: SimWorld, objects: Sequence[str], rng: random.Random, dataset: Path) -> int:
    """Load the objects, drawing the orientations again while two of them would overlap (the sim refuses such a
    scene); how many draws were refused."""
    for refused in range(PLACEMENT_DRAWS):
        try:
            world.load_scene(tabletop_scene(objects, rng, dataset))
            return refused
        except SceneError:
            continue
    raise SceneError(f"no placement of {tuple(objects)} without an overlap in {PLACEMENT_DRAWS} draws")
