"""Scenes: lists of objects with poses, loaded into and cleared from a world."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import pybullet as p

SHAPES = ("box", "cylinder", "sphere")


@dataclass(frozen=True)
class SceneObject:
    """One object on the table: a primitive (shape, size, colour) or a SimSNARE object (dataset_id).

    size is (x, y, z) extents in metres for a box, (diameter, diameter, height) for a cylinder and
    (diameter,)*3 for a sphere; the object rests on the table at (x, y) turned by yaw radians.
    """

    name: str
    x: float
    y: float
    yaw: float = 0.0
    shape: str = "box"
    size: tuple[float, float, float] = (0.05, 0.05, 0.1)
    color: tuple[float, float, float] = (0.8, 0.2, 0.2)
    dataset_id: str | None = None

    def __post_init__(self) -> None:
        if self.dataset_id is None and self.shape not in SHAPES:
            raise ValueError(f"object {self.name!r}: unknown shape {self.shape!r} (one of {SHAPES})")
        if self.dataset_id is None and min(self.size) <= 0:
            raise ValueError(f"object {self.name!r}: sizes must be positive, got {self.size}")


@dataclass(frozen=True)
class Scene:
    objects: tuple[SceneObject, ...] = field(default_factory=tuple)
    dataset_dir: str | None = None

    def to_json(self) -> str:
        return json.dumps({"dataset_dir": self.dataset_dir, "objects": [asdict(o) for o in self.objects]})

    @staticmethod
    def from_json(text: str) -> Scene:
        raw = json.loads(text)
        objects = tuple(SceneObject(**{**o, "size": tuple(o.get("size", (0.05, 0.05, 0.1))),
                                       "color": tuple(o.get("color", (0.8, 0.2, 0.2)))})
                        for o in raw.get("objects", []))
        return Scene(objects, raw.get("dataset_dir"))

    @staticmethod
    def load(path: str | Path) -> Scene:
        try:
            return Scene.from_json(Path(path).read_text())
        except (OSError, ValueError, TypeError) as err:
            raise ValueError(f"cannot read scene file {path}: {err}") from err


def spawn_primitive(client: int, obj: SceneObject) -> int:
    """A rigid primitive of 0.2 kg resting on z = 0."""
    sx, sy, sz = obj.size
    if obj.shape == "box":
        kw = {"halfExtents": [sx / 2, sy / 2, sz / 2]}
    elif obj.shape == "cylinder":
        kw = {"radius": sx / 2, "height": sz}
    else:
        kw = {"radius": sx / 2}
    geom = {"box": p.GEOM_BOX, "cylinder": p.GEOM_CYLINDER, "sphere": p.GEOM_SPHERE}[obj.shape]
    collision = p.createCollisionShape(geom, **kw, physicsClientId=client)
    visual = p.createVisualShape(geom, rgbaColor=[*obj.color, 1.0], **({"length": sz, "radius": sx / 2}
                                 if obj.shape == "cylinder" else kw), physicsClientId=client)
    orientation = p.getQuaternionFromEuler([0.0, 0.0, obj.yaw])
    return p.createMultiBody(0.2, collision, visual, [obj.x, obj.y, sz / 2], orientation,
                             physicsClientId=client)
