"""Round (or square) containers made on a lathe: mugs, bottles, buckets, vases and the like.

View-dependent features: the handle sits on the +y side and the spout on -y (hidden from some
views by the body), the label faces the front (+x) only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from . import meshes
from .builder import Builder

PROFILE_WORDS = {
    "straight": ("cylindrical", "straight"),
    "tapered": ("tapered", "narrow at the top"),
    "flared": ("flared", "wide at the top"),
    "bulged": ("round", "bulging"),
    "rounded": ("round", "curved", "wide at the top"),
}


@dataclass(frozen=True)
class VesselRecipe:
    """Draw ranges and part chances of one category. aspect, when given, sets the body's
    height / diameter (a bowl's depth against its width) instead of drawing the height; handle_z is
    where side handles sit, as a share of the height; a lip spout is a pitcher's short wide one at
    the rim; mouth flares the rim out above the neck (a vase's, where a bottle's stays narrow);
    rolled_rim is a flowerpot's thick band round the top (a bucket has none)."""

    height: tuple[float, float]
    radius: tuple[float, float]
    profiles: tuple[str, ...] = ("straight", "tapered", "flared", "bulged")
    aspect: tuple[float, float] | None = None
    square: float = 0.0
    side_handle: float = 0.0
    two_handles: float = 0.0
    bail_handle: float = 0.0
    handle_z: float = 0.55
    lid: float = 0.0
    spout: float = 0.0
    long_spout: bool = False
    lip_spout: bool = False
    neck: bool = False
    mouth: bool = False
    rolled_rim: bool = False
    label: float = 0.3
    stripe: float = 0.3
    pedal: float = 0.0
    saucer: float = 0.0


RECIPES: dict[str, VesselRecipe] = {
    "mug": VesselRecipe((0.07, 0.11), (0.03, 0.045), side_handle=1.0, label=0.4),
    "cup": VesselRecipe((0.05, 0.09), (0.03, 0.045), ("straight", "tapered", "flared"), side_handle=0.25,
                        saucer=0.35),
    "teapot": VesselRecipe((0.08, 0.12), (0.045, 0.06), ("bulged",), side_handle=1.0, lid=1.0,
                           spout=1.0),
    "kettle": VesselRecipe((0.08, 0.12), (0.045, 0.06), ("tapered",), aspect=(0.8, 1.15),
                           side_handle=1.0, bail_handle=0.5, lid=1.0, spout=1.0, label=0.0, stripe=0.0),
    "pitcher": VesselRecipe((0.12, 0.18), (0.035, 0.05), ("straight", "bulged", "tapered"), side_handle=1.0,
                            spout=1.0, lip_spout=True),
    "watering_can": VesselRecipe((0.09, 0.14), (0.04, 0.055), ("straight", "tapered"), bail_handle=0.8,
                                 side_handle=1.0, spout=1.0, long_spout=True, square=0.2),
    "jar": VesselRecipe((0.07, 0.14), (0.035, 0.055), ("straight", "bulged"), lid=1.0, label=0.6),
    "vase": VesselRecipe((0.14, 0.24), (0.035, 0.06), ("bulged", "flared", "tapered"), two_handles=0.25,
                         neck=True, mouth=True, stripe=0.5, label=0.0, square=0.15),
    "bowl": VesselRecipe((0.03, 0.06), (0.055, 0.07), ("rounded", "flared"), aspect=(0.38, 0.5), stripe=0.4,
                         label=0.0),
    "bucket": VesselRecipe((0.09, 0.14), (0.045, 0.065), ("flared", "straight"), bail_handle=1.0, label=0.3),
    "pot": VesselRecipe((0.06, 0.1), (0.05, 0.07), ("straight",), aspect=(0.45, 0.7), two_handles=1.0,
                        handle_z=0.8, lid=0.85, label=0.0, stripe=0.0),
    "can": VesselRecipe((0.08, 0.13), (0.028, 0.04), ("straight",), lid=1.0, label=0.7, stripe=0.4),
    "bottle": VesselRecipe((0.15, 0.24), (0.025, 0.04), ("straight", "bulged"), lid=1.0, neck=True,
                           label=0.6, square=0.15),
    "trash_can": VesselRecipe((0.12, 0.2), (0.045, 0.065), ("straight", "flared"), square=0.4, lid=0.5,
                              pedal=0.35, label=0.2),
    "flowerpot": VesselRecipe((0.07, 0.12), (0.045, 0.065), ("flared",), stripe=0.5, saucer=0.5, label=0.1,
                              square=0.2, rolled_rim=True),
}
# Parts that make a round object look different from each side; one without any gets a label.
TURNING_PARTS = ("label", "spout", "pedal")
SKIN_IN_M = 0.0005  # how far a painted-on part (label, stripe) reaches into the wall under it
SKIN_OUT_M = 0.0008  # how far it stands out: enough for the depth test, too little to read as a part


def radius_profile(kind: str, radius: float, height: float, recipe: VesselRecipe, b: Builder
                   ) -> list[tuple[float, float]]:
    """Outer (radius, z) points from the bottom to the rim."""
    zs = np.linspace(0.0, 1.0, 9)
    if kind == "straight":
        rs = np.ones_like(zs)
    elif kind == "tapered":
        rs = 1.0 - b.uniform(0.25, 0.45) * zs
    elif kind == "flared":
        rs = 0.65 + b.uniform(0.3, 0.5) * zs
    elif kind == "rounded":
        rs = 0.5 + 0.5 * np.sin(np.pi / 2 * zs)
    else:
        rs = 0.7 + 0.45 * np.sin(np.pi * np.clip(zs * 1.1, 0, 1))
    if recipe.neck:
        neck_from = b.uniform(0.6, 0.75)
        neck_radius = b.uniform(0.3, 0.45)
        rs = np.where(zs > neck_from, neck_radius + (rs - neck_radius) * np.cos(
            np.pi / 2 * np.clip((zs - neck_from) / 0.2, 0, 1)), rs)
        if recipe.mouth:
            rs[-1] = rs[-2] * 1.5
    return [(float(r * radius), float(z * height)) for r, z in zip(rs, zs, strict=True)]


def radius_at(profile: list[tuple[float, float]], z: float) -> float:
    rs, zs = np.asarray(profile).T
    return float(np.interp(z, zs, rs))


def skin(outer: list[tuple[float, float]], z0: float, z1: float, depth: float = 1.0) -> list[tuple[float, float]]:
    """Closed (radius, z) outline of a thin layer on the wall between z0 and z1, standing
    depth * SKIN_OUT_M out of it and reaching depth * SKIN_IN_M in, following its slope (a vertical
    band on a flared wall would float off it at one end and sink in at the other)."""
    zs = np.linspace(z0, z1, 6)
    out = [(radius_at(outer, z) + depth * SKIN_OUT_M, float(z)) for z in zs]
    inward = [(radius_at(outer, z) - depth * SKIN_IN_M, float(z)) for z in zs[::-1]]
    return out + inward + out[:1]


def build_vessel(b: Builder, recipe: VesselRecipe) -> None:
    height = b.uniform(*recipe.height)
    radius = b.uniform(*recipe.radius)
    if recipe.aspect:
        height = 2 * radius * b.uniform(*recipe.aspect)
    kind = b.pick(recipe.profiles)
    square = b.chance(recipe.square)
    outer = radius_profile(kind, radius, height, recipe, b)
    wall = 0.003
    inner = [(max(r - wall, 0.001), max(z, wall * 2)) for r, z in reversed(outer)]
    closed = b.chance(recipe.lid)
    body = [(0.0, 0.0)] + outer + ([(0.0, height)] if closed else inner + [(0.0, wall * 2)])
    b.add("body", meshes.lathe(body, square=square), counted=False, flat_shaded=square)
    b.shape.update(("square", "boxy") if square else ("round",))
    b.shape.update(PROFILE_WORDS[kind])
    if height > 2.2 * radius:
        b.shape.add("tall")
    elif height < 1.3 * radius:
        b.shape.update(("short", "squat"))
    rim = outer[-1][0]
    if closed:
        lid_h = b.uniform(0.006, 0.014)
        b.add("lid", meshes.cylinder(rim * 1.04, lid_h, (0, 0, height + lid_h / 2), sections=24),
              b.accent(0.3), flat_shaded=False)
        if b.chance(0.5) and not recipe.neck:
            b.add("knob", meshes.sphere(rim * 0.2, (0, 0, height + lid_h + rim * 0.1)), b.accent(0.5))
    if recipe.rolled_rim:
        # Its top 0.5 mm above the wall's, so that the two rings do not lie in one plane.
        rim_band = meshes.lathe(skin(outer, height * 0.84, height + meshes.SINK_M, depth=4.0), square=square)
        b.add("rim", rim_band, counted=False, flat_shaded=square)
    add_handles(b, recipe, outer, height, closed)
    if b.chance(recipe.spout):
        z0 = height * (0.85 if recipe.lip_spout else 0.35)
        r0 = radius_at(outer, z0)
        length = height * (0.9 if recipe.long_spout else 0.25 if recipe.lip_spout else 0.6)
        end = (0.0, -(r0 + length * 0.7), z0 + length * 0.7)
        thick = 0.12 if recipe.long_spout else 0.24 if recipe.lip_spout else 0.16
        b.add("spout", meshes.tilted_cylinder(radius * thick, (0.0, -r0 * 0.8, z0), end), b.accent(0.7))
    if b.chance(recipe.stripe):
        z = b.uniform(0.45, 0.75) * height
        band = meshes.lathe(skin(outer, z, z + height * b.uniform(0.06, 0.12)), square=square)
        b.add("stripe", band, b.color(differ_from=(b.body_color,)), flat_shaded=square)
    if b.chance(recipe.pedal):
        r0 = radius_at(outer, 0.01)
        b.add("pedal", meshes.box((0.025, 0.035, 0.008), (r0 + 0.01, 0.0, 0.006)), b.accent(0.2))
    if b.chance(recipe.label) or not turns_visibly(b):
        add_label(b, outer, height, square)
    if b.chance(recipe.saucer):
        b.add("saucer", meshes.cylinder(outer[0][0] * 1.9, 0.005, (0, 0, -0.0025), sections=28),
              b.accent(0.6), flat_shaded=False)


def turns_visibly(b: Builder) -> bool:
    """Does some part tell the views of this round body apart? A pair of opposite handles or an
    arched one looks the same from the front and the back."""
    return any(b.counts[role] for role in TURNING_PARTS) or (b.counts["handle"] == 1 and "arched handle" not in b.shape)


def add_handles(b: Builder, recipe: VesselRecipe, outer: list[tuple[float, float]], height: float,
                closed: bool) -> None:
    if b.chance(recipe.bail_handle):
        # An open bucket's pivots on the rim; over a lid (a kettle's) it is a narrower, higher fixed arch.
        rim = outer[-1][0]
        span, lift, thick = (rim * 0.7, rim * 0.15, 0.004) if closed else (rim * 0.95, 0.0, 0.003)
        arc = meshes.loop_handle(span, thick, (0, 0, height + lift), normal="x")
        b.add("handle", meshes.keep_side(arc, [0, 0, 1], [0, 0, height + 0.002]), b.accent(0.4))
        b.shape.add("arched handle")
        return
    if b.chance(recipe.two_handles):
        color = b.accent(0.8)
        for side in (1, -1):
            b.add("handle", side_loop(outer, height * recipe.handle_z, side, height * 0.18), color)
        return
    if b.chance(recipe.side_handle):
        b.add("handle", side_loop(outer, height * recipe.handle_z, 1, height * b.uniform(0.22, 0.36)),
              b.accent(0.7))


def side_loop(outer: list[tuple[float, float]], zc: float, side: int, size: float) -> trimesh.Trimesh:
    """A C-shaped handle of radius about size at height zc on the +y (side=1) or -y side, cut where it
    enters the body's wall (at each height, so that no piece shows inside a flared cup)."""
    r = radius_at(outer, zc)
    major = min(size, 0.8 * r, 0.9 * (outer[-1][1] - zc) + size * 0.5)
    loop = meshes.loop_handle(major, max(0.0025, major * 0.14), (0, side * (r + major * 0.55), zc), normal="x")
    centres = loop.triangles_center
    rs, zs = np.asarray(outer).T
    return meshes.keep_faces(loop, side * centres[:, 1] > np.interp(centres[:, 2], zs, rs) - 0.001)


def add_label(b: Builder, outer: list[tuple[float, float]], height: float, square: bool) -> None:
    """A printed patch of another colour on the front (+x) face only, flat on the wall (a raised one
    reads as a handle)."""
    z0, z1 = sorted((b.uniform(0.25, 0.4) * height, b.uniform(0.55, 0.7) * height))
    color = b.color(differ_from=(b.body_color,))
    outline = np.array(skin(outer, z0, z1, depth=2.0))  # over a stripe where they cross
    if square:
        # The wall is the face x = radius there: a slab over the middle 60% of it, following its slope.
        b.add("label", trimesh.convex.convex_hull([(r, y * 0.6 * abs(r), z) for r, z in outline for y in (-1, 1)]),
              color)
        return
    sheet = trimesh.creation.revolve(outline, angle=np.radians(80), sections=10)
    sheet.apply_transform(trimesh.transformations.rotation_matrix(np.radians(-40), [0, 0, 1]))
    b.add("label", sheet, color, flat_shaded=False)
