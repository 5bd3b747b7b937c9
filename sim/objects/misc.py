"""Lamps and hand tools; tools lie flat on the table with the handle toward +y."""

from __future__ import annotations

from . import meshes
from .builder import Builder


def build_lamp(b: Builder) -> None:
    square_base = b.chance(0.4)
    base_r = b.uniform(0.03, 0.045)
    base_h = b.uniform(0.008, 0.02)
    base = meshes.box((2 * base_r, 2 * base_r, base_h), (0, 0, base_h / 2)) if square_base else \
        meshes.cylinder(base_r, base_h, (0, 0, base_h / 2), sections=24)
    b.add("base", base, b.accent(0.6), flat_shaded=square_base)
    b.shape.add("square base" if square_base else "round base")
    pole_h = b.uniform(0.1, 0.16)
    bent = b.chance(0.35)
    top = (base_r * 0.8 if bent else 0.0, 0.0, base_h + pole_h)
    b.add("pole", meshes.tilted_cylinder(0.003, (0, 0, base_h), top), b.accent(0.5), counted=False)
    if bent:
        b.shape.add("bent arm")
    shade_h = b.uniform(0.035, 0.06)
    r_low = b.uniform(0.025, 0.042)  # narrow enough that the pole shows under it from above
    kind = b.pick(("cone", "drum", "dome"))
    r_top = {"cone": r_low * 0.45, "drum": r_low, "dome": r_low * 0.2}[kind]
    z0 = top[2] - shade_h * 0.6
    profile = [(r_low, z0), (r_top, z0 + shade_h), (r_top - 0.002, z0 + shade_h), (r_low - 0.002, z0)]
    shade = meshes.lathe([(r_low, z0), (r_low * 0.7 if kind == "dome" else r_low, z0)] + profile[1:])
    shade.apply_translation([top[0], 0, 0])
    b.add("shade", shade, b.accent(0.3), flat_shaded=False)
    b.shape.update({"cone": ("cone shaped shade",), "drum": ("cylindrical shade",), "dome": ("dome shade",)}[kind])
    b.shape.add("tall" if pole_h > 0.12 else "short")


def build_hammer(b: Builder) -> None:
    length = b.uniform(0.11, 0.15)
    r = b.uniform(0.005, 0.008)
    b.add("handle", meshes.cylinder(r, length, (0, 0, r), axis="y", sections=12), b.accent(0.2), flat_shaded=False)
    head_l = b.uniform(0.04, 0.06)
    head = b.uniform(0.012, 0.02)
    b.add("head", meshes.box((head_l, head, head), (0, -length / 2, head / 2)), b.pick(("gray", "black", "gray")))
    if b.chance(0.5):
        claw_z = head / 4 + meshes.SINK_M  # its bottom off the head's, which lies on the table
        b.add("claw", meshes.box((head_l * 0.5, head * 0.6, head * 0.5), (-head_l * 0.7, -length / 2, claw_z)),
              b.parts[-1].color)
    b.shape.update(("long", "thin") if r < 0.0065 else ("long", "thick handle"))
    b.shape.add("big head" if head_l > 0.05 else "small head")


def build_spatula(b: Builder) -> None:
    length = b.uniform(0.08, 0.11)
    b.add("handle", meshes.box((0.012, length, 0.008), (0, length / 2, 0.004)), b.accent(0.3))
    blade_w = b.uniform(0.035, 0.06)
    blade_l = b.uniform(0.04, 0.06)
    b.add("blade", meshes.box((blade_w, blade_l, 0.003), (0, -blade_l / 2, 0.0015)), b.accent(0.5))
    if b.chance(0.5):
        for i in range(b.integer(2, 4)):
            b.add("slot", meshes.box((0.004, blade_l * 0.6, 0.001), (blade_w * (0.3 - 0.2 * i), -blade_l / 2, 0.0032)),
                  "black")
    b.shape.update(("flat", "wide blade" if blade_w > 0.048 else "narrow blade"))


def build_pan(b: Builder) -> None:
    """A frying pan: shallow (depth a tenth to a sixth of its width) with a handle about as long as
    the pan is wide; a lid, when there is one, differs in colour so that it shows."""
    r = b.uniform(0.04, 0.05)
    h = 2 * r * b.uniform(0.1, 0.16)
    wall = 0.003
    b.add("body", meshes.lathe([(0, 0), (r * 0.85, 0), (r, h), (r - wall, h), (r * 0.85 - wall, wall), (0, wall)]),
          counted=False, flat_shaded=False)
    length = 2 * r * b.uniform(0.85, 1.1)
    b.add("handle", meshes.box((0.012, length, 0.007), (0, r + length / 2 - 0.002, h - 0.004)), b.accent(0.3))
    if b.chance(0.3):
        b.add("lid", meshes.lathe([(0, h + 0.012), (r * 0.97, h), (r * 0.97, h + 0.002), (0, h + 0.014)]),
              b.color(differ_from=(b.body_color,)), flat_shaded=False)
    b.shape.update(("round", "flat", "shallow" if h < 0.26 * r else "deep"))
