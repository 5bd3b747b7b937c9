"""Records and view naming of the real SNARE release, shared by the real files and SimSNARE.

An annotation file is a JSON list of {"visual", "annotation", "objects", "ans"} records; test-fold
records have no "ans" (and no "visual"). Views are keyed "<object id>-<i>" with i = 0..13 the
ShapeNetSem screenshot views, of which 6..13 are the 8 horizontal views at 45 degree steps.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from snare_ros.constants import NUM_VIEWS

FIRST_HORIZONTAL_VIEW = 6


@dataclass(frozen=True)
class Record:
    """One referring expression about one of two (or more) objects."""

    annotation: str
    objects: tuple[str, ...]
    ans: int | None = None
    visual: bool | None = None

    def to_json(self) -> dict:
        out: dict = {}
        if self.visual is not None:
            out["visual"] = self.visual
        out["annotation"] = self.annotation
        out["objects"] = list(self.objects)
        if self.ans is not None:
            out["ans"] = self.ans
        return out


def load_records(path: str | Path) -> list[Record]:
    """Read an annotation file; a record without a label (the test fold) keeps ans=None."""
    raw = json.loads(Path(path).read_text())
    if not isinstance(raw, list):
        raise ValueError(f"{path}: expected a JSON list of records, got {type(raw).__name__}")
    records = []
    for i, r in enumerate(raw):
        try:
            records.append(Record(annotation=str(r["annotation"]), objects=tuple(r["objects"]),
                                  ans=r.get("ans"), visual=r.get("visual")))
        except (KeyError, TypeError) as err:
            raise ValueError(f"{path}: record {i} is not a SNARE record ({err!r})") from err
    return records


def save_records(path: str | Path, records: list[Record]) -> None:
    Path(path).write_text(json.dumps([r.to_json() for r in records], indent=1))


def view_key(object_id: str, view: int) -> str:
    """Feature/image key of horizontal view 0..7 of an object, in the real release's numbering."""
    if not 0 <= view < NUM_VIEWS:
        raise ValueError(f"view must be in 0..{NUM_VIEWS - 1}, got {view}")
    return f"{object_id}-{view + FIRST_HORIZONTAL_VIEW}"
