"""``lilac human-study plan | serve | pilot | validate | analyze | export``: the paper's user study, run with people.

Every command names the study by ``--study DIR`` (default ``out/human-study``); the earlier
spellings stay as aliases (``plan --out``, ``serve --plan``, ``validate DIR``, ``analyze DIR``).
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Literal

import tyro

from lilac.humanstudy.plan import PlanConfig

ANALYSIS = "analysis"
EXPORT = "export"
PILOT = "pilot"
DEFAULT_STUDY = Path("out/human-study")
DEFAULT_RUNS = (Path("out/runs/imitation"), Path("out/runs/lila"), Path("out/runs/lilac"))


# ``--study``, with the spellings it replaces as aliases
StudyOrOut = Annotated[Path, tyro.conf.arg(aliases=("--out",))]
StudyOrPlan = Annotated[Path, tyro.conf.arg(aliases=("--plan",))]


@dataclass
class PlanArgs:
    """Make a counterbalanced plan: condition and task orders, practice tasks, held-out scenes per participant."""

    study: StudyOrOut = DEFAULT_STUDY
    """Directory of the study: the plan, its materials to edit, later the logs (must not hold a plan)."""
    data: Path = Path("out/data")
    """The training dataset: its scenes are held out, and every run served must be trained on it."""
    config: Annotated[PlanConfig, tyro.conf.OmitArgPrefixes] = field(default_factory=PlanConfig)
    json: bool = False
    """Print the plan as JSON instead of a table."""


@dataclass
class ServeArgs:
    """Serve the study: the participant's page and the experimenter's own screen; everything is logged."""

    study: StudyOrPlan = DEFAULT_STUDY
    """The study directory `human-study plan` made."""
    run: tuple[Path, ...] = DEFAULT_RUNS
    """One trained run per condition of the plan: a run is named by its kind, a second run of a kind
    by the kind and its folder (d3/lilac after runs/lilac: lilac-d3); the names must be exactly the
    plan's conditions."""
    host: str = "127.0.0.1"
    """Interface to bind (127.0.0.1: this machine only)."""
    port: int = 8000
    token: str | None = None
    """Access token of the participant's URL (default: a new random one each run). Give the same one
    when restarting, and the page still open reconnects and resumes by itself."""
    experimenter_token: str | None = None
    """Access token of the experimenter's URL (default: a new random one each run)."""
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
class PilotArgs:
    """Rehearse the study: scripted participants through the real server and both screens' messages."""

    study: Path = DEFAULT_STUDY
    """The study to rehearse (its plan's config, materials and videos); its own data is not touched."""
    run: tuple[Path, ...] = DEFAULT_RUNS
    """One trained run per condition of the plan, as for serve."""
    participants: int = 6
    """Scripted participants (a plan of their own, with the study's config)."""
    out: Path | None = None
    """The pilot's own study directory (default: STUDY/pilot; must not hold a pilot yet)."""
    seconds: float | None = None
    """Time limit of every pilot episode, seconds (default: the study's own limits)."""
    speed: float = 1.0
    """Run the control loop this many times faster than the robot's 10 Hz (the episodes' seconds are
    robot time); 1 is real time, as with people."""
    seed: int = 0
    """Seed of the scripted participants' answers."""


@dataclass
class ValidateArgs:
    """Check the study's logs: events in order and replayable, datasets valid, every episode where the log says."""

    study: Path = DEFAULT_STUDY
    """The study directory."""
    json: bool = False
    """Print one JSON object."""


@dataclass
class AnalyzeArgs:
    """Analyse the logs: success and survey per condition, within-subject tests, H1 and H2, the figure, a report."""

    study: Path = DEFAULT_STUDY
    """The study directory."""
    simulated: Path | None = None
    """A simulated study's results.json (`lilac study`), shown side by side."""
    out: Path | None = None
    """Where to write results.json, report.md and figure.png (default: STUDY/analysis)."""
    json: bool = False
    """Print results.json instead of the report."""


@dataclass
class ExportArgs:
    """Export the data as tidy CSV for R and SPSS: trials, survey, participants, comments, notes, a codebook."""

    study: Path = DEFAULT_STUDY
    """The study directory."""
    out: Path | None = None
    """Where to write the files (default: STUDY/export)."""


def run_plan(args: PlanArgs) -> int:
    from dataclasses import asdict

    from lilac.humanstudy.plan import balance, make_plan, markdown, write_plan

    plan = make_plan(args.config, args.data)
    write_plan(plan, args.study)
    if args.json:
        print(json.dumps({**plan.as_dict(), "balance": balance(plan), "config": asdict(plan.config)}))
    else:
        print(markdown(plan) + f"\nwrote {args.study} (edit {args.study}/materials/ before the first participant)")
    return 0


def _check_runs(runs: tuple[Path, ...], plan) -> None:
    """One run per plan condition, named as `serve` names them, each trained on the plan's data (the
    paper's same-data rule)."""
    from lilac.runtime.conditions import condition_name
    from lilac.training.run import read_config

    names: dict[str, Path] = {}
    for run in runs:
        if not (run / "config.json").exists():
            raise FileNotFoundError(f"{run}: no trained run (train one with `lilac train`)")
        config = read_config(run)
        names[condition_name(config["model"]["kind"], run, names)] = run
        theirs = config["summary"].get("dataset", {}).get("fingerprint")
        if theirs is None:
            warnings.warn(f"{run}: the run does not record its dataset; cannot check it used {plan.data}", stacklevel=2)
        elif theirs != plan.data_fingerprint:
            raise ValueError(f"{run}: trained on other data than the plan's {plan.data}")
    if set(names) != set(plan.config.conditions):
        raise ValueError(
            f"the plan's conditions are {', '.join(plan.config.conditions)}; the runs are {', '.join(names) or 'none'}"
        )


def _prepare(study: Path, runs: tuple[Path, ...]):
    """The plan, checked with its materials and runs, and its videos rendered."""
    from lilac.humanstudy.materials import load_materials
    from lilac.humanstudy.plan import load_plan
    from lilac.humanstudy.videos import render_missing

    plan = load_plan(study)
    # a broken file fails now, in one line
    load_materials(study, plan.config.conditions, tuple(plan.video_tasks), plan.config.nasa_tlx)
    _check_runs(runs, plan)
    return plan, lambda: render_missing(study, plan, say=lambda line: print(line, flush=True))


def run_serve(args: ServeArgs) -> int:
    from types import SimpleNamespace

    from lilac.app.launch import check_address, open_session, run_app
    from lilac.app.serving import bind, public_url
    from lilac.humanstudy.mode import StudyMode

    check_address(args)
    check_address(SimpleNamespace(port=args.port, token=args.experimenter_token))
    _, render = _prepare(args.study, args.run)
    sock = bind(args.host, args.port)  # before anything is printed: a port clash fails with no URL
    try:
        render()
        session = open_session(args, args.run)
        mode = StudyMode(args.study, session, experimenter_token=args.experimenter_token)
        staff = public_url(args.host, sock.getsockname()[1], mode.experimenter_token).replace("/?", "/experimenter?")
        print(f"experimenter's screen: {staff}", flush=True)
        run_app(args, sock, session, args.study, mode=mode, label="participant's page")
    finally:
        sock.close()
    return 0


def run_pilot(args: PilotArgs) -> int:
    import asyncio
    from types import SimpleNamespace

    from lilac.app.launch import open_session
    from lilac.app.server import AppConfig, create_app
    from lilac.humanstudy.mode import StudyMode
    from lilac.humanstudy.pilot import make_pilot_study, pilot_sessions, serve_in_background
    from lilac.humanstudy.validate import validate_study

    if not 1 <= args.participants <= 99 or not 0.1 <= args.speed <= 20:
        raise ValueError("--participants must be 1 to 99 and --speed 0.1 to 20")
    root = make_pilot_study(args.study, args.out or args.study / PILOT, args.participants, args.seconds)
    plan, render = _prepare(root, args.run)
    render()
    session = open_session(SimpleNamespace(robot="desk", robot_ip=None, site=None), args.run)
    mode = StudyMode(root, session)
    app = create_app(session, root, AppConfig(hz=10.0 * args.speed, width=160, height=120), mode=mode)
    with serve_in_background(app, mode) as served:
        print(f"pilot of {root}: watch it at {served['experimenter_url']} (participant's page: {served['url']})")
        asyncio.run(pilot_sessions(served, [p.id for p in plan.participants], args.seed))
    report = validate_study(root)
    print("validate: " + ("ok" if report["ok"] else "; ".join(report["problems"])))
    print(f"next: lilac human-study analyze --study {root}; lilac human-study export --study {root}")
    return 0 if report["ok"] else 1


def run_validate(args: ValidateArgs) -> int:
    from lilac.humanstudy.validate import validate_study

    report = validate_study(args.study)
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


def _logs(study: Path):
    from lilac.humanstudy.materials import load_materials
    from lilac.humanstudy.plan import load_plan
    from lilac.humanstudy.records import read_all

    plan = load_plan(study)
    materials = load_materials(study, plan.config.conditions, tuple(plan.video_tasks), plan.config.nasa_tlx)
    logs = read_all(study, plan)
    if not logs:
        raise ValueError(f"{study}: no participant has a log yet (run `lilac human-study serve` first)")
    return plan, materials, logs


def run_analyze(args: AnalyzeArgs) -> int:
    from lilac.files import atomic_write_bytes
    from lilac.humanstudy.analysis import analyse
    from lilac.humanstudy.report import markdown, results_figure

    plan, materials, logs = _logs(args.study)
    scales = materials.workload.ids if materials.workload else ()
    result = analyse(plan, logs, list(materials.survey.ids), materials.survey.points, args.simulated, scales)
    out = args.out or Path(args.study) / ANALYSIS
    atomic_write_bytes(out / "results.json", json.dumps(result, indent=2).encode())
    atomic_write_bytes(out / "report.md", markdown(result).encode())
    results_figure(result, out / "figure.png")
    print(json.dumps(result) if args.json else markdown(result) + f"\nwrote {out}")
    return 0


def run_export(args: ExportArgs) -> int:
    from lilac.humanstudy.export import export

    plan, materials, logs = _logs(args.study)
    out = args.out or Path(args.study) / EXPORT
    counts = export(out, plan, materials, logs)
    print(", ".join(f"{name}.csv {n} rows" for name, n in counts.items()) + f"; codebook.md; wrote {out}")
    return 0
