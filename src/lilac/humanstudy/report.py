"""The human study's results as markdown (``analysis/report.md``)."""

from __future__ import annotations

from lilac.world.tasks import SUBTASKS


def _pct(value: float | None) -> str:
    return "-" if value is None else f"{100 * value:.0f}%"


def _ci(ci: list[float] | None) -> str:
    return "" if not ci else f" [{100 * ci[0]:.0f}, {100 * ci[1]:.0f}]"


def _num(value, digits: int = 2) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def _p(row: dict) -> str:
    return f"{row['p']:.3g} | {row['p_holm']:.3g}"


def markdown(result: dict) -> str:
    conditions = result["config"]["conditions"]
    who = result["participants"]
    episodes = result["episodes"]
    lines = [
        "# Human study results",
        "",
        f"{who['with_logs']} of {who['planned']} participants have logs ({who['finished']} finished); "
        f"{result['trials']} scored trials; {episodes['practice']} practice episodes; "
        f"{episodes['redone']} redone, {episodes['interrupted']} interrupted and {episodes['aborted']} aborted.",
        "",
        "## Success per subtask (95% Wilson intervals over trials)",
        "",
        "| condition | trials | " + " | ".join(SUBTASKS) + " |",
        "|---|---|" + "---|" * len(SUBTASKS),
    ]
    for c in conditions:
        row = result["success"][c]
        cells = " | ".join(_pct(row[s]) + _ci(row["ci95"][s]) for s in SUBTASKS)
        lines.append(f"| {c} | {row['trials']} | {cells} |")
    lines += ["", "Per task:", "", "| task | condition | trials | " + " | ".join(SUBTASKS) + " |"]
    lines.append("|---|---|---|" + "---|" * len(SUBTASKS))
    for task, per in result["success_by_task"].items():
        for c in conditions:
            if per[c]["trials"]:
                lines.append(
                    f"| {task} | {c} | {per[c]['trials']} | " + " | ".join(_pct(per[c][s]) for s in SUBTASKS) + " |"
                )
    lines += ["", "By the method's position in the session (all conditions):", ""]
    lines += ["| position | trials | " + " | ".join(SUBTASKS) + " |", "|---|---|" + "---|" * len(SUBTASKS)]
    for position, row in result["success_by_position"].items():
        lines.append(f"| {position} | {row['trials']} | " + " | ".join(_pct(row[s]) for s in SUBTASKS) + " |")

    tests = result["tests"]
    lines += ["", "## Tests on success", "", "Cochran's Q over the blocks every condition completed:", ""]
    lines += ["| subtask | blocks | Q | p | p (Holm) |", "|---|---|---|---|---|"]
    lines += [f"| {t['measure']} | {t['n']} | {t['q']:.2f} | {_p(t)} |" for t in tests["success_omnibus"]]
    lines += ["", "Exact McNemar, pairwise (H1's family):", ""]
    lines += ["| a | b | subtask | pairs | a only | b only | p | p (Holm) |", "|---|---|---|---|---|---|---|---|"]
    lines += [
        f"| {t['a']} | {t['b']} | {t['measure']} | {t['n']} | {t['a_only']} | {t['b_only']} | {_p(t)} |"
        for t in tests["success_pairwise"]
    ]

    lines += [
        "",
        "## Process",
        "",
        "| condition | corrections / trial | misunderstood / trial | s in correction / trial "
        "| share of time in correction | completed | median s to complete | aborted |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for c in conditions:
        row = result["process"][c]
        share = _pct(row["correction_time_fraction"])
        lines.append(
            f"| {c} | {_num(row['corrections_per_trial'])} | {_num(row['misunderstood_per_trial'])} | "
            f"{_num(row['correction_seconds_per_trial'], 1)} | {share} | {row['completed']} | "
            f"{_num(row['seconds_to_complete_median'], 1)} | {row['aborted']} |"
        )

    lines += ["", "## Survey (7-point Likert unless the materials say otherwise; mean [95% t interval])", ""]
    lines += ["| item | " + " | ".join(conditions) + " |", "|---|" + "---|" * len(conditions)]
    for item, per in result["likert"].items():
        cells = []
        for c in conditions:
            s = per[c]
            ci = f" [{s['ci95'][0]:.1f}, {s['ci95'][1]:.1f}]" if s["ci95"] else ""
            cells.append("-" if s["mean"] is None else f"{s['mean']:.2f}{ci} (n={s['n']})")
        lines.append(f"| {item} | " + " | ".join(cells) + " |")
    if tests["likert_omnibus"]:
        lines += ["", "Friedman over the participants who rated every condition:", ""]
        lines += ["| item | participants | chi2 | p | p (Holm) |", "|---|---|---|---|---|"]
        lines += [f"| {t['measure']} | {t['n']} | {t['chi2']:.2f} | {_p(t)} |" for t in tests["likert_omnibus"]]
    lines += ["", "Wilcoxon signed-rank, pairwise (H2's family; difference is b - a):", ""]
    lines += ["| a | b | item | participants | median difference | p | p (Holm) |", "|---|---|---|---|---|---|---|"]
    lines += [
        f"| {t['a']} | {t['b']} | {t['measure']} | {t['n']} | {t['median_difference']:+.1f} | {_p(t)} |"
        for t in tests["likert_pairwise"]
    ]

    lines += ["", "## Hypotheses", ""]
    for name, text in (
        ("h1", "H1 (LILAC > Imitation and LILA on grasp, transfer, complete)"),
        ("h2", "H2 (LILAC preferred over both baselines on most survey items)"),
    ):
        verdict = result[name]
        holds = verdict["holds"]
        why = verdict.get("reason") or verdict.get("criterion")
        lines.append(f"- {text}: **{'undecided' if holds is None else holds}** ({why})")
        if name == "h2" and verdict.get("preferred_over"):
            for base, found in verdict["preferred_over"].items():
                lines.append(
                    f"  - over {base}: {len(found)} of {verdict['items']} items ({', '.join(found) or 'none'})"
                )

    sim = result.get("simulated")
    if sim:
        lines += ["", "## Side by side with the simulated study", ""]
        lines += [
            f"`{sim['path']}`; its H1: {sim['simulated_h1']}; it ran {sim['shared_scenes']} of the scenes "
            "people's trials used (last column: people vs operator on those scenes alone).",
            "",
        ]
        lines += ["| condition | subtask | people | simulated operator | same scenes |", "|---|---|---|---|---|"]
        for row in sim["rows"]:
            same = "-"
            if row.get("simulated_same_scenes") is not None:
                people, operator = row["same_scenes_trials"]
                same = f"{_pct(row['people_same_scenes'])} (n={people}) vs "
                same += f"{_pct(row['simulated_same_scenes'])} (n={operator})"
            lines.append(
                f"| {row['condition']} | {row['subtask']} | {_pct(row['people'])}{_ci(row['people_ci95'])} | "
                f"{_pct(row['simulated'])}{_ci(row['simulated_ci95'])} | {same} |"
            )
    if result["warnings"]:
        lines += ["", "## Warnings", ""] + [f"- {w}" for w in result["warnings"]]
    return "\n".join(lines) + "\n"
