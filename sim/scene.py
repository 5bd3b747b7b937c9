"""Scenes: lists of objects with poses, loaded into and cleared from a world."""

from __future__ import annotations

import json
import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import pybullet as p

SHAPES = ("box", "cylinder", "sphere")
MAX_SCENE_FILE_BYTES = 1_000_000
MAX_SHOWN_PATH = 200  # characters of a path or an error quoted in a reason
MAX_OBJECTS = 100  # placement checks are pairwise
MAX_PRIMITIVE_SIZE_M = 1.0  # the table is 0.8 x 1.2 m


class SceneError(ValueError):
    """A scene the world refuses to load, with the reason; the table stays as it was."""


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
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"object names must be non-empty strings, got {self.name!r}")
        numbers = (self.x, self.y, self.yaw, *self.size, *self.color)
        if len(self.size) != 3 or len(self.color) != 3 or not all(_is_finite_number(v) for v in numbers):
            raise ValueError(f"object {self.name!r}: x, y, yaw, three sizes and three colour values must be "
                             f"finite numbers, got x={self.x!r} y={self.y!r} yaw={self.yaw!r} size={self.size!r} "
                             f"color={self.color!r}")
        if self.dataset_id is None and self.shape not in SHAPES:
            raise ValueError(f"object {self.name!r}: unknown shape {self.shape!r} (one of {SHAPES})")
        if self.dataset_id is None and not (0 < min(self.size) and max(self.size) <= MAX_PRIMITIVE_SIZE_M):
            raise ValueError(f"object {self.name!r}: sizes must be in (0, {MAX_PRIMITIVE_SIZE_M}] m, got {self.size}")


@dataclass(frozen=True)
class Scene:
    objects: tuple[SceneObject, ...] = field(default_factory=tuple)
    dataset_dir: str | None = None

    def __post_init__(self) -> None:
        if len(self.objects) > MAX_OBJECTS:
            raise ValueError(f"a scene holds at most {MAX_OBJECTS} objects, got {len(self.objects)}")
        repeated = sorted(name for name, count in Counter(o.name for o in self.objects).items() if count > 1)
        if repeated:
            raise ValueError(f"object names must be unique; repeated: {', '.join(repeated)}")

    def to_json(self) -> str:
        return json.dumps({"dataset_dir": self.dataset_dir, "objects": [asdict(o) for o in self.objects]})

    @staticmethod
    def from_json(text: str) -> Scene:
        raw = json.loads(text)
        if not isinstance(raw, dict) or not isinstance(raw.get("objects", []), list) \
                or not all(isinstance(o, dict) for o in raw.get("objects", [])):
            raise ValueError("a scene is a JSON object with a list of objects, each a JSON object")
        if not isinstance(raw.get("dataset_dir"), (str, type(None))):
            raise ValueError(f"dataset_dir must be a path or null, got {raw['dataset_dir']!r}")
        objects = tuple(SceneObject(**{**o, "size": tuple(o.get("size", (0.05, 0.05, 0.1))),
                                       "color": tuple(o.get("color", (0.8, 0.2, 0.2)))})
                        for o in raw.get("objects", []))
        return Scene(objects, raw.get("dataset_dir"))

    @staticmethod
    def load(path: str | Path) -> Scene:
        try:
            return Scene.from_json(Path(path).read_text())
        except (OSError, ValueError, TypeError, RecursionError) as err:  # RecursionError: JSON nested too deep
            raise ValueError(f"cannot read scene file {path}: {err}") from err


def read_scene_file(path: str, scene_dirs: Sequence[str]) -> Scene:
    """The scene in path, which must be a file inside one of scene_dirs once symlinks are followed.

    Whoever can set the sim's scene_file parameter names the path, so nothing outside the configured
    directories is opened, and nothing but a regular file of reasonable size (a FIFO would block the sim).
    """
    shown = path if len(path) <= MAX_SHOWN_PATH else f"{path[:MAX_SHOWN_PATH]}..."
    try:
        real = Path(path).resolve()
        allowed = [Path(d).resolve() for d in scene_dirs]
        inside = any(real.is_relative_to(d) for d in allowed)
        regular = inside and real.is_file()
        too_big = regular and real.stat().st_size > MAX_SCENE_FILE_BYTES
    except (OSError, RuntimeError, ValueError) as err:  # a name too long, a symlink loop, a NUL byte
        raise SceneError(f"scene file {shown}: {str(err)[:MAX_SHOWN_PATH]}") from err
    if not inside:
        raise SceneError(f"scene file {shown} is outside the scene directories "
                         f"({', '.join(map(str, allowed)) or 'none'}; see the sim's scene_dirs parameter)")
    if not regular:
        raise SceneError(f"scene file {shown} does not exist or is not a regular file")
    if too_big:
        raise SceneError(f"scene file {shown} is larger than {MAX_SCENE_FILE_BYTES} bytes")
    return Scene.load(real)


def _is_finite_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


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
