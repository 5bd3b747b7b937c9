"""Seed statistics, Welch t-tests with Bonferroni correction, the Table-2-style markdown, a plot, and
test-fold predictions in the SNARE leaderboard's JSON format."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from scipy import stats

from .features import FeatureFold
from .loop import Evaluation
from .phenomena import PHENOMENA

SPLITS = ("all", "visual", "blind")
FOLDS = ("val", "test")

# results: row name -> seed (str) -> {"val": metrics, "test": metrics, "best_epoch": int}
Results = dict[str, dict[str, dict]]


def values(results: Results, row: str, fold: str, metric: str) -> np.ndarray:
    return np.array([r[fold][metric] for r in results[row].values() if metric in r.get(fold, {})])


def summarise(results: Results) -> dict:
    """row -> fold -> metric -> {mean, std, n} (std with ddof=1; 0 for a single seed)."""
    out: dict = {}
    for row, seeds in results.items():
        for fold in FOLDS:
            metrics = sorted({m for r in seeds.values() for m in r.get(fold, {})})
            for metric in metrics:
                v = values(results, row, fold, metric)
                out.setdefault(row, {}).setdefault(fold, {})[metric] = {
                    "mean": float(v.mean()), "std": float(v.std(ddof=1)) if len(v) > 1 else 0.0, "n": len(v)}
    return out


def welch_tests(results: Results, comparisons: list[dict]) -> list[dict]:
    """Two-tailed Welch t-tests of All accuracy, Bonferroni-corrected over the listed comparisons."""
    tests = []
    for c in comparisons:
        a, b = values(results, c["better"], c["fold"], "all"), values(results, c["worse"], c["fold"], "all")
        if len(a) < 2 or len(b) < 2 or (a.std() == 0 and b.std() == 0):
            p = float("nan")
        else:
            p = float(stats.ttest_ind(a, b, equal_var=False).pvalue)
        corrected = min(1.0, p * len(comparisons)) if not math.isnan(p) else float("nan")
        tests.append({**c, "difference": float(a.mean() - b.mean()) if len(a) and len(b) else float("nan"),
                      "p": p, "p_bonferroni": corrected,
                      "significant": bool(corrected < 0.05) if not math.isnan(corrected) else False})
    return tests


def cell(summary: dict, row: str, fold: str, metric: str) -> str:
    s = summary.get(row, {}).get(fold, {}).get(metric)
    return "–" if s is None else f"{s['mean']:.1f} ± {s['std']:.1f}"


def markdown_table(rows: list[dict], summary: dict, tests: list[dict], title: str) -> str:
    header = ["model", "views", *(f"{f} {s}" for f in FOLDS for s in SPLITS)]
    lines = [f"## {title}", "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for row in rows:
        cells = [cell(summary, row["name"], f, s) for f in FOLDS for s in SPLITS]
        lines.append(f"| {row['name']} | {row['views']} | " + " | ".join(cells) + " |")
    seeds = max((v["n"] for r in summary.values() for f in r.values() for v in f.values()), default=0)
    lines += ["", f"Mean ± standard deviation over {seeds} seeds, accuracy %, pooled over the 8 start views.", ""]
    view_rows = [r["name"] for r in rows if "view_exact" in summary.get(r["name"], {}).get("val", {})]
    for name in view_rows:
        lines.append(f"View estimation of {name}: exact {cell(summary, name, 'val', 'view_exact')} (val), "
                     f"{cell(summary, name, 'test', 'view_exact')} (test); within one 45° step "
                     f"{cell(summary, name, 'val', 'view_within_one')} (val), "
                     f"{cell(summary, name, 'test', 'view_within_one')} (test).")
    lines += phenomenon_table(rows, summary)
    lines += ["", f"Welch two-tailed t-tests on All accuracy, Bonferroni over {len(tests)} tests:", "",
              "| comparison | fold | difference | p | p corrected | significant (< 0.05) |",
              "|---|---|---|---|---|---|"]
    for t in tests:
        lines.append(f"| {t['better']} > {t['worse']} | {t['fold']} | {t['difference']:+.2f} | {t['p']:.2g} | "
                     f"{t['p_bonferroni']:.2g} | {'yes' if t['significant'] else 'no'} |")
    return "\n".join(lines) + "\n"


def phenomenon_table(rows: list[dict], summary: dict) -> list[str]:
    """Test-fold accuracy by what the expression does with language (phenomena.PHENOMENA), every row."""
    labelled = [f for f in ("test", "val") if any(p in summary.get(r["name"], {}).get(f, {})
                                                  for r in rows for p in PHENOMENA)]
    if not labelled:
        return []
    fold = labelled[0]
    names = [p for p in PHENOMENA if any(p in summary.get(r["name"], {}).get(fold, {}) for r in rows)]
    counts = next(summary[r["name"]][fold] for r in rows if names[0] in summary.get(r["name"], {}).get(fold, {}))
    header = [f"{p} ({int(counts[f'{p} n']['mean']) if f'{p} n' in counts else 0})" for p in names]
    lines = ["", f"Accuracy % by phenomenon, {fold} fold (records with it in brackets; a record may show several):",
             "", "| model | views | " + " | ".join(header) + " |", "|" + "---|" * (len(names) + 2)]
    for row in rows:
        lines.append(f"| {row['name']} | {row['views']} | "
                     + " | ".join(cell(summary, row["name"], fold, p) for p in names) + " |")
    return lines


def plot(rows: list[dict], summary: dict, path: str | Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [r["name"] for r in rows]
    x = np.arange(len(names))
    fig, ax = plt.subplots(figsize=(max(6, 1.1 * len(names)), 4))
    for i, fold in enumerate(FOLDS):
        means = [summary.get(n, {}).get(fold, {}).get("all", {}).get("mean", np.nan) for n in names]
        errs = [summary.get(n, {}).get(fold, {}).get("all", {}).get("std", 0.0) for n in names]
        ax.bar(x + (i - 0.5) * 0.4, means, 0.4, yerr=errs, capsize=3, label=fold)
    ax.set_xticks(x, names, rotation=30, ha="right")
    ax.set_ylabel("accuracy % (All)")
    finite = [summary[n][f]["all"]["mean"] for n in names for f in FOLDS if "all" in summary.get(n, {}).get(f, {})]
    if finite:
        ax.set_ylim(max(0.0, min(finite) - 10), min(100.0, max(finite) + 5))
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def leaderboard_predictions(fold: FeatureFold, evaluation: Evaluation, views_used: int) -> dict:
    """The authors' test-results JSON: start view -> [{annotation, objects, pred_ans, num_steps}]."""
    predictions = evaluation.probabilities.argmax(-1)
    return {str(view): [{"annotation": r.annotation, "objects": list(r.objects), "pred_ans": int(predictions[view, i]),
                         "num_steps": views_used} for i, r in enumerate(fold.records)]
            for view in range(len(predictions))}


def write_json(path: str | Path, obj: dict) -> None:
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(json.dumps(obj, indent=1, sort_keys=True))
