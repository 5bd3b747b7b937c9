"""What an object is: coloured mesh parts in the object's frame plus the attributes expressions use.

The object frame has z up with the bottom at z = 0, and the canonical front facing +x (view 0 looks
at the object from +x). Parts are meshes in that frame; spawning and rendering place the whole.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import trimesh

# Colour names and the RGB they render with; the first synonym is the canonical name.
PALETTE: dict[str, tuple[int, int, int]] = {
    "red": (200, 30, 30),
    "orange": (235, 120, 20),
    "yellow": (235, 210, 40),
    "green": (40, 150, 50),
    "blue": (35, 70, 200),
    "purple": (120, 50, 160),
    "pink": (240, 130, 180),
    "white": (235, 235, 230),
    "black": (25, 25, 25),
    "gray": (125, 125, 130),
    "brown": (120, 75, 35),
    "beige": (215, 190, 145),
}
COLOR_SYNONYMS: dict[str, tuple[str, ...]] = {
    "red": ("red",), "orange": ("orange",), "yellow": ("yellow",), "green": ("green",),
    "blue": ("blue",), "purple": ("purple",), "pink": ("pink",), "white": ("white",),
    "black": ("black",), "gray": ("gray", "grey"), "brown": ("brown", "wooden"),
    "beige": ("beige", "tan"),
}
MAX_FOOTPRINT_M = 0.15
MAX_HEIGHT_M = 0.25


@dataclass(eq=False)
class Part:
    """One mesh of one colour. role names the attribute it carries (several legs share role "leg")."""

    role: str
    mesh: trimesh.Trimesh
    color: str
    flat_shaded: bool = True

    @property
    def rgba(self) -> tuple[float, float, float, float]:
        r, g, b = PALETTE[self.color]
        return (r / 255, g / 255, b / 255, 1.0)

    def render_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Vertices, triangle indices and normals; flat parts get one vertex per face corner."""
        mesh = self.mesh.copy()
        if self.flat_shaded:
            mesh.unmerge_vertices()
        return np.asarray(mesh.vertices), np.asarray(mesh.faces).reshape(-1), np.asarray(mesh.vertex_normals)


@dataclass(eq=False)
class ObjectModel:
    """A procedural object, rebuilt exactly from (category, seed).

    attributes (JSON-ready): color (the body's), colors (all part colours), part_colors (role ->
    colour), parts (role -> count), shape (words true of the body), height and width (metres),
    part_sizes (role -> largest extent of one such part, metres).
    """

    object_id: str
    category: str
    seed: int
    parts: list[Part]
    attributes: dict = field(default_factory=dict)

    @property
    def bounds(self) -> np.ndarray:
        """(2, 3) axis-aligned box of all parts in the object frame."""
        lows = np.array([part.mesh.bounds[0] for part in self.parts])
        highs = np.array([part.mesh.bounds[1] for part in self.parts])
        return np.stack([lows.min(axis=0), highs.max(axis=0)])
