"""Accumulates an object's parts and attributes while a category recipe draws its parameters."""

from __future__ import annotations

from collections import Counter

import numpy as np
import trimesh

from .model import MAX_FOOTPRINT_M, MAX_HEIGHT_M, PALETTE, ObjectModel, Part

ALL_COLORS = tuple(PALETTE)
FURNITURE_COLORS = ("brown", "beige", "white", "black", "gray")


class Builder:
    """Recipe helper: random draws from one generator, parts with roles, and shape words.

    body_color is the recipe's main colour; the object's "color" attribute is the colour covering
    the most surface, which is what a person would name.
    """

    def __init__(self, rng: np.random.Generator, palette: tuple[str, ...] = ALL_COLORS) -> None:
        self.rng = rng
        self.palette = palette
        self.parts: list[Part] = []
        self.counts: Counter[str] = Counter()
        self.shape: set[str] = set()
        self.body_color = self.color()

    def uniform(self, low: float, high: float) -> float:
        return float(self.rng.uniform(low, high))

    def chance(self, probability: float) -> bool:
        return bool(self.rng.random() < probability)

    def pick(self, options):
        return options[int(self.rng.integers(len(options)))]

    def integer(self, low: int, high: int) -> int:
        """Uniform in low..high inclusive."""
        return int(self.rng.integers(low, high + 1))

    def color(self, differ_from: tuple[str, ...] = (), anywhere: float = 0.2) -> str:
        """A colour from the recipe's palette (sometimes from all colours), not one of differ_from."""
        pool = ALL_COLORS if self.rng.random() < anywhere else self.palette
        options = [c for c in pool if c not in differ_from] or [c for c in ALL_COLORS if c not in differ_from]
        return self.pick(options)

    def accent(self, same_probability: float) -> str:
        """A part colour: the body's with some probability, else a different one."""
        return self.body_color if self.chance(same_probability) else self.color(differ_from=(self.body_color,))

    def add(self, role: str, mesh: trimesh.Trimesh, color: str | None = None, counted: bool = True,
            flat_shaded: bool = True) -> None:
        """Add a part; counted parts are ones an expression may mention ("two handles")."""
        self.parts.append(Part(role, mesh, color or self.body_color, flat_shaded))
        if counted:
            self.counts[role] += 1

    def finish(self, object_id: str, category: str, seed: int) -> ObjectModel:
        """Scale into the robot's size limits and compute the size attributes."""
        model = ObjectModel(object_id, category, seed, self.parts)
        lo, hi = model.bounds
        footprint = float(max(hi[0] - lo[0], hi[1] - lo[1]))
        scale = min(1.0, MAX_FOOTPRINT_M / footprint, MAX_HEIGHT_M / float(hi[2]))
        for part in self.parts:
            part.mesh.apply_scale(scale)
            part.mesh.apply_translation([0.0, 0.0, -lo[2] * scale])
        sizes: dict[str, float] = {}
        colors: dict[str, str] = {}
        for part in self.parts:
            if part.role in self.counts:
                sizes.setdefault(part.role, round(float(part.mesh.extents.max()), 4))
                colors.setdefault(part.role, part.color)
        area: dict[str, float] = {}
        for part in self.parts:
            area[part.color] = area.get(part.color, 0.0) + float(part.mesh.area)
        model.attributes = {
            "color": max(area, key=area.get),
            "colors": sorted({p.color for p in self.parts}),
            "part_colors": colors,
            "parts": dict(sorted(self.counts.items())),
            "shape": sorted(self.shape),
            "height": round(float(hi[2] - lo[2]) * scale, 4),
            "width": round(footprint * scale, 4),
            "part_sizes": sizes,
        }
        return model
