"""What the generator prints and draws: the paper's Table-1-style fold table, word shares, a gallery."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from snare_ros.constants import NUM_VIEWS
from snare_ros.dataset.snare_format import Record, view_key

from .expressions import Expression, view_dependent
from .language import COLOR_WORDS, SHAPE_WORDS

GALLERY_ROWS = 14
GALLERY_TILE = 112
GALLERY_TEXT_H = 40


def words(text: str) -> list[str]:
    return [w.strip(".,").lower() for w in text.split()]


def hidden_in_some_view(record: Record, expression: Expression, facts: dict[str, dict]) -> bool:
    """Does the expression name a part that some view of the object it is about does not show?"""
    referent, distractor = facts[record.objects[record.ans]], facts[record.objects[1 - record.ans]]
    return any(view_dependent(c, referent, distractor) for c in expression.claims)


def summarise(planned: list, by_fold: dict[str, list[tuple[Record, Expression]]], facts: dict[str, dict]) -> dict:
    """Fold table (categories, objects, expressions) and, per expression type, word shares, length and
    the share naming a part that some views hide."""
    folds = {}
    for fold, pairs in by_fold.items():
        members = [o for o in planned if o.fold == fold]
        folds[fold] = {"categories": len({o.category for o in members}), "objects": len(members),
                       "expressions": len(pairs), "visual": sum(r.visual for r, _ in pairs),
                       "blind": sum(not r.visual for r, _ in pairs)}
    types = {}
    for name, visual in (("visual", True), ("blind", False)):
        chosen = [(r, e) for pairs in by_fold.values() for r, e in pairs if r.visual == visual]
        texts = [words(r.annotation) for r, _ in chosen]
        n = max(len(texts), 1)
        types[name] = {"expressions": len(texts),
                       "color_word_share": round(sum(any(w in COLOR_WORDS for w in t) for t in texts) / n, 3),
                       "shape_word_share": round(sum(any(w in SHAPE_WORDS for w in t) for t in texts) / n, 3),
                       "mean_words": round(sum(len(t) for t in texts) / n, 2),
                       "part_hidden_in_some_view_share": round(
                           sum(hidden_in_some_view(r, e, facts) for r, e in chosen) / n, 3)}
    return {"folds": folds, "types": types}


def format_summary(summary: dict) -> str:
    lines = [f"{'fold':<8}{'categories':>11}{'objects':>9}{'expressions':>13}{'visual':>8}{'blind':>7}"]
    totals = np.zeros(5, int)
    for fold, row in summary["folds"].items():
        values = [row[k] for k in ("categories", "objects", "expressions", "visual", "blind")]
        totals += values
        lines.append(f"{fold:<8}" + "".join(f"{v:>{w}}" for v, w in zip(values, (11, 9, 13, 8, 7), strict=True)))
    lines.append(f"{'total':<8}" + "".join(f"{v:>{w}}" for v, w in zip(totals, (11, 9, 13, 8, 7), strict=True)))
    lines.append(f"\n{'type':<8}{'colour words':>14}{'shape words':>13}{'mean words':>12}{'part hidden in a view':>23}")
    for name, row in summary["types"].items():
        lines.append(f"{name:<8}{row['color_word_share']:>14.1%}{row['shape_word_share']:>13.1%}"
                     f"{row['mean_words']:>12.2f}{row['part_hidden_in_some_view_share']:>23.1%}")
    rejected = summary.get("claims_rejected", {})
    if rejected:
        lines.append(f"\n{'claims the views could not back':<58}{'count':>8}")
        lines += [f"{rule:<58}{count:>8}" for rule, count in sorted(rejected.items(), key=lambda kv: -kv[1])]
    return "\n".join(lines)


def write_gallery(out_dir: Path, planned: list, by_fold: dict[str, list[tuple[Record, Expression]]]) -> Path:
    """Rows of objects (one per category, folds mixed) by their 8 views, each with two expressions."""
    first_of_category = list({o.category: o for o in reversed(planned)}.values())[::-1]
    per_fold = {f: [o for o in first_of_category if o.fold == f] for f in ("train", "val", "test")}
    chosen = [o for fold, objs in per_fold.items() for o in objs[:GALLERY_ROWS // 2 if fold == "train" else 4]]
    about = {}
    for pairs in by_fold.values():
        for record, _ in pairs:
            about.setdefault((record.objects[record.ans], record.visual), record.annotation)
    rows = []
    for obj in chosen:
        tiles = [cv2.resize(cv2.imread(str(out_dir / "views" / f"{view_key(obj.object_id, i)}.png")),
                            (GALLERY_TILE, GALLERY_TILE)) for i in range(NUM_VIEWS)]
        text = np.full((GALLERY_TEXT_H, GALLERY_TILE * NUM_VIEWS, 3), 255, np.uint8)
        cv2.putText(text, f"{obj.object_id} ({obj.fold})  visual: {about.get((obj.object_id, True), '-')}",
                    (4, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
        cv2.putText(text, f"blindfolded: {about.get((obj.object_id, False), '-')}", (4, 34),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
        rows += [np.concatenate(tiles, axis=1), text]
    path = out_dir / "gallery.png"
    cv2.imwrite(str(path), np.concatenate(rows, axis=0))
    return path
