"""The category list, the families that SimSNARE's folds keep together, and build_object."""

from __future__ import annotations

import zlib
from collections.abc import Callable
from functools import partial

import numpy as np

from . import furniture, misc, vessels
from .builder import ALL_COLORS, FURNITURE_COLORS, Builder
from .checks import check_look, look_faults
from .model import ObjectModel

Recipe = Callable[[Builder], None]

CATEGORIES: dict[str, tuple[Recipe, tuple[str, ...]]] = {
    **{name: (partial(vessels.build_vessel, recipe=r), ALL_COLORS) for name, r in vessels.RECIPES.items()},
    **{name: (partial(furniture.build_legged, recipe=r), FURNITURE_COLORS) for name, r in furniture.LEGGED.items()},
    **{name: (partial(furniture.build_case, recipe=r), FURNITURE_COLORS if name in
              ("cabinet", "drawer_unit", "nightstand", "bookshelf", "chest") else ALL_COLORS)
       for name, r in furniture.CASES.items()},
    "lamp": (misc.build_lamp, ALL_COLORS),
    "hammer": (misc.build_hammer, FURNITURE_COLORS + ("red", "yellow", "blue")),
    "spatula": (misc.build_spatula, ALL_COLORS),
    "pan": (misc.build_pan, ("black", "gray", "red", "blue", "white")),
}

# Closely related categories stay in one family; a family goes to one fold as a whole.
FAMILIES: dict[str, tuple[str, ...]] = {
    "drinkware": ("mug", "cup", "teapot", "kettle", "pitcher", "watering_can"),
    "containers": ("jar", "vase", "bowl", "bucket", "pot", "can", "bottle", "trash_can", "flowerpot"),
    "seating_and_tables": ("chair", "armchair", "stool", "bench", "table", "desk", "side_table"),
    "storage": ("cabinet", "drawer_unit", "nightstand", "bookshelf", "box", "chest", "suitcase"),
    "appliances": ("speaker", "monitor", "radio", "computer_tower", "microwave", "toaster", "lamp"),
    "tools": ("hammer", "spatula", "pan"),
}


REDRAWS = 5


def object_id(category: str, seed: int) -> str:
    return f"{category}_{seed:05d}"


def build_object(category: str, seed: int) -> ObjectModel:
    """The object of this category and seed; the same arguments always give the same object.

    A draw that does not look like its category (checks.LOOKS: a recipe's ranges sometimes meet at a
    boundary) is drawn again from a generator of its own, up to REDRAWS times; ValueError (check_look)
    where the last draw still does not."""
    if category not in CATEGORIES:
        raise KeyError(f"unknown category {category!r}; known: {', '.join(sorted(CATEGORIES))}")
    recipe, palette = CATEGORIES[category]
    for attempt in range(REDRAWS + 1):
        rng = np.random.default_rng([zlib.crc32(category.encode()), seed, *([attempt] if attempt else [])])
        builder = Builder(rng, palette)
        recipe(builder)
        model = builder.finish(object_id(category, seed), category, seed)
        if not look_faults(model):
            break
    check_look(model)
    return model
