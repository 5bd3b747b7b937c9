"""The paper's robot experiment at scale, paired: every method answers the same seeded episodes from the same views.

    .venv/bin/python benchmarks/episodes.py [--episodes 300] [--dataset data/simsnare] [--checkpoint PATH]
        [--expressions simsnare|metric-size] [--baseline-checkpoint PATH]

Each episode puts a test record's two objects at random orientations in front of the simulated Panda; every
method answers the record's expression through the segmenter (never ground truth) and the arm. The view from
each vantage point is rendered and segmented once per episode and shared by every method that looks from there,
so that methods differ only in what they choose and how they decide (paired on the same images). Methods: each
head (zero-shot, MATCH, LaGOR) on one view and on two (the grounder's default fixed second vantage), and LaGOR
with a random second vantage, with next-best-view, without measured size (metric_size off) and on one and two
views of upright crops (the segmenter's upright_crops on: the same frames, each object cropped as a level camera
aimed at it would see it). Pairs: two views against one for each head and for upright crops, next-best-view
against a random second view, the default with and without measured size, upright against the camera's crops; each
with the paired difference (95% interval), the flips both ways and an exact McNemar test. With
--expressions metric-size each episode's expression is instead one about a clear difference (25%) in the two
objects' true height, footprint or size ("the taller one"); drafted episodes without one are skipped. Accuracy is also
split by the number of candidates the first view had. --baseline-checkpoint adds each head on one and two views
from another checkpoint, paired with the same methods of --checkpoint on the same views (what a retrained
model buys on the robot). The last line of stdout is the JSON of figures.
"""

from __future__ import annotations

import argparse
import json
import math
import random
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet as p
from scipy import stats
from tqdm import tqdm

from snare_ros.dataset.snare_format import load_records
from snare_ros.metric_size import measures
from snare_ros.models import load_grounding_model
from snare_ros.perception import Segmenter, SegmenterConfig
from snare_ros.referent import ReferentSelector, SelectorConfig
from snare_ros.robots import SeenObject
from snare_ros.robots.sim_robot import SimRobot
from snare_ros.sim.camera import Frame
from snare_ros.sim.tabletop import load_tabletop
from snare_ros.sim.world import SimWorld

CAMERA, UPRIGHT = "camera", "upright"  # crops as the camera sees the object (default), as a level camera aimed at it


@dataclass(frozen=True)
class Method:
    name: str
    head: str
    views: int
    policy: str
    metric_size: bool = True
    baseline: bool = False  # the head of --baseline-checkpoint
    crops: str = CAMERA


METHODS = (Method("zero-shot, one view", "zero-shot", 1, "fixed"),
           Method("zero-shot, two views", "zero-shot", 2, "fixed"),
           Method("MATCH, one view", "match", 1, "fixed"),
           Method("MATCH, two views", "match", 2, "fixed"),
           Method("LaGOR, one view", "lagor", 1, "fixed"),
           Method("LaGOR, two views (default)", "lagor", 2, "fixed"),
           Method("LaGOR, random second view", "lagor", 2, "random"),
           Method("LaGOR, next-best-view", "lagor", 2, "next-best-view"),
           Method("LaGOR, two views, no metric size", "lagor", 2, "fixed", metric_size=False),
           Method("LaGOR, one view, upright crops", "lagor", 1, "fixed", crops=UPRIGHT),
           Method("LaGOR, two views, upright crops", "lagor", 2, "fixed", crops=UPRIGHT))
PAIRS = (("zero-shot, two views", "zero-shot, one view"), ("MATCH, two views", "MATCH, one view"),
         ("LaGOR, two views (default)", "LaGOR, one view"),
         ("LaGOR, next-best-view", "LaGOR, random second view"),
         ("LaGOR, two views (default)", "LaGOR, two views, no metric size"),
         ("LaGOR, two views, upright crops", "LaGOR, one view, upright crops"),
         ("LaGOR, one view, upright crops", "LaGOR, one view"),
         ("LaGOR, two views, upright crops", "LaGOR, two views (default)"))
BASELINE = ", baseline checkpoint"
BASELINE_METHODS = tuple(Method(m.name + BASELINE, m.head, m.views, m.policy, baseline=True)
                         for m in METHODS if m.policy == "fixed" and m.metric_size and m.crops == CAMERA)
# --expressions metric-size: what a person at the table says of two objects that differ in measured size.
# The words are plain English size adjectives (so also the ones snare_ros.metric_size reads).
METRIC_PHRASES = {("height", 1): ("the taller one", "the tall object", "pick the taller of the two"),
                  ("height", -1): ("the shorter one", "the short object", "the one that is lower"),
                  ("size", 1): ("the bigger one", "the larger object", "the big one"),
                  ("size", -1): ("the smaller one", "the little object", "the smaller of the two"),
                  ("width", 1): ("the wider one", "the broader object", "the wide one"),
                  ("width", -1): ("the narrower one", "the thinner object", "the narrow one")}
CLEAR_RATIO = 1.25  # a difference a person would name: one object 25% taller, wider or bigger
METRIC_DRAFTS = 5  # records drafted per episode asked for: about half have a clear difference


class SharedViewsRobot(SimRobot):
    """SimRobot that renders each vantage once per episode and segments that frame once per crop style
    (segmenters: style -> Segmenter; `crops` picks the one later looks use), so every look from there sees the
    same objects (ids included); it counts the views whose number of candidates differs from the objects'."""

    def __init__(self, world: SimWorld, segmenters: dict[str, Segmenter] | None = None) -> None:
        self.segmenters = segmenters or {CAMERA: Segmenter()}
        self.crops = next(iter(self.segmenters))
        super().__init__(world, self.segmenters[self.crops])
        self.objects = self.views = self.wrong_count = 0
        self.frames: dict[str, Frame] = {}
        self.seen: dict[tuple[str, str], list[SeenObject]] = {}
        self.reachable: dict[str, bool] = {}
        self.at = self.physical = ""  # the vantage the selector asked for, the one the camera stands at
        self.rendering = self.segmentation = 0.0

    def new_scene(self) -> None:
        self.rendering += self.times.rendering
        self.segmentation += self.times.segmentation
        super().new_scene()
        self.frames, self.seen, self.reachable, self.at, self.physical = {}, {}, {}, "", ""

    def move(self, vantage: str) -> bool:
        if vantage not in self.reachable:
            self.reachable[vantage] = super().move(vantage)
            self.physical = vantage if self.reachable[vantage] else self.physical
        if self.reachable[vantage]:
            self.at = vantage
        return self.reachable[vantage]

    def look(self, leave_for: str | None = None) -> list[SeenObject]:
        if self.at not in self.frames:
            if self.at != self.physical:
                super().move(self.at)
                self.physical = self.at
            self.frames[self.at] = self.capture()
        if (self.crops, self.at) not in self.seen:
            first = not any((style, self.at) in self.seen for style in self.segmenters)
            self.segmenter = self.segmenters[self.crops]
            self.seen[self.crops, self.at] = seen = self.objects_in(self.frames[self.at])
            if first:
                self.views += 1
                self.wrong_count += len(seen) != self.objects
        return self.seen[self.crops, self.at]


def wilson(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95% Wilson score interval of a proportion."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (centre - half, centre + half)


def paired(a: list[bool], b: list[bool]) -> dict:
    """a against b on the same episodes: difference with a 95% interval, flips, exact McNemar p."""
    n = len(a)
    to_right = sum(x and not y for x, y in zip(a, b, strict=True))  # a right where b was wrong
    to_wrong = sum(y and not x for x, y in zip(a, b, strict=True))
    diff = (to_right - to_wrong) / n
    half = 1.96 * math.sqrt(max(0.0, to_right + to_wrong - (to_right - to_wrong) ** 2 / n)) / n
    p = stats.binomtest(min(to_right, to_wrong), to_right + to_wrong, 0.5).pvalue if to_right + to_wrong else 1.0
    return {"difference": round(diff, 4), "ci95": [round(diff - half, 4), round(diff + half, 4)],
            "right_only_first": to_right, "right_only_second": to_wrong, "p_mcnemar": round(float(p), 5)}


def is_right(answer, truth: dict[str, np.ndarray], meant: str) -> bool:
    """Whether the answer chose an object and the ground-truth object nearest its position is the one meant."""
    chosen = min(truth, key=lambda n: np.linalg.norm(truth[n] - np.array(answer.chosen_position[:2])))
    return answer.chosen_id != 0 and chosen == meant


def true_sizes(world: SimWorld) -> dict[str, np.ndarray]:
    """Name -> (x extent, y extent, height) of each object's axis-aligned box over all its links (a SimSNARE
    object's parts are links of its body), metres; it rests on the table."""
    sizes = {}
    for t in world.ground_truth():
        links = range(-1, p.getNumJoints(t["body"], physicsClientId=world.client))
        boxes = np.array([p.getAABB(t["body"], link, physicsClientId=world.client) for link in links])
        sizes[t["name"]] = boxes[:, 1].max(axis=0) - boxes[:, 0].min(axis=0)
    return sizes


def metric_expression(record, sizes: dict[str, np.ndarray], rng: random.Random) -> tuple[str, int] | None:
    """An expression about a clear difference in measured size between the record's two objects and the index of
    the one it means; None when none of height, width and size differs by CLEAR_RATIO."""
    values = measures(np.stack([sizes[o] for o in record.objects]))
    clear = [(name, direction) for name, v in values.items() for direction in (1, -1)
             if max(v) >= CLEAR_RATIO * min(v)]
    if not clear:
        return None
    name, direction = rng.choice(clear)
    v = values[name]
    return rng.choice(METRIC_PHRASES[(name, direction)]), int(np.argmax(v) if direction > 0 else np.argmin(v))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=300, help="number of seeded episodes")
    parser.add_argument("--dataset", type=Path, default=Path("data/simsnare"), help="SimSNARE dataset")
    parser.add_argument("--checkpoint", default=None, help="grounding checkpoint (default: the shipped one)")
    parser.add_argument("--baseline-checkpoint", help="a checkpoint whose heads answer the same views beside them")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--expressions", choices=("simsnare", "metric-size"), default="simsnare",
                        help="the records' own expressions, or ones about a clear difference in measured size")
    args = parser.parse_args()
    records = [r for r in load_records(args.dataset / "test.json") if len(r.objects) == 2]
    rng = random.Random(args.seed)
    # Records drawn up front (the same episodes whatever the methods); metric-size drafts more and uses the
    # first --episodes of them with a clear size difference.
    drafts = [rng.choice(records) for _ in range(args.episodes * (METRIC_DRAFTS if args.expressions == "metric-size"
                                                                    else 1))]
    methods = METHODS + (BASELINE_METHODS if args.baseline_checkpoint else ())
    pairs = PAIRS + tuple((m.name.removesuffix(BASELINE), m.name) for m in methods if m.baseline)
    models = {(m.baseline, m.head): load_grounding_model(args.baseline_checkpoint if m.baseline else args.checkpoint,
                                                         head=m.head) for m in methods}
    selectors = {m.name: ReferentSelector(models[m.baseline, m.head], SelectorConfig(
        num_views=m.views, policy=m.policy, metric_size=m.metric_size), seed=args.seed)
        for m in methods}
    world = SimWorld()
    robot = SharedViewsRobot(world, {CAMERA: Segmenter(), UPRIGHT: Segmenter(SegmenterConfig(upright_crops=True))})
    right = {m.name: [] for m in methods}
    views = {m.name: [] for m in methods}
    failed = {m.name: 0 for m in methods}
    model_s = {m.name: 0.0 for m in methods}
    first_count: list[int] = []
    redrawn = 0
    start = time.monotonic()
    skipped = done = 0
    progress = tqdm(total=args.episodes, desc="episodes", unit="episode")
    for record in drafts:
        if done == args.episodes:
            break
        redrawn += load_tabletop(world, record.objects, rng, args.dataset)
        expression, target = record.annotation, record.ans
        if args.expressions == "metric-size":
            said = metric_expression(record, true_sizes(world), rng)
            if said is None:
                skipped += 1
                continue
            expression, target = said
        truth = {t["name"]: np.array(t["position"][:2]) for t in world.ground_truth()}
        robot.objects = len(record.objects)
        robot.new_scene()
        for method in methods:
            robot.crops = method.crops
            answer = selectors[method.name].answer(expression, robot)
            right[method.name].append(is_right(answer, truth, record.objects[target]))
            views[method.name].append(len(answer.vantages))
            failed[method.name] += answer.status.value >= 2
            model_s[method.name] += answer.model_time
        first_count.append(len(robot.seen.get((CAMERA, "initial"), [])))
        done += 1
        progress.update()
    progress.close()
    robot.new_scene()
    world.close()
    n = done
    if n == 0:
        raise SystemExit(f"none of the {skipped} drafted episodes had a clear size difference: ask for more episodes")
    figures = {"episodes": n, "expressions": args.expressions, "without_a_clear_size_difference": skipped,
               "dataset": str(args.dataset), "seed": args.seed, "checkpoint": args.checkpoint,
               "baseline_checkpoint": args.baseline_checkpoint,
               "wall_s": round(time.monotonic() - start), "views_rendered": robot.views, "placements_redrawn": redrawn,
               "render_s_per_episode": round(robot.rendering / n, 3),
               "segmentation_s_per_episode": round(robot.segmentation / n, 3),
               "wrong_candidate_count_share": robot.wrong_count / max(1, robot.views),
               "wrong_candidate_count_ci95": list(wilson(robot.wrong_count, robot.views)), "methods": {}, "pairs": {}}
    counts = sorted(set(first_count))
    for name, hits in right.items():
        figures["methods"][name] = {
            "accuracy": sum(hits) / n, "ci95": list(wilson(sum(hits), n)), "mean_views": float(np.mean(views[name])),
            "failed_requests": failed[name], "model_ms_per_episode": round(1000 * model_s[name] / n, 1),
            "accuracy_by_first_view_candidates": {
                str(c): [sum(h for h, k in zip(hits, first_count, strict=True) if k == c), first_count.count(c)]
                for c in counts}}
        low, high = figures["methods"][name]["ci95"]
        print(f"{name:48} accuracy {sum(hits) / n:.3f} [{low:.3f}, {high:.3f}]  views {np.mean(views[name]):.2f}",
              flush=True)
    for first, second in pairs:
        figures["pairs"][f"{first} vs {second}"] = result = paired(right[first], right[second])
        print(f"{first} vs {second}: {result['difference']:+.3f} {result['ci95']}, flips "
              f"+{result['right_only_first']}/-{result['right_only_second']}, McNemar p={result['p_mcnemar']}",
              flush=True)
    low, high = figures["wrong_candidate_count_ci95"]
    print(f"views with a wrong number of candidates: {robot.wrong_count} of {robot.views} "
          f"({figures['wrong_candidate_count_share']:.3f} [{low:.3f}, {high:.3f}])", flush=True)
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
