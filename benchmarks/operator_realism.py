"""What each habit of the realistic operator costs LILAC: each of its settings alone, on a study's scenes.

The ``realistic`` preset differs from the default operator in a few settings (judging the fit from
the page's arrows, a noisy choice of correction, compound corrections). This runs LILAC with the
default operator changed in one of them at a time, and in none and all of them (the study's
``lilac`` and ``lilac-realistic``, run again as a check), on the scenes and run of an existing
study (``lilac study --ablations presets``). Prints JSON: per variant and task the completion and
corrections per episode, and pooled.

    .venv/bin/python benchmarks/operator_realism.py --study out/study [--tasks insert-book water-plant]
"""

from __future__ import annotations

import json
import sys
from dataclasses import fields, replace
from pathlib import Path

from lilac.study.operator import PRESETS, OperatorConfig

sys.path.insert(0, str(Path(__file__).resolve().parent))
from study_replay import lilac_episode, run_jobs, study_arguments  # noqa: E402


def variants() -> dict[str, OperatorConfig]:
    """The default, each setting of the realistic preset alone, and the realistic preset."""
    default, realistic = PRESETS["default"], PRESETS["realistic"]
    changed = [f.name for f in fields(OperatorConfig) if getattr(realistic, f.name) != getattr(default, f.name)]
    alone = {name: replace(default, **{name: getattr(realistic, name)}) for name in changed}
    return {"default": default, **alone, "realistic": realistic}


def episode(args: tuple[str, str, float, str, int]) -> dict:
    run, name, max_seconds, task, seed = args
    record = lilac_episode(run, max_seconds, task, seed, variants()[name], name=f"lilac-{name}")
    return {"variant": name, "task": task, "complete": record.subtasks["complete"], "corrections": record.corrections}


def summary(rows: list[dict]) -> dict:
    return {
        "complete": round(sum(r["complete"] for r in rows) / len(rows), 3),
        "corrections_per_episode": round(sum(r["corrections"] for r in rows) / len(rows), 2),
        "episodes": len(rows),
    }


def main() -> None:
    args, config, tasks = study_arguments(__doc__)
    seeds, run = config["scene_seeds"], config["runs"]["lilac"]
    jobs = [(run, name, config["max_seconds"], t, s) for name in variants() for t in tasks for s in seeds[t]]
    rows = run_jobs(episode, jobs, args.workers)
    report = {
        name: {
            "pooled": summary([r for r in rows if r["variant"] == name]),
            **{t: summary([r for r in rows if r["variant"] == name and r["task"] == t]) for t in tasks},
        }
        for name in variants()
    }
    print(json.dumps({"study": str(args.study), "run": run, "variants": report}, indent=2))


if __name__ == "__main__":
    main()
