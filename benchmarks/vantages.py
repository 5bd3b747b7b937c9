"""Which fixed second vantage pays off: one head with one view and with two from each second vantage, paired on
the same seeded episodes, and why (is the second view's information new, or is it lost in the fusion?).

    .venv/bin/python benchmarks/vantages.py [--episodes 200] [--split val] [--dataset data/simsnare]
        [--head lagor] [--checkpoint PATH]

Episodes are benchmarks/episodes.py's (a record's two objects at random orientations, the segmenter's crops,
each vantage rendered and segmented once per episode), drawn from --split's records: choose on val, confirm on
test. For each vantage V of the grounder's second_vantages: the head answering from the initial view and V's
(two views, the fixed policy), the same two views fused by score (models.heads.ScoreFusion: the head scores
each view alone and the scores are averaged), V's view alone, the share of episodes where either single view
was right (the most a fusion of the two could reach) and where both single views agreed; each also on the
visual and the blind records. Pairs: two views from V (each fusion) against the initial view alone, and score
fusion against feature fusion (difference, 95% interval, flips, exact McNemar p). The last line of stdout is
the JSON of figures.
"""

from __future__ import annotations

import argparse
import json
import random
import time
from pathlib import Path

import numpy as np
from episodes import SharedViewsRobot, is_right, paired, wilson
from tqdm import tqdm

from snare_ros.dataset.snare_format import load_records
from snare_ros.models import GroundingModel, load_grounding_model
from snare_ros.referent import SECOND_VANTAGES, ReferentSelector, SelectorConfig
from snare_ros.sim.tabletop import load_tabletop
from snare_ros.sim.world import SimWorld

INITIAL = "initial"


def selectors(model: GroundingModel, head_seed: int) -> dict[str, ReferentSelector]:
    """'one view' (the initial vantage), and per second vantage V: 'V' (initial, then V, the model's fusion),
    'V, scores fused' (the same two views, the head's per-view scores averaged) and 'V alone'."""
    fused = GroundingModel(model.encoder, model.head, model.meta, fusion="scores")
    chosen = {"one view": (model, SelectorConfig(num_views=1))}
    for vantage in SECOND_VANTAGES:
        chosen[vantage] = (model, SelectorConfig(num_views=2, fixed_vantage=vantage))
        chosen[f"{vantage}, scores fused"] = (fused, SelectorConfig(num_views=2, fixed_vantage=vantage))
        chosen[f"{vantage} alone"] = (model, SelectorConfig(num_views=1, initial_vantage=vantage))
    return {name: ReferentSelector(m, config, seed=head_seed) for name, (m, config) in chosen.items()}


def split_accuracy(hits: list[bool], visual: list[bool]) -> dict[str, float]:
    """Accuracy on the visual and the blind records' episodes (SimSNARE's split by what an expression is about)."""
    return {name: float(np.mean([h for h, v in zip(hits, visual, strict=True) if v == want]))
            for name, want in (("visual", True), ("blind", False)) if want in visual}


def summary(right: dict[str, list[bool]], visual: list[bool]) -> dict:
    """Per vantage: two-view and alone accuracy, the either-view ceiling, agreement, and two views vs one; each
    also on visual and blind records."""
    n = len(right["one view"])
    one = right["one view"]
    figures = {"one view": {"accuracy": sum(one) / n, "ci95": list(wilson(sum(one), n)),
                            "by_split": split_accuracy(one, visual)}}
    for vantage in SECOND_VANTAGES:
        two, alone, fused = right[vantage], right[f"{vantage} alone"], right[f"{vantage}, scores fused"]
        either = [a or b for a, b in zip(one, alone, strict=True)]
        figures[vantage] = {
            "two_views": sum(two) / n, "two_views_ci95": list(wilson(sum(two), n)),
            "scores_fused": sum(fused) / n, "alone": sum(alone) / n, "either_view_right": sum(either) / n,
            "single_views_agree": float(np.mean([a == b for a, b in zip(one, alone, strict=True)])),
            "by_split": {name: split_accuracy(hits, visual) for name, hits in
                         (("two_views", two), ("scores_fused", fused), ("alone", alone), ("either", either))},
            "two_views_vs_one": paired(two, one), "scores_fused_vs_one": paired(fused, one),
            "scores_fused_vs_features": paired(fused, two)}
    return figures


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=200, help="number of seeded episodes")
    parser.add_argument("--split", choices=("val", "test"), default="val", help="the records' fold")
    parser.add_argument("--dataset", type=Path, default=Path("data/simsnare"), help="SimSNARE dataset")
    parser.add_argument("--head", choices=("zero-shot", "match", "lagor"), default="lagor")
    parser.add_argument("--checkpoint", default=None, help="grounding checkpoint (default: the shipped one)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    records = [r for r in load_records(args.dataset / f"{args.split}.json") if len(r.objects) == 2]
    rng = random.Random(args.seed)
    drafts = [rng.choice(records) for _ in range(args.episodes)]
    chosen = selectors(load_grounding_model(args.checkpoint, head=args.head), args.seed)
    world = SimWorld()
    robot = SharedViewsRobot(world)
    right: dict[str, list[bool]] = {name: [] for name in chosen}
    visual: list[bool] = []
    start = time.monotonic()
    for record in tqdm(drafts, desc="episodes", unit="episode"):
        load_tabletop(world, record.objects, rng, args.dataset)
        truth = {t["name"]: np.array(t["position"][:2]) for t in world.ground_truth()}
        robot.objects = len(record.objects)
        robot.new_scene()
        visual.append(bool(record.visual))
        for name, selector in chosen.items():
            right[name].append(is_right(selector.answer(record.annotation, robot), truth, record.objects[record.ans]))
    robot.new_scene()
    world.close()
    figures = {"episodes": len(drafts), "split": args.split, "dataset": str(args.dataset), "head": args.head,
               "checkpoint": args.checkpoint, "seed": args.seed, "wall_s": round(time.monotonic() - start),
               "vantages": summary(right, visual)}
    for vantage in SECOND_VANTAGES:
        v = figures["vantages"][vantage]
        pair, fused = v["two_views_vs_one"], v["scores_fused_vs_one"]
        print(f"{vantage:10} two views {v['two_views']:.3f} (vs one {pair['difference']:+.3f} {pair['ci95']}, "
              f"p={pair['p_mcnemar']})  scores fused {v['scores_fused']:.3f} (vs one {fused['difference']:+.3f} "
              f"{fused['ci95']}, p={fused['p_mcnemar']})  alone {v['alone']:.3f}  either "
              f"{v['either_view_right']:.3f}  agree {v['single_views_agree']:.3f}", flush=True)
    one = figures["vantages"]["one view"]
    print(f"one view {one['accuracy']:.3f} (visual {one['by_split'].get('visual', float('nan')):.3f}, blind "
          f"{one['by_split'].get('blind', float('nan')):.3f})", flush=True)
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
