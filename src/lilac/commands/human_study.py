"""``lilac human-study plan | serve | validate | analyze``: the paper's user study, run with people."""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Literal

import tyro

from lilac.humanstudy.plan import PlanConfig

ANALYSIS = "analysis"


@dataclass
class PlanArgs:
    """Make a counterbalanced plan: condition orders, task subsets and held-out scenes per participant."""

    out: Path = Path("out/human-study")
    """Directory of the study: the plan, its materials to edit, later the logs (must not hold a plan)."""
    data: Path = Path("out/data")
    """The training dataset: its scenes are held out, and every run served must be trained on it."""
    config: Annotated[PlanConfig, tyro.conf.OmitArgPrefixes] = field(default_factory=PlanConfig)
    json: bool = False
    """Print the plan as JSON instead of a table."""


@dataclass
class ServeArgs:
    """Serve the app in study mode: each participant goes through the plan's steps; everything is logged."""

    plan: Path = Path("out/human-study")
    """The study directory `human-study plan` made."""
    run: tuple[Path, ...] = (Path("out/runs/imitation"), Path("out/runs/lila"), Path("out/runs/lilac"))
    """One trained run per condition of the plan (their kinds must be exactly the plan's conditions)."""
    host: str = "127.0.0.1"
    """Interface to bind (127.0.0.1: this machine only)."""
    port: int = 8000
    token: str | None = None
    """Access token of the printed URL (default: a new random one each run). Give the same one when
    restarting, and the page still open reconnects and resumes by itself."""
    width: int = 640
    height: int = 480
    robot: Literal["desk", "franka"] = "desk"
    """The simulated desk (subtasks scored by its predicates) or a real Franka (the experimenter scores them)."""
    robot_ip: str | None = None
    """The Franka's FCI address (--robot franka)."""
    site: Path | None = None
    """The Franka's site file (`lilac robot register` writes it)."""
    realtime: bool = True
    """Enforce real-time scheduling on the Franka; --no-realtime for franky-sim."""
    frame: Literal["view", "robot"] = "view"
    """Frame of directional corrections: the controlling page's camera ("left" is the screen's
    left) or the robot's own."""


@dataclass
class ValidateArgs:
    """Check the study's logs: events in order and replayable, datasets valid, every episode where the log says."""

    dir: Annotated[Path, tyro.conf.Positional]
    """The study directory."""
    json: bool = False
    """Print one JSON object."""


@dataclass
class AnalyzeArgs:
    """Analyse the logs: success and survey per condition, within-subject tests, H1 and H2, the figure, a report."""

    dir: Annotated[Path, tyro.conf.Positional]
    """The study directory."""
    simulated: Path | None = None
    """A simulated study's results.json (`lilac study`), shown side by side."""
    out: Path | None = None
    """Where to write results.json, report.md and figure.png (default: DIR/analysis)."""
    json: bool = False
    """Print results.json instead of the report."""


def run_plan(args: PlanArgs) -> int:
    from dataclasses import asdict

    from lilac.humanstudy.plan import balance, make_plan, markdown, write_plan

    plan = make_plan(args.config, args.data)
    write_plan(plan, args.out)
    if args.json:
        print(json.dumps({**plan.as_dict(), "balance": balance(plan), "config": asdict(plan.config)}))
    else:
        print(markdown(plan) + f"\nwrote {args.out} (edit {args.out}/materials/ before the first participant)")
    return 0


def _check_runs(runs: tuple[Path, ...], plan) -> None:
    """One run per plan condition, each trained on the plan's data (the paper's same-data rule)."""
    from lilac.training.run import read_config

    kinds = {}
    for run in runs:
        if not (run / "config.json").exists():
            raise FileNotFoundError(f"{run}: no trained run (train one with `lilac train`)")
        config = read_config(run)
        kinds[config["model"]["kind"]] = run
        theirs = config["summary"].get("dataset", {}).get("fingerprint")
        if theirs is None:
            warnings.warn(f"{run}: the run does not record its dataset; cannot check it used {plan.data}", stacklevel=2)
        elif theirs != plan.data_fingerprint:
            raise ValueError(f"{run}: trained on other data than the plan's {plan.data}")
    if set(kinds) != set(plan.config.conditions):
        raise ValueError(
            f"the plan's conditions are {', '.join(plan.config.conditions)}; the runs are {', '.join(kinds) or 'none'}"
        )


def run_serve(args: ServeArgs) -> int:
    from lilac.app.serving import bind
    from lilac.commands.app import check_address, open_session, run_app
    from lilac.humanstudy.materials import load_materials
    from lilac.humanstudy.plan import load_plan
    from lilac.humanstudy.runner import StudyMode
    from lilac.humanstudy.videos import render_missing

    check_address(args)
    plan = load_plan(args.plan)
    load_materials(args.plan, plan.config.conditions, plan.config.tasks)  # a broken file fails now, in one line
    _check_runs(args.run, plan)
    sock = bind(args.host, args.port)  # before anything is printed: a port clash fails with no URL
    try:
        render_missing(args.plan, plan, say=lambda line: print(line, flush=True))
        session = open_session(args, args.run)
        mode = StudyMode(args.plan, session)
        run_app(args, sock, session, args.plan, mode=mode, label="lilac human study")
    finally:
        sock.close()
    return 0


def run_validate(args: ValidateArgs) -> int:
    from lilac.humanstudy.validate import validate_study

    report = validate_study(args.dir)
    if args.json:
        print(json.dumps(report))
    else:
        for pid, row in report["participants"].items():
            where = "finished" if row["finished"] else f"at step {row['step']} of {row['steps']}"
            print(f"{pid}: {row['events']} events, {row['dataset_episodes']} dataset episodes, {where}")
        for line in report["warnings"]:
            print(f"warning: {line}")
        for line in report["problems"]:
            print(f"problem: {line}")
        print("ok" if report["ok"] else f"{len(report['problems'])} problems")
    return 0 if report["ok"] else 1


def run_analyze(args: AnalyzeArgs) -> int:
    from lilac.data.recorder import atomic_write_bytes
    from lilac.humanstudy.analysis import analyse
    from lilac.humanstudy.figures import results_figure
    from lilac.humanstudy.materials import load_survey
    from lilac.humanstudy.plan import load_plan
    from lilac.humanstudy.records import read_all
    from lilac.humanstudy.report import markdown

    plan = load_plan(args.dir)
    survey = load_survey(Path(args.dir) / "materials" / "survey.toml")
    logs = read_all(args.dir, plan)
    if not logs:
        raise ValueError(f"{args.dir}: no participant has a log yet (run `lilac human-study serve` first)")
    result = analyse(plan, logs, list(survey.ids), survey.points, simulated=args.simulated)
    out = args.out or Path(args.dir) / ANALYSIS
    atomic_write_bytes(out / "results.json", json.dumps(result, indent=2).encode())
    atomic_write_bytes(out / "report.md", markdown(result).encode())
    results_figure(result, out / "figure.png")
    print(json.dumps(result) if args.json else markdown(result) + f"\nwrote {out}")
    return 0
