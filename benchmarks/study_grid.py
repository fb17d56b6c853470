"""Gather a grid of studies (data seeds x training seeds) into one table: the spread of each condition.

Each study directory is one (data seed, training seed) cell, named ``PREFIX-D-T`` under ``--root``
(``lilac study --data DATA-D --runs RUNS-D-T --out ROOT/study-D-T``). Prints JSON: per cell and
condition the pooled completion, corrections per episode and share of ticks in correction, each
task's completion, the failures by kind (``lilac.study.results.failure``) and whether H1 held;
then per condition the mean, min and max over cells and the lowest task completion of every data
seed. ``--markdown`` prints the tables docs/results uses instead.

    .venv/bin/python benchmarks/study_grid.py --root out/grid [--markdown]
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
from pathlib import Path


def cells(root: Path, prefix: str) -> list[dict]:
    out = []
    for path in sorted(root.glob(f"{prefix}-*-*")):
        found = re.fullmatch(rf"{re.escape(prefix)}-(\d+)-(\d+)", path.name)
        results = path / "results.json"
        if not found or not results.exists():
            continue
        study = json.loads(results.read_text())
        for condition, pooled in study["pooled"].items():
            tasks = study["conditions"][condition]
            out.append(
                {
                    "data_seed": int(found[1]),
                    "training_seed": int(found[2]),
                    "condition": condition,
                    "complete": pooled["complete"],
                    "grasp": pooled["grasp"],
                    "corrections_per_episode": pooled["corrections_per_episode"],
                    "correction_time_fraction": pooled["correction_time_fraction"],
                    "failures": pooled.get("failures", {}),  # by kind (results.FAILURES)
                    "tasks": {task: row["complete"] for task, row in tasks.items()},
                    "h1": (study.get("h1") or {}).get("holds") if condition == "lilac" else None,
                    "study_seed": study["config"]["seed"],
                    "data_fingerprint": study["config"].get("data_fingerprint"),
                }
            )
    return out


def spread(rows: list[dict]) -> dict:
    summary = {}
    for condition in sorted({r["condition"] for r in rows}):
        mine = [r for r in rows if r["condition"] == condition]
        complete = [r["complete"] for r in mine]
        worst = {}
        for r in mine:
            seed_worst = worst.setdefault(str(r["data_seed"]), {})
            for task, rate in r["tasks"].items():
                seed_worst[task] = min(rate, seed_worst.get(task, 1.0))
        summary[condition] = {
            "cells": len(mine),
            "complete": {"mean": round(statistics.fmean(complete), 4), "min": min(complete), "max": max(complete)},
            "corrections_per_episode": round(statistics.fmean(r["corrections_per_episode"] for r in mine), 3),
            "correction_time_fraction": round(statistics.fmean(r["correction_time_fraction"] for r in mine), 4),
            "task_complete_mean": {
                task: round(statistics.fmean(r["tasks"][task] for r in mine), 4) for task in mine[0]["tasks"]
            },
            "lowest_task_complete_per_data_seed": worst,
        }
    return summary


def markdown(rows: list[dict], summary: dict) -> str:
    tasks = list(rows[0]["tasks"]) if rows else []
    columns = " | ".join(tasks)
    lines = [
        f"| data seed | training seed | condition | complete | {columns} | corrections | in correction | H1 |",
        "|---" * (7 + len(tasks)) + "|",
    ]
    order = sorted(rows, key=lambda r: (r["condition"] != "lilac", r["condition"], r["data_seed"], r["training_seed"]))
    for r in order:
        per_task = " | ".join(f"{r['tasks'][t]:.0%}" for t in tasks)
        h1 = {True: "holds", False: "no", None: "-"}[r["h1"]]
        lines.append(
            f"| {r['data_seed']} | {r['training_seed']} | {r['condition']} | {r['complete']:.0%} | {per_task} | "
            f"{r['corrections_per_episode']:.2f} | {r['correction_time_fraction']:.0%} | {h1} |"
        )
    lines += ["", f"| condition | cells | complete: mean (min-max) | {columns} |", "|---" * (3 + len(tasks)) + "|"]
    for condition, s in summary.items():
        c = s["complete"]
        per_task = " | ".join(f"{s['task_complete_mean'][t]:.0%}" for t in tasks)
        lines.append(f"| {condition} | {s['cells']} | {c['mean']:.1%} ({c['min']:.0%}-{c['max']:.0%}) | {per_task} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--root", type=Path, default=Path("out/grid"), help="directory holding the study cells")
    parser.add_argument("--prefix", default="study", help="cell directories are PREFIX-DATASEED-TRAININGSEED")
    parser.add_argument("--markdown", action="store_true", help="print the tables instead of JSON")
    args = parser.parse_args()
    rows = cells(args.root, args.prefix)
    if not rows:
        raise SystemExit(f"{args.root}: no {args.prefix}-D-T/results.json there")
    summary = spread(rows)
    print(markdown(rows, summary) if args.markdown else json.dumps({"cells": rows, "spread": summary}, indent=2))


if __name__ == "__main__":
    main()
