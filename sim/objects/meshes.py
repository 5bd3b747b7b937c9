"""Mesh primitives in the object frame (metres, z up), built with trimesh."""

from __future__ import annotations

import numpy as np
import trimesh

ROUND_SECTIONS = 32
# How far a part reaches into the part it sits on, so that no faces of the two coincide (coincident
# faces z-fight: the renderer shows one or the other pixel by pixel).
SINK_M = 0.0005


def box(size: tuple[float, float, float], center: tuple[float, float, float]) -> trimesh.Trimesh:
    mesh = trimesh.creation.box(extents=size)
    mesh.apply_translation(center)
    return mesh


def cylinder(radius: float, height: float, center: tuple[float, float, float], axis: str = "z",
             sections: int = 20) -> trimesh.Trimesh:
    mesh = trimesh.creation.cylinder(radius=radius, height=height, sections=sections)
    if axis != "z":
        turn = {"x": ([0, 1, 0], np.pi / 2), "y": ([1, 0, 0], np.pi / 2)}[axis]
        mesh.apply_transform(trimesh.transformations.rotation_matrix(turn[1], turn[0]))
    mesh.apply_translation(center)
    return mesh


def sphere(radius: float, center: tuple[float, float, float]) -> trimesh.Trimesh:
    mesh = trimesh.creation.icosphere(subdivisions=2, radius=radius)
    mesh.apply_translation(center)
    return mesh


def lathe(profile: list[tuple[float, float]], square: bool = False) -> trimesh.Trimesh:
    """Surface of revolution of (radius, z) points about z; square=True gives a square cross-section
    whose half-side is the radius (sides facing +-x and +-y)."""
    points = np.asarray(profile, float)
    if square:
        points = points * [np.sqrt(2), 1]
        mesh = trimesh.creation.revolve(points, sections=4)
        mesh.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 4, [0, 0, 1]))
        return mesh
    return trimesh.creation.revolve(points, sections=ROUND_SECTIONS)


def loop_handle(major: float, minor: float, center: tuple[float, float, float], normal: str) -> trimesh.Trimesh:
    """A torus (a handle loop) whose ring plane has the given normal axis ("x" or "y")."""
    mesh = trimesh.creation.torus(major_radius=major, minor_radius=minor, major_sections=24, minor_sections=8)
    axis = [0, 1, 0] if normal == "x" else [1, 0, 0]
    mesh.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, axis))
    mesh.apply_translation(center)
    return mesh


def tilted_cylinder(radius: float, start: tuple[float, float, float], end: tuple[float, float, float]
                    ) -> trimesh.Trimesh:
    """A cylinder from start to end (spouts, angled poles)."""
    a, b = np.asarray(start, float), np.asarray(end, float)
    return trimesh.creation.cylinder(radius=radius, segment=np.stack([a, b]), sections=12)


def keep_side(mesh: trimesh.Trimesh, normal: tuple[float, float, float], origin: tuple[float, float, float]
              ) -> trimesh.Trimesh:
    """The faces whose centres lie on the normal's side of the plane (cuts a torus into an arch)."""
    return keep_faces(mesh, (mesh.triangles_center - np.asarray(origin)) @ np.asarray(normal, float) > 0)


def keep_faces(mesh: trimesh.Trimesh, keep: np.ndarray) -> trimesh.Trimesh:
    kept = trimesh.Trimesh(mesh.vertices, mesh.faces[keep], process=False)
    kept.remove_unreferenced_vertices()
    return kept


def half_cylinder(radius: float, length: float, center: tuple[float, float, float], sections: int = 16
                  ) -> trimesh.Trimesh:
    """The upper half of a cylinder lying along y, flat face down at center's z (a chest's curved lid).

    A closed prism of its own, so that no face of it lies inside or on the faces of what it sits on.
    """
    angles = np.linspace(0.0, np.pi, sections + 1)
    outline = np.column_stack([radius * np.cos(angles), radius * np.sin(angles)])
    vertices = np.vstack([[0.0, 0.0], outline])
    faces = np.array([[0, k, k + 1] for k in range(1, sections + 1)])
    mesh = trimesh.creation.extrude_triangulation(vertices, faces, length)
    # Extruded along +z from the (x, z) outline drawn in the x-y plane: turn it to lie along y.
    mesh.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
    mesh.apply_translation([center[0], center[1] + length / 2, center[2]])
    return mesh
