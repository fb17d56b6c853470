"""``lilac study``: the simulated user study (Imitation vs LILA vs LILAC, plus ablations), and its checks."""

from __future__ import annotations

import contextlib
import json
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Literal

import tyro

from lilac.study.config import StudyConfig
from lilac.study.operator import PresetName
from lilac.training.improve import ImproveConfig

# A flag given without a value takes this one: `--ray` alone starts a local Ray cluster.
FLAG_DEFAULTS = {"--ray": "local"}


@dataclass
class StudyArgs:
    """Run the simulated user study on held-out scenes and write results, a table and figures."""

    data: Path = Path("out/data")
    """Training dataset (all conditions are trained on it)."""
    out: Path = Path("out/study")
    """Output directory."""
    runs: Path | None = None
    """Directory holding imitation/, lila/ and lilac/ runs; without it the study trains them into OUT/runs."""
    config: Annotated[StudyConfig, tyro.conf.OmitArgPrefixes] = field(default_factory=StudyConfig)
    rounds: int = 0
    """Rounds of LILAC learning from its use (`lilac improve` after each; fresh scenes every round); at the
    end every round's model runs on the same fresh scenes, with the operator and without corrections."""
    rounds_control: bool = False
    """--rounds: also retrain each round's control (as many new expert demonstration frames as its use added)
    and measure it beside the round's model."""
    improve: ImproveConfig = field(default_factory=ImproveConfig)
    """--rounds: the rules of `lilac improve` between rounds (its epochs default to --train-epochs)."""
    ray: str | None = None
    """Run the episodes on Ray: `--ray` alone starts a local cluster, `--ray ADDRESS` joins one (needs lilac[ray])."""
    json: bool = False
    """Print results.json instead of the markdown table."""


def run_study(args: StudyArgs) -> int:
    from lilac.study.results import markdown
    from lilac.study.study import run_study as study

    if args.rounds:
        from lilac.study.rounds import markdown as rounds_markdown
        from lilac.study.rounds import run_rounds

        rounds = (args.config, args.rounds, args.runs, args.ray, not args.json, args.improve, args.rounds_control)
        result = run_rounds(args.data, args.out, *rounds)
        print(json.dumps(result) if args.json else markdown(result) + "\n" + rounds_markdown(result))
        return 0
    result = study(args.data, args.out, args.config, runs=args.runs, ray_address=args.ray, progress=not args.json)
    print(json.dumps(result) if args.json else markdown(result) + f"\nwrote {args.out}")
    return 0


@dataclass
class CompareArgs:
    """Compare two studies of the same scenes episode by episode (paired tests per condition)."""

    before: Annotated[Path, tyro.conf.Positional]
    """Study directory before the change."""
    after: Annotated[Path, tyro.conf.Positional]
    """Study directory after it (same --seed and --episodes)."""
    conditions: list[str] = field(default_factory=list)
    """Conditions to compare (default: every one both studies ran)."""
    json: bool = False
    """Print the comparison as JSON instead of the markdown tables."""


def run_compare(args: CompareArgs) -> int:
    from lilac.study.compare import compare, markdown

    result = compare(args.before, args.after, args.conditions or None)
    print(json.dumps(result) if args.json else markdown(result))
    return 0


@dataclass
class CombineArgs:
    """Combine studies that ran different conditions on the same scenes into one (tables, paired tests, H1)."""

    studies: Annotated[list[Path], tyro.conf.Positional]
    """Study directories (same data, seed, episodes, tasks, time limit and operator preset)."""
    out: Path = Path("out/study")
    """Where to write the combined episodes.jsonl, results.json and results.md."""


def run_combine(args: CombineArgs) -> int:
    from lilac.study.compare import combine
    from lilac.study.results import markdown

    print(markdown(combine(args.studies, args.out)) + f"\nwrote {args.out}")
    return 0


@dataclass
class TraceArgs:
    """Trace one episode of a study tick by tick: the operator's phase, fit, stick and words, the hand
    and the task's object, the subtasks (JSON lines, then the episode's record)."""

    task: str
    """The task of the episode."""
    scene_seed: int
    """The scene, as a study's episodes.jsonl names it (``scene_seed``)."""
    runs: Path = Path("out/study/runs")
    """Directory holding imitation/, lila/ and lilac/ runs (a study's --runs)."""
    condition: Literal["imitation", "lila", "lilac"] = "lilac"
    """Which main condition to run."""
    preset: PresetName = "default"
    """Operator preset (the study's)."""
    max_seconds: float = 60.0
    """Time limit, robot time (the study's)."""
    out: Path | None = None
    """Write the trace to this file instead of stdout."""


def run_trace(args: TraceArgs) -> int:
    from lilac.study.config import StudyConfig, conditions
    from lilac.study.workers import Job, WorkerSpec, run_job

    # An unknown task or preset is a one-line error here, before anything loads.
    chosen = conditions(StudyConfig(tasks=(args.task,), conditions=(args.condition,), preset=args.preset))[0]
    run = args.runs / chosen.model
    if not run.is_dir():
        raise FileNotFoundError(f"{run}: no {chosen.model} run here (--runs holds imitation/, lila/ and lilac/)")
    spec = WorkerSpec(runs=((chosen.model, str(run)),), preset=args.preset, max_seconds=args.max_seconds)
    with contextlib.ExitStack() as stack:
        out = stack.enter_context(args.out.open("w")) if args.out else sys.stdout

        def write(row: dict) -> None:
            out.write(json.dumps(row) + "\n")

        write({"episode": run_job(spec, Job(chosen, args.task, 0, args.scene_seed), trace=write)})
    return 0


@dataclass
class StancesArgs:
    """Check that a direction word moves the hand the way the operator means wherever it stands: per
    stance around the desk, the cosine between the hand's motion and the direction meant."""

    run: Path = Path("out/runs/lilac")
    """A LILAC run (the one model that takes directional corrections)."""
    stances: tuple[float, ...] = (0.0, 90.0, 180.0)
    """Where the operator stands, degrees (the ``view_yaw`` convention: 0 behind the robot, 180 across the desk)."""
    seeds: tuple[int, ...] = (0, 1, 2)
    """Scenes, each one reset for every direction word."""
    task: str = "open-drawer"
    """The task whose instruction is said first."""
    ticks: int = 5
    """Ticks of stick towards the direction meant, per word."""
    json: bool = False
    """Print the cosines as JSON instead of a table."""


def run_stances(args: StancesArgs) -> int:
    import math

    from lilac.language.encoder import CachedEncoder, SentenceEncoder
    from lilac.runtime.policy import Policy
    from lilac.study.stances import stance_cosines
    from lilac.world.sim import DeskSim
    from lilac.world.tasks import TASKS

    if args.task not in TASKS:
        raise ValueError(f"unknown task {args.task!r}; expected one of {', '.join(TASKS)}")
    if not args.stances or not args.seeds or not all(math.isfinite(s) for s in args.stances):
        raise ValueError("--stances must be finite degrees and --seeds at least one scene")
    if not 1 <= args.ticks <= 100:
        raise ValueError("--ticks must be 1 to 100")
    if not (args.run / "config.json").exists():
        raise FileNotFoundError(f"{args.run}: no trained run (train one with `lilac train`)")
    policy = Policy.load(args.run, encoder=CachedEncoder(SentenceEncoder()))
    if not policy.takes_corrections:
        raise ValueError(f"{args.run}: a {policy.kind} run takes no directional corrections; give a LILAC run")
    report = stance_cosines(policy, DeskSim(), args.stances, args.seeds, args.task, args.ticks)
    if args.json:
        print(json.dumps(report))
        return 0
    print("| operator stands at (degrees) | median cosine | lowest | not understood |\n|---|---|---|---|")
    for stance, row in report.items():
        print(f"| {stance} | {row['median']:.4f} | {row['min']:.4f} | {row['not_understood']} |")
    return 0
