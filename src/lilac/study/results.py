"""From episode records to the study's results: rates with intervals, paired tests, H1, a table."""

from __future__ import annotations

import numpy as np

from lilac.study import stats
from lilac.world.tasks import SUBTASKS

POOLED = "all"  # the pooled row of every table: all tasks together
FAILURES = ("off the desk", "frozen", "stalled", "other")
OFF_DESK = -0.05  # metres: the task's object ended this far below the table top (z = 0), on the floor
STILL_TICKS = 100  # 10 s at 10 Hz: how long a failed episode must sit still to count as frozen or stalled
STILL_RADIUS = 0.02  # metres: "still" is the hand within this of where the episode ended


def failure(record: dict) -> str | None:
    """Why a failed episode failed, as a person watching would put it (None: it completed).

    off the desk: the task's object ended on the floor, where nothing the hand does can recover it
    (what the hand did after is not the cause); frozen: the stick sat at exactly zero for
    ``STILL_TICKS`` in a row while the operator wanted the hand to move (the space could not take
    what it wanted through the deadband); stalled: the hand spent its last ``STILL_TICKS`` within
    ``STILL_RADIUS`` of one place, the stick moving or not; other: it kept moving and ran out of
    time, or lost the object on the desk.
    """
    if record["subtasks"]["complete"]:
        return None
    end = record.get("object_end")
    if end is not None and end[2] < OFF_DESK:
        return "off the desk"
    if record.get("frozen_ticks", 0) >= STILL_TICKS:
        return "frozen"
    path = np.asarray(record["ee_path"][-STILL_TICKS:], float)
    if len(path) >= STILL_TICKS and np.linalg.norm(path - path[-1], axis=1).max() < STILL_RADIUS:
        return "stalled"
    return "other"


def _mean(values: list[float]) -> float | None:
    return round(float(np.mean(values)), 4) if values else None


def summary(records: list[dict], max_seconds: float) -> dict:
    n = len(records)
    out: dict = {}
    for subtask in SUBTASKS:
        hits = sum(r["subtasks"][subtask] for r in records)
        out[subtask] = round(hits / n, 4) if n else 0.0
        out.setdefault("ci95", {})[subtask] = [round(v, 4) for v in stats.wilson(hits, n)]
    out["episodes"] = n
    done = [r["seconds_to_complete"] for r in records if r["seconds_to_complete"] is not None]
    out["seconds_to_complete"] = round(float(np.median(done)), 2) if done else None
    out["corrections_per_episode"] = round(float(np.mean([r["corrections"] for r in records])), 3) if n else 0.0
    out["misunderstood_per_episode"] = round(float(np.mean([r["misunderstood"] for r in records])), 3) if n else 0.0
    out["misheard_per_episode"] = round(float(np.mean([r.get("misheard", 0) for r in records])), 3) if n else 0.0
    ticks = sum(r["steps"] for r in records)
    out["correction_time_fraction"] = round(sum(r["correction_ticks"] for r in records) / max(ticks, 1), 4)
    # Pooled, a few long failed episodes stuck in a correction outweigh many short ones: per episode too.
    per_episode = [r["correction_ticks"] / max(r["steps"], 1) for r in records]
    out["correction_time_per_episode"] = {
        "median": round(float(np.median(per_episode)), 4) if n else 0.0,
        "mean": round(float(np.mean(per_episode)), 4) if n else 0.0,
        "completed_mean": _mean([f for f, r in zip(per_episode, records, strict=True) if r["subtasks"]["complete"]]),
        "failed_mean": _mean([f for f, r in zip(per_episode, records, strict=True) if not r["subtasks"]["complete"]]),
    }
    out["safety_clips_per_episode"] = round(float(np.mean([r["safety_clips"] for r in records])), 2) if n else 0.0
    kinds = sorted({k for r in records for k in r["safety_by_kind"]})
    out["safety_clips_by_kind"] = {k: round(sum(r["safety_by_kind"].get(k, 0) for r in records) / n, 2) for k in kinds}
    kinds = [failure(r) for r in records]
    out["failures"] = {kind: kinds.count(kind) for kind in FAILURES}
    out["time_limit_seconds"] = max_seconds
    return out


def paired(records: list[dict], a: str, b: str) -> tuple[list[dict], list[dict]]:
    by_key = {(r["condition"], r["task"], r["scene_seed"]): r for r in records}
    keys = sorted({(t, s) for c, t, s in by_key if c == a} & {(t, s) for c, t, s in by_key if c == b})
    return [by_key[(a, *k)] for k in keys], [by_key[(b, *k)] for k in keys]


def comparisons(names: list[str]) -> list[tuple[str, str]]:
    """(baseline, variant) pairs: each baseline against LILAC, LILAC and LILA against each of their variants."""
    pairs = [(base, "lilac") for base in ("imitation", "lila") if base in names and "lilac" in names]
    for model in ("lilac", "lila"):
        pairs += [(model, other) for other in names if other.startswith(f"{model}-") and model in names]
    return pairs


def tests(records: list[dict], names: list[str], max_seconds: float) -> list[dict]:
    """Paired tests, pooled over tasks: every subtask (McNemar) and the time to completion (Wilcoxon)."""
    out = []
    for a, b in comparisons(names):
        left, right = paired(records, a, b)
        for subtask in SUBTASKS:
            result = stats.mcnemar([r["subtasks"][subtask] for r in left], [r["subtasks"][subtask] for r in right])
            out.append({"a": a, "b": b, "measure": subtask, **result})

        def seconds(r: dict) -> float:
            return r["seconds_to_complete"] if r["seconds_to_complete"] is not None else max_seconds

        result = stats.signed_rank([seconds(r) for r in left], [seconds(r) for r in right])
        out.append({"a": a, "b": b, "measure": "seconds_to_complete", **result})
    for test, adjusted in zip(out, stats.holm([t["p"] for t in out]), strict=True):
        test["p_holm"] = adjusted
    return out


def h1(results: dict, test_rows: list[dict]) -> dict:
    """The paper's H1: LILAC higher than Imitation and LILA on grasp, transfer and completion (Holm p < 0.05)."""
    pooled = results["pooled"]
    needed = [(base, m) for base in ("imitation", "lila") for m in ("grasp", "transfer", "complete")]
    if not all(c in pooled for c in ("imitation", "lila", "lilac")):
        return {"holds": None, "reason": "H1 needs all three main conditions"}
    detail = {}
    for base, measure in needed:
        row = next(t for t in test_rows if t["a"] == base and t["b"] == "lilac" and t["measure"] == measure)
        higher = pooled["lilac"][measure] > pooled[base][measure]
        detail[f"lilac>{base}:{measure}"] = {"higher": higher, "p_holm": row["p_holm"]}
    holds = all(d["higher"] and d["p_holm"] < 0.05 for d in detail.values())
    return {"holds": holds, "criterion": "higher rate and Holm-adjusted p < 0.05 on every one", "detail": detail}


def results(records: list[dict], names: list[str], tasks: list[str], config: dict) -> dict:
    per: dict = {name: {} for name in names}
    pooled: dict = {}
    for name in names:
        mine = [r for r in records if r["condition"] == name]
        for task in tasks:
            per[name][task] = summary([r for r in mine if r["task"] == task], config["max_seconds"])
        pooled[name] = summary(mine, config["max_seconds"])
    out = {"conditions": per, "pooled": pooled}
    out["tests"] = tests(records, names, config["max_seconds"])
    out["h1"] = h1(out, out["tests"])
    out["config"] = config
    return out


def markdown(result: dict) -> str:
    """The results table (success rates per task and condition), then the paired tests."""
    header = " | n | s to complete | corrections | in correction | per episode (median) | failed: " + " / ".join(
        FAILURES
    )
    lines = ["| task | condition | " + " | ".join(SUBTASKS) + header + " |"]
    lines.append("|" + "---|" * (len(SUBTASKS) + 8))
    tasks = [*next(iter(result["conditions"].values())), POOLED]
    for task in tasks:
        for name, per_task in result["conditions"].items():
            row = result["pooled"][name] if task == POOLED else per_task[task]
            rates = " | ".join(f"{100 * row[s]:.0f}%" for s in SUBTASKS)
            seconds = "-" if row["seconds_to_complete"] is None else f"{row['seconds_to_complete']:.1f}"
            lines.append(
                f"| {task} | {name} | {rates} | {row['episodes']} | {seconds} | "
                f"{row['corrections_per_episode']:.1f} | {100 * row['correction_time_fraction']:.0f}% | "
                f"{100 * row['correction_time_per_episode']['median']:.0f}% | "
                + " / ".join(str(row["failures"][kind]) for kind in FAILURES)
                + " |"
            )
    lines += ["", "| a | b | measure | a only | b only | p | p (Holm) |", "|---|---|---|---|---|---|---|"]
    for t in result["tests"]:
        a_only, b_only = t.get("a_only", "-"), t.get("b_only", "-")
        lines.append(
            f"| {t['a']} | {t['b']} | {t['measure']} | {a_only} | {b_only} | {t['p']:.3g} | {t['p_holm']:.3g} |"
        )
    verdict = result["h1"]
    holds = {True: "holds", False: "does not hold", None: f"not tested ({verdict.get('reason')})"}[verdict["holds"]]
    lines += ["", f"H1 (LILAC > Imitation and LILA on grasp, transfer, complete): {holds}"]
    return "\n".join(lines) + "\n"
