"""The SimSNARE audit: its judge on hand-made objects whose truth is known, and a real run on a tiny dataset."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import trimesh

from snare_ros.dataset.simsnare.generate import PRESETS, generate
from snare_ros.dataset.simsnare.render import ViewCamera, ViewRenderer
from snare_ros.sim.objects import ObjectModel, Part

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
import simsnare_audit as audit  # noqa: E402

CAMERA = {"elevation_deg": 40.0, "distance": 0.45}


def box(extents: tuple[float, float, float], centre: tuple[float, float, float]) -> trimesh.Trimesh:
    return trimesh.creation.box(extents, trimesh.transformations.translation_matrix(centre))


def boxy_object(lid_color: str) -> ObjectModel:
    """A red box 6 x 6 x 8 cm with a lid on top and two yellow knobs apart on its front (+x); the
    red-lidded one also has a red C-shaped handle on its side (+y)."""
    parts = [Part("body", box((0.06, 0.06, 0.08), (0.0, 0.0, 0.04)), "red"),
             Part("lid", box((0.06, 0.06, 0.012), (0.0, 0.0, 0.086)), lid_color)]
    parts += [Part("knob", box((0.012, 0.014, 0.014), (0.036, y, 0.045)), "yellow") for y in (-0.017, 0.017)]
    if lid_color == "red":
        parts += [Part("handle", box((0.01, 0.025, 0.008), (0.0, 0.0425, z)), "red") for z in (0.02, 0.06)]
        parts.append(Part("handle", box((0.01, 0.008, 0.048), (0.0, 0.051, 0.04)), "red"))
    return ObjectModel(f"test_{lid_color}", "box", 0, parts)


@pytest.fixture(scope="module")
def seen() -> dict[str, audit.Seen]:
    with ViewRenderer(128) as renderer:
        return {color: audit.measure(model, audit.render_views(renderer, model, ViewCamera(**CAMERA)))
                for color, model in ((c, boxy_object(c)) for c in ("blue", "red"))}


def claim(kind: str, value: str = "", role: str = "", number: int = 0, direction: int = 0) -> dict:
    return {"kind": kind, "value": value, "role": role, "number": number, "direction": direction, "telling": True}


def test_colours_of_a_known_object(seen):
    lidded = seen["blue"]
    assert lidded.body_color == "red"
    assert audit.judge(claim("color", "red"), lidded, seen["red"]) is True
    assert audit.judge(claim("color", "green"), lidded, seen["red"]) is False
    assert audit.judge(claim("color", "blue"), lidded, seen["red"]) is None  # the lid is 40% of the pixels
    assert audit.judge(claim("not_color", "green"), lidded, seen["red"]) is True
    assert audit.judge(claim("also_color", "blue"), lidded, seen["red"]) is True
    assert audit.judge(claim("mono", "red"), lidded, seen["red"]) is False
    assert audit.judge(claim("part_color", "blue", "lid"), lidded, seen["red"]) is True


def test_parts_and_counts_of_a_known_object(seen):
    lidded, plain = seen["blue"], seen["red"]
    assert audit.judge(claim("has", role="lid"), lidded, plain) is True
    assert audit.judge(claim("lacks", role="lid"), lidded, plain) is False
    assert audit.judge(claim("count", role="knob", number=2), lidded, plain) is True
    assert audit.judge(claim("count", role="knob", number=1), lidded, plain) is False


def test_a_part_of_its_objects_colour_is_seen_only_where_it_sticks_out(seen):
    """The red lid flush on the red box is a top, not a lid one can point at, in any view; the red
    handle on its side shows by its shape (the hole it makes in the silhouette) from the front and
    the back, where its C stands out against the background."""
    assert seen["red"].made_out["lid"] == []
    assert audit.judge(claim("has", role="lid"), seen["red"], seen["blue"]) is False
    assert {0, 4} <= set(seen["red"].made_out["handle"])
    assert audit.judge(claim("lacks", role="handle"), seen["blue"], seen["red"]) is True


def test_proportions_compare_silhouettes(seen):
    """A box is neither taller, wider nor "tall" against itself; the handled box is wider for its
    height than the other by 7%, under the visible margin."""
    lidded, handled = seen["blue"], seen["red"]
    assert audit.judge(claim("bigger", "height", direction=1), lidded, lidded) is False
    assert audit.judge(claim("bigger", "width", direction=1), lidded, lidded) is False
    assert audit.judge(claim("shape", "tall"), lidded, lidded) is False
    assert audit.judge(claim("bigger", "width", direction=1), handled, lidded) is None


@pytest.mark.integration
def test_audit_run_on_a_tiny_dataset(tmp_path):
    data = tmp_path / "tiny"
    generate(data, PRESETS["tiny"], seed=0, image_size=64, gallery=False)
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "simsnare_audit.py"), "--dataset", str(data),
                          "--records", "40", "--seed", "1"], capture_output=True, text=True, check=True, cwd=ROOT)
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["records"] == 40
    assert set(result["overall"]) == {"claims_true_of_referent", "telling_false_of_distractor", "expressions_pass"}
    assert result["overall"]["claims_true_of_referent"]["n"] > 0
    assert set(result["by_kind"]) <= set(audit.GROUPS.values())
    assert {"not_checked", "failed_claims_by_kind", "failing_examples", "size_rule"} <= set(result)
    assert result["rerender_max_mean_abs_diff"] < 1.0
    assert result["size_rule"]["crop_long_side_cv"] < result["size_rule"]["real_long_side_cv"]
