"""Procedural tabletop objects in named categories, built deterministically from (category, seed).

build_object(category, seed) -> ObjectModel (coloured mesh parts plus the attributes referring
expressions are checked against); spawn_object(client_id, model, xy, yaw) -> pybullet body id.
Objects are toy-sized for the robot's table: at most 0.15 m across and 0.25 m tall, bottom at z = 0,
canonical front facing +x.
"""

from .categories import CATEGORIES, FAMILIES, build_object, object_id
from .model import COLOR_SYNONYMS, PALETTE, ObjectModel, Part
from .spawn import spawn_object

__all__ = ["CATEGORIES", "COLOR_SYNONYMS", "FAMILIES", "PALETTE", "ObjectModel", "Part", "build_object",
           "object_id", "spawn_object"]
