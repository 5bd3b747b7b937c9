"""Toy-sized furniture and appliances made of boxes and cylinders.

View-dependent features: drawers, doors, knobs, screens and speaker cones face the front (+x);
a chair's back stands at the rear (-x) and may carry a panel of another colour on its rear face.
"""

from __future__ import annotations

from dataclasses import dataclass

from . import meshes
from .builder import Builder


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


LEGGED: dict[str, LeggedRecipe] = {
    "chair": LeggedRecipe((0.07, 0.1), (0.08, 0.1), back=1.0, arms=0.2, cushion=0.4),
    "armchair": LeggedRecipe((0.06, 0.08), (0.1, 0.12), back=1.0, arms=1.0, cushion=0.6),
    "stool": LeggedRecipe((0.08, 0.14), (0.06, 0.09), round_top=0.6, back=0.15, shelf=0.3, cushion=0.3),
    "bench": LeggedRecipe((0.05, 0.08), (0.05, 0.07), back=0.4, arms=0.3, long_top=True, cushion=0.2),
    "table": LeggedRecipe((0.08, 0.12), (0.1, 0.14), round_top=0.35, shelf=0.35, top_role="top"),
    "desk": LeggedRecipe((0.08, 0.11), (0.08, 0.1), drawers=0.7, shelf=0.2, long_top=True, top_role="top"),
    "side_table": LeggedRecipe((0.08, 0.12), (0.06, 0.09), round_top=0.5, shelf=0.5, drawers=0.3,
                               top_role="top"),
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
    if b.chance(recipe.cushion):
        b.add("cushion", meshes.box((depth * 0.85, width * 0.85, 0.008), (0, 0, seat_h + 0.004)),
              b.color(differ_from=(b.body_color,)))
    if b.chance(recipe.shelf):
        b.add("shelf", meshes.box((depth * 0.85, width * 0.85, thick * 0.8), (0, 0, seat_h * 0.3)), b.accent(0.7))
    if b.chance(recipe.drawers):
        count = b.integer(1, 3) if recipe.long_top else 1
        drawer_w = width * 0.8 / count
        knob_color = b.accent(0.2)
        for i in range(count):
            y = -width * 0.4 + drawer_w * (i + 0.5)
            b.add("drawer", meshes.box((depth * 0.9, drawer_w * 0.92, seat_h * 0.2),
                                       (0.0, y, seat_h - thick - seat_h * 0.1)), b.accent(0.6))
            b.add("knob", meshes.sphere(0.004, (depth * 0.45 + 0.003, y, seat_h - thick - seat_h * 0.1)),
                  knob_color)
    if b.chance(recipe.back):
        add_back(b, depth, width, seat_h)
    if b.chance(recipe.arms):
        arm_h = b.uniform(0.025, 0.045)
        for side in (1, -1):
            b.add("arm", meshes.box((depth * 0.8, 0.008, arm_h), (0, side * (width / 2 - 0.004), seat_h + arm_h / 2)),
                  b.accent(0.7))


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
            b.add("slat", meshes.box((0.006, width * 0.08, back_h), (x, y, seat_h + back_h / 2)), color)
        return
    b.add("back", meshes.box((0.008, width, back_h), (x, 0, seat_h + back_h / 2)), color)
    b.shape.add("tall back" if back_h > 0.075 else "low back")
    if b.chance(0.4):
        b.add("back_panel", meshes.box((0.002, width * 0.9, back_h * 0.85), (x - 0.005, 0, seat_h + back_h / 2)),
              b.color(differ_from=(color, b.body_color)))


@dataclass(frozen=True)
class CaseRecipe:
    """A box-shaped body (depth along x, width along y) with front features."""

    size: tuple[tuple[float, float], tuple[float, float], tuple[float, float]]
    front: tuple[str, ...]
    feet: float = 0.0
    wheels: float = 0.0
    top_handle: float = 0.0
    side_handles: float = 0.0
    back_panel: float = 0.3
    antenna: float = 0.0
    lid: float = 0.0
    slots: float = 0.0
    stand: bool = False


CASES: dict[str, CaseRecipe] = {
    "cabinet": CaseRecipe(((0.06, 0.09), (0.08, 0.13), (0.1, 0.2)), ("doors",), feet=0.4),
    "drawer_unit": CaseRecipe(((0.06, 0.09), (0.07, 0.12), (0.08, 0.18)), ("drawers",), feet=0.4, wheels=0.2),
    "nightstand": CaseRecipe(((0.06, 0.08), (0.06, 0.08), (0.07, 0.1)), ("drawers", "open"), feet=0.7),
    "bookshelf": CaseRecipe(((0.04, 0.06), (0.08, 0.13), (0.12, 0.22)), ("open",), feet=0.2, back_panel=0.5),
    "box": CaseRecipe(((0.05, 0.11), (0.06, 0.13), (0.03, 0.09)), ("plain", "label"), side_handles=0.3,
                      lid=0.6),
    "chest": CaseRecipe(((0.06, 0.08), (0.09, 0.13), (0.05, 0.08)), ("latch", "plain"), side_handles=0.5,
                        lid=1.0, feet=0.3),
    "suitcase": CaseRecipe(((0.03, 0.05), (0.08, 0.11), (0.1, 0.14)), ("plain", "label"), top_handle=1.0,
                           wheels=0.5, back_panel=0.0),
    "speaker": CaseRecipe(((0.05, 0.08), (0.05, 0.08), (0.08, 0.18)), ("cones",), feet=0.3),
    "monitor": CaseRecipe(((0.01, 0.02), (0.1, 0.14), (0.06, 0.09)), ("screen",), stand=True, back_panel=0.5),
    "radio": CaseRecipe(((0.03, 0.05), (0.09, 0.13), (0.05, 0.08)), ("dials",), antenna=0.6, top_handle=0.4),
    "computer_tower": CaseRecipe(((0.09, 0.12), (0.04, 0.05), (0.1, 0.15)), ("buttons",), feet=0.3),
    "microwave": CaseRecipe(((0.07, 0.09), (0.1, 0.13), (0.05, 0.08)), ("window",), feet=0.5),
    "toaster": CaseRecipe(((0.05, 0.06), (0.08, 0.11), (0.05, 0.07)), ("lever",), slots=1.0, back_panel=0.0),
}


def build_case(b: Builder, recipe: CaseRecipe) -> None:
    depth, width, height = (b.uniform(*r) for r in recipe.size)
    base = 0.0
    if recipe.stand:
        base = b.uniform(0.015, 0.045)
        b.shape.update(("tall stand",) if base > 0.03 else ("short stand",))
        b.shape.add("thin" if depth < 0.015 else "thick")
        stand_color = b.accent(0.5)
        b.add("stand", meshes.box((0.012, 0.012, base + 0.01), (-depth / 2 - 0.006, 0, (base + 0.01) / 2)),
              stand_color)
        b.add("base", meshes.box((0.05, width * 0.4, 0.005), (-depth / 2 - 0.006, 0, 0.0025)), stand_color)
    elif b.chance(recipe.wheels):
        base = 0.012
        for x in (depth * 0.35, -depth * 0.35):
            for y in (width * 0.38, -width * 0.38):
                b.add("wheel", meshes.cylinder(0.006, 0.005, (x, y, 0.006), axis="y", sections=14), "black",
                      flat_shaded=False)
        b.shape.add("on wheels")
    elif b.chance(recipe.feet):
        base = b.uniform(0.008, 0.02)
        for x in (depth * 0.4, -depth * 0.4):
            for y in (width * 0.42, -width * 0.42):
                b.add("leg", meshes.box((0.006, 0.006, base), (x, y, base / 2)), b.accent(0.6))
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
        if b.chance(0.4):
            lid = meshes.cylinder(depth / 2, width, (0, 0, top), axis="y", sections=20)
            b.add("lid", lid, b.accent(0.5), flat_shaded=False)
            b.shape.add("curved top")
        else:
            b.add("lid", meshes.box((depth * 1.04, width * 1.04, 0.01), (0, 0, top + 0.005)), b.accent(0.5))
    if b.chance(recipe.top_handle):
        b.add("handle", meshes.loop_handle(width * 0.18, 0.003, (0, 0, top), normal="x"), b.accent(0.3))
    if b.chance(recipe.side_handles):
        for side in (1, -1):
            grip = meshes.box((depth * 0.3, 0.008, 0.006), (0, side * (width / 2 + 0.004), base + height * 0.75))
            b.add("handle", grip, b.accent(0.5))
    if b.chance(recipe.antenna):
        b.add("antenna", meshes.tilted_cylinder(0.0015, (-depth * 0.3, width * 0.35, top),
                                                (-depth * 0.3, width * 0.5, top + 0.07)), "gray")
    if b.chance(recipe.slots):
        count = b.pick((1, 2))
        for i in range(count):
            y = width * (0.0 if count == 1 else 0.2 * (1 if i else -1))
            b.add("slot", meshes.box((depth * 0.6, 0.008, 0.002), (0, y, top + 0.001)), "black")
    if b.chance(recipe.back_panel):
        b.add("back_panel", meshes.box((0.002, width * 0.9, height * 0.85), (-depth / 2 - 0.001, 0, base + height / 2)),
              b.color(differ_from=(b.body_color,)))


def add_open_shelves(b: Builder, depth: float, width: float, height: float, base: float) -> None:
    """A frame open at the front with shelves inside."""
    t = 0.005
    for y in (width / 2 - t / 2, -width / 2 + t / 2):
        b.add("side", meshes.box((depth, t, height), (0, y, base + height / 2)), counted=False)
    b.add("body", meshes.box((t, width, height), (-depth / 2 + t / 2, 0, base + height / 2)), counted=False)
    shelves = b.integer(2, 5) if height > 0.1 else b.integer(1, 2)
    shelf_color = b.accent(0.7)
    for i in range(shelves + 1):
        z = base + t / 2 + (height - t) * i / shelves
        b.add("shelf" if 0 < i < shelves else "frame", meshes.box((depth, width, t), (0, 0, z)),
              shelf_color if 0 < i < shelves else None, counted=0 < i < shelves)
    b.shape.add("open front")


def add_front(b: Builder, front: str, depth: float, width: float, height: float, base: float) -> None:
    x = depth / 2 + 0.0015
    mid = base + height / 2
    knob = b.accent(0.2)
    if front == "doors":
        doors = b.pick((1, 2))
        color = b.accent(0.6)
        for i in range(doors):
            y = 0.0 if doors == 1 else width * 0.23 * (1 if i else -1)
            b.add("door", meshes.box((0.003, width * 0.9 / doors, height * 0.88), (x, y, mid)), color)
            b.add("knob", meshes.sphere(0.004, (x + 0.004, y + (width * 0.18 if doors == 1 else -0.1 * y), mid)), knob)
    elif front == "drawers":
        drawers = b.integer(2, 5) if height > 0.1 else b.integer(1, 3)
        color = b.accent(0.6)
        for i in range(drawers):
            z = base + height * (i + 0.5) / drawers
            b.add("drawer", meshes.box((0.003, width * 0.88, height * 0.86 / drawers), (x, 0, z)), color)
            b.add("knob", meshes.sphere(0.004, (x + 0.004, 0, z)), knob)
    elif front == "cones":
        cones = b.integer(1, 3) if height > 0.11 else b.integer(1, 2)
        color = b.pick(("black", "gray", "white"))
        for i in range(cones):
            z = base + height * (i + 0.5) / cones
            r = min(width * 0.35, height / cones * 0.4)
            b.add("cone", meshes.cylinder(r, 0.004, (x, 0, z), axis="x", sections=24), color, flat_shaded=False)
    elif front == "screen":
        b.add("screen", meshes.box((0.002, width * 0.9, height * 0.85), (x, 0, mid)), "black")
    elif front == "dials":
        for i in range(b.integer(1, 3)):
            b.add("dial", meshes.cylinder(0.006, 0.005, (x + 0.002, width * (0.3 - 0.12 * i), mid), axis="x"), knob,
                  flat_shaded=False)
        b.add("grille", meshes.box((0.002, width * 0.4, height * 0.7), (x, -width * 0.2, mid)),
              b.color(differ_from=(b.body_color,)))
    elif front == "buttons":
        for i in range(b.integer(1, 3)):
            b.add("button", meshes.cylinder(0.004, 0.003, (x, 0, base + height * (0.85 - 0.1 * i)), axis="x"), knob,
                  flat_shaded=False)
        if b.chance(0.5):
            b.add("stripe", meshes.box((0.002, 0.006, height * 0.6), (x, width * 0.3, mid)),
                  b.color(differ_from=(b.body_color,)))
    elif front == "window":
        b.add("door", meshes.box((0.003, width * 0.65, height * 0.8), (x, -width * 0.12, mid)), "black")
        for i in range(b.integer(1, 3)):
            b.add("button", meshes.cylinder(0.004, 0.003, (x, width * 0.36, base + height * (0.75 - 0.2 * i)),
                                            axis="x"), knob, flat_shaded=False)
    elif front == "lever":
        b.add("lever", meshes.box((0.008, 0.012, 0.006), (x + 0.004, width * 0.3, base + height * 0.7)), knob)
    elif front == "latch":
        b.add("latch", meshes.box((0.004, 0.012, 0.014), (x + 0.001, 0, base + height * 0.85)), "gray")
    elif front == "label":
        b.add("label", meshes.box((0.002, width * 0.45, height * 0.35), (x, 0, mid)),
              b.color(differ_from=(b.body_color,)))
