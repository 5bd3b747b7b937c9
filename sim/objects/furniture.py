"""Toy-sized furniture and appliances made of boxes and cylinders.

View-dependent features: drawers, doors, knobs, screens and speaker cones face the front (+x);
a chair's back stands at the rear (-x) and may carry a panel of another colour on its rear face.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from . import meshes
from .builder import Builder
from .meshes import SINK_M

PLATE_M = 0.003  # thickness of a panel on a face (door, drawer front, screen)
PRINT_M = 0.0013  # thickness of a printed patch (label), which should not read as a raised part


@dataclass(frozen=True)
class LeggedRecipe:
    seat_height: tuple[float, float]
    top_size: tuple[float, float]
    round_top: float = 0.0
    back: float = 0.0
    arms: float = 0.0
    shelf: float = 0.0
    drawers: float = 0.0
    cushion: float = 0.0
    long_top: bool = False
    top_role: str = "seat"
    shelf_or_drawer: bool = False  # a side table has one of them (else it is a stool)
    cushion_or_back: bool = False  # a bench has one of them (else it is a low table)


LEGGED: dict[str, LeggedRecipe] = {
    "chair": LeggedRecipe((0.07, 0.1), (0.08, 0.1), back=1.0, arms=0.2, cushion=0.4),
    "armchair": LeggedRecipe((0.06, 0.08), (0.1, 0.12), back=1.0, arms=1.0, cushion=0.6),
    "stool": LeggedRecipe((0.08, 0.14), (0.06, 0.09), round_top=0.6, cushion=0.3),
    "bench": LeggedRecipe((0.05, 0.08), (0.05, 0.07), back=0.4, arms=0.3, long_top=True, cushion=0.3,
                          cushion_or_back=True),
    "table": LeggedRecipe((0.08, 0.12), (0.1, 0.14), round_top=0.35, shelf=0.35, top_role="top"),
    "desk": LeggedRecipe((0.08, 0.11), (0.08, 0.1), drawers=0.7, shelf=0.2, long_top=True, top_role="top"),
    "side_table": LeggedRecipe((0.08, 0.12), (0.06, 0.09), round_top=0.5, shelf=0.5, drawers=0.3,
                               top_role="top", shelf_or_drawer=True),
}


def build_legged(b: Builder, recipe: LeggedRecipe) -> None:
    seat_h = b.uniform(*recipe.seat_height)
    depth = b.uniform(*recipe.top_size)
    width = depth * (b.uniform(1.8, 2.6) if recipe.long_top else b.uniform(0.9, 1.2))
    thick = b.uniform(0.006, 0.012)
    round_top = b.chance(recipe.round_top)
    leg_r = b.uniform(0.003, 0.007)
    top_z = seat_h - thick / 2
    if round_top:
        b.add(recipe.top_role, meshes.cylinder(depth / 2, thick, (0, 0, top_z), sections=28), counted=False,
              flat_shaded=False)
        b.shape.update(("round", "circular"))
        legs = b.pick((3, 4))
        corners = [(0.35 * depth * c, 0.35 * depth * s) for c, s in
                   [(1, 0), (-0.5, 0.866), (-0.5, -0.866)]] if legs == 3 else \
            [(x * 0.3 * depth, y * 0.3 * depth) for x in (1, -1) for y in (1, -1)]
    else:
        b.add(recipe.top_role, meshes.box((depth, width, thick), (0, 0, top_z)), counted=False)
        b.shape.update(("rectangular", "long") if width > 1.5 * depth else ("square",))
        legs = 6 if recipe.long_top and width > 2.3 * depth and b.chance(0.5) else 4
        xs, ys = (0.42 * depth, -0.42 * depth), [0.44 * width * f for f in ((1, -1) if legs == 4 else (1, 0, -1))]
        corners = [(x, y) for x in xs for y in ys]
    leg_color = b.accent(0.6)
    for x, y in corners:
        b.add("leg", meshes.cylinder(leg_r, seat_h - thick, (x, y, (seat_h - thick) / 2), sections=10),
              leg_color, flat_shaded=False)
    b.shape.add("thick legs" if leg_r > 0.0055 else "thin legs")
    b.shape.add("tall" if seat_h > 0.105 else "low")
    if b.chance(recipe.drawers):
        count = b.integer(1, 3) if recipe.long_top else 1
        drawer_w = width * 0.8 / count
        knob_color = b.accent(0.2)
        drawer_color = b.accent(0.6)
        for i in range(count):
            y = -width * 0.4 + drawer_w * (i + 0.5)
            b.add("drawer", meshes.box((depth * 0.9, drawer_w * 0.92, seat_h * 0.2 + SINK_M),
                                       (0.0, y, seat_h - thick - seat_h * 0.1 + SINK_M / 2)), drawer_color)
            b.add("knob", meshes.sphere(0.004, (depth * 0.45 + 0.003, y, seat_h - thick - seat_h * 0.1)),
                  knob_color)
    if b.chance(recipe.shelf) or (recipe.shelf_or_drawer and not b.counts["drawer"]):
        shelf = meshes.cylinder(depth * 0.42, thick * 0.8, (0, 0, seat_h * 0.3), sections=28) if round_top else \
            meshes.box((depth * 0.85, width * 0.85, thick * 0.8), (0, 0, seat_h * 0.3))
        b.add("shelf", shelf, b.accent(0.7), flat_shaded=not round_top)
    if b.chance(recipe.back):
        add_back(b, depth, width, seat_h)
    if b.chance(recipe.cushion) or (recipe.cushion_or_back and not b.counts["back"]):
        # Parts on the seat reach into it by different depths (cushion 1 mm, arms 0.5 mm, back 0), so
        # that no two of their bottoms lie in one plane.
        b.add("cushion", meshes.box((depth * 0.85, width * 0.85, 0.008 + 2 * SINK_M), (0, 0, seat_h + 0.004 - SINK_M)),
              b.color(differ_from=(b.body_color,)))
    if b.chance(recipe.arms):
        arm_h = b.uniform(0.025, 0.045)
        arm_color = b.accent(0.7)
        for side in (1, -1):
            arm = meshes.box((depth * 0.8, 0.008, arm_h + SINK_M),
                             (0, side * (width / 2 - 0.004 - SINK_M), seat_h + (arm_h - SINK_M) / 2))
            b.add("arm", arm, arm_color)


def add_back(b: Builder, depth: float, width: float, seat_h: float) -> None:
    """A backrest at the rear; solid or slatted; sometimes a panel of another colour behind it."""
    back_h = b.uniform(0.05, 0.1)
    x = -depth / 2 + 0.004
    color = b.accent(0.7)
    if b.chance(0.35):
        slats = b.integer(2, 4)
        b.add("back", meshes.box((0.008, width, 0.012), (x, 0, seat_h + back_h - 0.006)), color)
        for i in range(slats):
            y = -width * 0.4 + width * 0.8 * (i + 0.5) / slats
            slat_h = back_h - 0.012 + SINK_M
            b.add("slat", meshes.box((0.006, width * 0.08, slat_h), (x, y, seat_h + slat_h / 2)), color)
        return
    b.add("back", meshes.box((0.008, width, back_h), (x, 0, seat_h + back_h / 2)), color)
    b.shape.add("tall back" if back_h > 0.075 else "low back")
    if b.chance(0.4):
        b.add("back_panel", meshes.box((PLATE_M, width * 0.9, back_h * 0.85),
                                       (x - 0.004 - PLATE_M / 2 + SINK_M, 0, seat_h + back_h / 2)),
              b.color(differ_from=(color, b.body_color)))


@dataclass(frozen=True)
class CaseRecipe:
    """A box-shaped body (depth along x, width along y) with front features. lid: "flat" (a box's
    shallow cap that overhangs the sides) or "curved" (a chest's barrel top)."""

    size: tuple[tuple[float, float], tuple[float, float], tuple[float, float]]
    front: tuple[str, ...]
    feet: float = 0.0
    wheels: float = 0.0
    top_handle: float = 0.0
    side_handles: float = 0.0
    back_panel: float = 0.3
    antenna: float = 0.0
    lid: float = 0.0
    lid_kind: str = "flat"
    slots: float = 0.0
    stand: bool = False


CASES: dict[str, CaseRecipe] = {
    "cabinet": CaseRecipe(((0.06, 0.09), (0.08, 0.13), (0.1, 0.2)), ("doors",), feet=0.4),
    "drawer_unit": CaseRecipe(((0.06, 0.09), (0.07, 0.12), (0.08, 0.18)), ("drawers",), feet=0.4, wheels=0.2),
    "nightstand": CaseRecipe(((0.06, 0.08), (0.06, 0.08), (0.07, 0.1)), ("drawers", "open"), feet=0.7),
    "bookshelf": CaseRecipe(((0.04, 0.06), (0.08, 0.13), (0.12, 0.22)), ("open",), feet=0.2, back_panel=0.5),
    "box": CaseRecipe(((0.05, 0.11), (0.06, 0.13), (0.03, 0.09)), ("plain", "label"), side_handles=0.3,
                      lid=0.6),
    "chest": CaseRecipe(((0.06, 0.08), (0.09, 0.13), (0.05, 0.08)), ("latch",), side_handles=0.5,
                        lid=1.0, lid_kind="curved", feet=0.3),
    "suitcase": CaseRecipe(((0.03, 0.05), (0.08, 0.11), (0.1, 0.14)), ("plain", "label"), top_handle=1.0,
                           wheels=0.5, back_panel=0.0),
    "speaker": CaseRecipe(((0.05, 0.08), (0.05, 0.08), (0.08, 0.18)), ("cones",), feet=0.3),
    "monitor": CaseRecipe(((0.01, 0.02), (0.1, 0.14), (0.06, 0.09)), ("screen",), stand=True, back_panel=0.5),
    "radio": CaseRecipe(((0.03, 0.05), (0.09, 0.13), (0.05, 0.08)), ("dials",), antenna=0.6, top_handle=0.4),
    "computer_tower": CaseRecipe(((0.08, 0.1), (0.04, 0.05), (0.12, 0.16)), ("buttons",), feet=0.3),
    "microwave": CaseRecipe(((0.07, 0.09), (0.1, 0.13), (0.05, 0.08)), ("window",), feet=0.5),
    "toaster": CaseRecipe(((0.05, 0.06), (0.08, 0.11), (0.05, 0.07)), ("lever",), slots=1.0, back_panel=0.0),
}
# A door is taller than wide and a drawer front wider than tall, by these margins (height / width).
MIN_DOOR_ASPECT = 1.2
MAX_DRAWER_ASPECT = 0.6


def front_plate(size_y: float, size_z: float, y: float, z: float, depth: float, thick: float = PLATE_M
                ) -> trimesh.Trimesh:
    """A panel on the front face (x = depth / 2), reaching SINK_M into it."""
    return meshes.box((thick + SINK_M, size_y, size_z), (depth / 2 + (thick - SINK_M) / 2, y, z))


def build_case(b: Builder, recipe: CaseRecipe) -> None:
    depth, width, height = (b.uniform(*r) for r in recipe.size)
    base = 0.0
    if recipe.stand:
        base = b.uniform(0.015, 0.045)
        b.shape.update(("tall stand",) if base > 0.03 else ("short stand",))
        b.shape.add("thin" if depth < 0.015 else "thick")
        stand_color = b.accent(0.5)
        b.add("stand", meshes.box((0.012, 0.012, base + 0.01 - 0.004), (-depth / 2 - 0.006, 0, (base + 0.014) / 2)),
              stand_color)
        b.add("base", meshes.box((0.05, width * 0.4, 0.005), (-depth / 2 - 0.006, 0, 0.0025)), stand_color)
    elif b.chance(recipe.wheels):
        base = 0.0115  # the wheels (radius 6 mm, drawn as 14-gons) reach into the body
        for x in (depth * 0.35, -depth * 0.35):
            for y in (width * 0.38, -width * 0.38):
                b.add("wheel", meshes.cylinder(0.006, 0.005, (x, y, 0.006), axis="y", sections=14), "black",
                      flat_shaded=False)
        b.shape.add("on wheels")
    elif b.chance(recipe.feet):
        base = b.uniform(0.008, 0.02)
        leg_color = b.accent(0.6)
        for x in (depth * 0.4, -depth * 0.4):
            for y in (width * 0.42, -width * 0.42):
                b.add("leg", meshes.box((0.006, 0.006, base + SINK_M), (x, y, (base + SINK_M) / 2)), leg_color)
    front = b.pick(recipe.front)
    if front == "open":
        add_open_shelves(b, depth, width, height, base)
    else:
        b.add("body", meshes.box((depth, width, height), (0, 0, base + height / 2)), counted=False)
        add_front(b, front, depth, width, height, base)
    b.shape.update(("tall", "narrow") if height > 1.4 * max(width, depth) else
                   ("wide", "flat") if height < 0.7 * width else ("boxy",))
    b.shape.add("rectangular")
    top = base + height
    if b.chance(recipe.lid):
        add_lid(b, recipe.lid_kind, depth, width, height, top)
        top = float(b.parts[-1].mesh.bounds[1][2])
    if b.chance(recipe.top_handle):
        b.add("handle", meshes.loop_handle(width * 0.18, 0.003, (0, 0, top), normal="x"), b.accent(0.3))
    if b.chance(recipe.side_handles):
        color = b.accent(0.5)
        for side in (1, -1):
            y = side * (width / 2 + 0.004 - SINK_M)
            b.add("handle", meshes.box((depth * 0.3, 0.008, 0.006), (0, y, base + height * 0.6)), color)
    if b.chance(recipe.antenna):
        b.add("antenna", meshes.tilted_cylinder(0.0015, (-depth * 0.3, width * 0.35, top - 0.002),
                                                (-depth * 0.3, width * 0.5, top + 0.07)), "gray")
    if b.chance(recipe.slots):
        count = b.pick((1, 2))
        for i in range(count):
            y = width * (0.0 if count == 1 else 0.2 * (1 if i else -1))
            b.add("slot", meshes.box((depth * 0.6, 0.008, 0.002), (0, y, top + 0.001 - SINK_M)), "black")
    if b.chance(recipe.back_panel):
        b.add("back_panel", meshes.box((PLATE_M, width * 0.9, height * 0.85),
                                       (-depth / 2 - PLATE_M / 2 + SINK_M, 0, base + height / 2)),
              b.color(differ_from=(b.body_color,)))


def add_lid(b: Builder, kind: str, depth: float, width: float, height: float, top: float) -> None:
    """A box's flat cap, overhanging the sides and covering their top quarter, or a chest's curved
    top (a half cylinder standing 1 mm into the body, so that its flat face lies inside it)."""
    if kind == "curved":
        lid = meshes.half_cylinder(depth / 2 + 0.002, width + 0.004, (0, 0, top - 0.001))
        b.add("lid", lid, b.accent(0.5), flat_shaded=False)
        b.shape.add("curved top")
        return
    lid_h = height * b.uniform(0.2, 0.3)
    b.add("lid", meshes.box((depth + 0.008, width + 0.008, lid_h + 0.002), (0, 0, top - lid_h / 2 + 0.001)),
          b.color(differ_from=(b.body_color,)) if b.chance(0.7) else b.body_color)
    b.shape.add("flat top")


def add_open_shelves(b: Builder, depth: float, width: float, height: float, base: float) -> None:
    """A frame open at the front with shelves inside. The boards only meet edge to edge, none
    overlaps another (overlapping boards show through each other's faces): a top over the full
    width, two sides under it, a back, a floor between the sides on a plinth set across the front
    (so that the floor reads as the frame's bottom, not as a shelf) and shelves between them, set back."""
    t = 0.005
    plinth = max(0.012, height * 0.1)
    inner_w = width - 2 * t
    b.add("body", meshes.box((depth, width, t), (0, 0, base + height - t / 2)), counted=False)
    for y in (width / 2 - t / 2, -width / 2 + t / 2):
        b.add("side", meshes.box((depth, t, height - t), (0, y, base + (height - t) / 2)), counted=False)
    b.add("frame", meshes.box((t, inner_w, height - t), (-depth / 2 + t / 2, 0, base + (height - t) / 2)),
          counted=False)
    b.add("frame", meshes.box((t, inner_w, plinth), (depth / 2 - t / 2 - 0.001, 0, base + plinth / 2)),
          counted=False)
    b.add("frame", meshes.box((depth - t - 0.001, inner_w, t), (t / 2 - 0.0005, 0, base + plinth + t / 2)),
          counted=False)
    floor, ceiling = base + plinth + t, base + height - t
    shelves = b.integer(1, 4) if height > 0.1 else b.integer(0, 1)
    shelf_color = b.accent(0.6)
    for i in range(1, shelves + 1):
        z = floor + (ceiling - floor) * i / (shelves + 1)
        b.add("shelf", meshes.box((depth - t - 0.004, inner_w, t), (t / 2 - 0.002, 0, z)), shelf_color)
    b.shape.add("open front")


def add_front(b: Builder, front: str, depth: float, width: float, height: float, base: float) -> None:
    x = depth / 2
    mid = base + height / 2
    knob = b.accent(0.2)
    if front == "doors":
        tall_enough = 0.88 * height / (0.9 * width) >= MIN_DOOR_ASPECT
        doors = b.pick((1, 2)) if tall_enough else 2
        color = b.accent(0.6)
        for i in range(doors):
            y = 0.0 if doors == 1 else width * 0.23 * (1 if i else -1)
            b.add("door", front_plate(width * 0.9 / doors, height * 0.88, y, mid, depth), color)
            b.add("knob", meshes.sphere(0.004, (x + 0.006, y + (width * 0.3 if doors == 1 else -0.15 * y), mid)),
                  knob)
    elif front == "drawers":
        fewest = int(np.ceil(0.86 * height / (MAX_DRAWER_ASPECT * 0.88 * width)))
        drawers = max(fewest, b.integer(2, 5) if height > 0.1 else b.integer(1, 3))
        color = b.accent(0.6)
        for i in range(drawers):
            z = base + height * (i + 0.5) / drawers
            b.add("drawer", front_plate(width * 0.88, height * 0.86 / drawers, 0, z, depth), color)
            b.add("knob", meshes.sphere(0.004, (x + 0.006, 0, z)), knob)
    elif front == "cones":
        cones = b.integer(1, 3) if height > 0.11 else b.integer(1, 2)
        color = b.pick(("black", "gray", "white"))
        for i in range(cones):
            z = base + height * (i + 0.5) / cones
            r = min(width * 0.35, height / cones * 0.4)
            b.add("cone", meshes.cylinder(r, 0.004, (x + 0.0015, 0, z), axis="x", sections=24), color,
                  flat_shaded=False)
    elif front == "screen":
        b.add("screen", front_plate(width * 0.9, height * 0.85, 0, mid, depth, 0.002), "black")
    elif front == "dials":
        room = 1 + int((0.4 * width - 0.012) / 0.013)  # dials 12 mm across, 1 mm apart, right of the grille
        for i in range(min(b.integer(1, 3), room)):
            b.add("dial", meshes.cylinder(0.006, 0.005, (x + 0.002, width * 0.45 - 0.006 - 0.013 * i, mid), axis="x"),
                  knob, flat_shaded=False)
        b.add("grille", front_plate(width * 0.4, height * 0.7, -width * 0.2, mid, depth, 0.002),
              b.color(differ_from=(b.body_color,)))
    elif front == "buttons":
        for i in range(b.integer(1, 3)):
            b.add("button", meshes.cylinder(0.004, 0.003, (x + 0.001, 0, base + height * (0.85 - 0.1 * i)), axis="x"),
                  knob, flat_shaded=False)
        if b.chance(0.5):
            b.add("stripe", front_plate(0.006, height * 0.6, width * 0.3, mid, depth, PRINT_M),
                  b.color(differ_from=(b.body_color,)))
    elif front == "window":
        b.add("door", front_plate(width * 0.65, height * 0.8, -width * 0.12, mid, depth), "black")
        for i in range(b.integer(1, 3)):
            b.add("button", meshes.cylinder(0.004, 0.003, (x + 0.001, width * 0.36, base + height * (0.75 - 0.2 * i)),
                                            axis="x"), knob, flat_shaded=False)
    elif front == "lever":
        b.add("lever", meshes.box((0.008, 0.012, 0.006), (x + 0.004 - SINK_M, width * 0.3, base + height * 0.7)), knob)
    elif front == "latch":
        b.add("latch", meshes.box((0.004, 0.012, 0.016), (x + 0.0015, 0, base + height - 0.004)), "gray")
    elif front == "label":
        b.add("label", front_plate(width * 0.5, height * 0.4, 0, mid, depth, PRINT_M),
              b.color(differ_from=(b.body_color,)))
