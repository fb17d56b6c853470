"""The ``lilac`` command line: ``lilac [group] <command> [--options]``, one dataclass per command.

Each command's arguments are a dataclass whose field docstrings become its ``--help`` (tyro).
Errors the user can fix (a bad task name, a missing file) end in one line on stderr and exit 2.
"""

from __future__ import annotations

import dataclasses
import difflib
import os
import sys
import typing
from collections.abc import Callable

import tyro

from lilac.commands import app as app_commands
from lilac.commands import data as data_commands
from lilac.commands import human_study as human_study_commands
from lilac.commands import improve as improve_commands
from lilac.commands import language as language_commands
from lilac.commands import register as register_command
from lilac.commands import robot as robot_commands
from lilac.commands import study as study_commands
from lilac.commands import train as train_commands
from lilac.commands import world as world_commands

# (group, command) or (command,) -> (arguments dataclass, function taking it and returning an exit code)
COMMANDS: dict[tuple[str, ...], tuple[type, Callable]] = {
    ("train",): (train_commands.TrainArgs, train_commands.run_train),
    ("info",): (train_commands.InfoArgs, train_commands.run_info),
    ("improve",): (improve_commands.ImproveArgs, improve_commands.run_improve),
    ("study",): (study_commands.StudyArgs, study_commands.run_study),
    ("study", "compare"): (study_commands.CompareArgs, study_commands.run_compare),
    ("study", "combine"): (study_commands.CombineArgs, study_commands.run_combine),
    ("study", "trace"): (study_commands.TraceArgs, study_commands.run_trace),
    ("study", "stances"): (study_commands.StancesArgs, study_commands.run_stances),
    ("serve",): (app_commands.ServeArgs, app_commands.serve),
    ("demo",): (app_commands.DemoArgs, app_commands.demo),
    ("world", "check"): (world_commands.CheckArgs, world_commands.check),
    ("world", "render"): (world_commands.RenderArgs, world_commands.render),
    ("data", "generate"): (data_commands.GenerateArgs, data_commands.run_generate),
    ("data", "validate"): (data_commands.ValidateArgs, data_commands.run_validate),
    ("data", "info"): (data_commands.InfoArgs, data_commands.run_info),
    ("data", "view"): (data_commands.ViewArgs, data_commands.run_view),
    ("data", "upgrade"): (data_commands.UpgradeArgs, data_commands.run_upgrade),
    ("data", "replay"): (data_commands.ReplayArgs, data_commands.run_replay),
    ("language", "label"): (language_commands.LabelArgs, language_commands.run_label),
    ("language", "match"): (language_commands.MatchArgs, language_commands.run_match),
    ("language", "eval"): (language_commands.EvalArgs, language_commands.run_eval),
    ("language", "transcribe"): (language_commands.TranscribeArgs, language_commands.run_transcribe),
    ("robot", "check"): (robot_commands.CheckArgs, robot_commands.check),
    ("robot", "register"): (register_command.RegisterArgs, register_command.register),
    ("human-study", "plan"): (human_study_commands.PlanArgs, human_study_commands.run_plan),
    ("human-study", "serve"): (human_study_commands.ServeArgs, human_study_commands.run_serve),
    ("human-study", "pilot"): (human_study_commands.PilotArgs, human_study_commands.run_pilot),
    ("human-study", "validate"): (human_study_commands.ValidateArgs, human_study_commands.run_validate),
    ("human-study", "analyze"): (human_study_commands.AnalyzeArgs, human_study_commands.run_analyze),
    ("human-study", "export"): (human_study_commands.ExportArgs, human_study_commands.run_export),
}


# Flags that may be given without a value, per command, and the value they then take.
FLAG_DEFAULTS: dict[tuple[str, ...], dict[str, str]] = {("study",): study_commands.FLAG_DEFAULTS}
# Commands with named configurations (``--preset NAME``): the preset's arguments, which the other flags then change.
PRESETS: dict[tuple[str, ...], Callable[[str], object]] = {
    ("train",): train_commands.preset_args,
    ("data", "generate"): data_commands.preset_args,
}


def _preset_default(key: tuple[str, ...], argv: list[str]) -> object | None:
    """The default arguments of the ``--preset`` named in ``argv`` (None: no preset given)."""
    names = [v.split("=", 1)[1] for v in argv if v.startswith("--preset=")]
    names += [argv[i + 1] for i, v in enumerate(argv[:-1]) if v == "--preset"]
    if key not in PRESETS or not names:
        return None
    return PRESETS[key](names[-1])


def _fill_flag_defaults(argv: list[str], defaults: dict[str, str]) -> list[str]:
    out: list[str] = []
    for i, arg in enumerate(argv):
        out.append(arg)
        if arg in defaults and (i + 1 == len(argv) or argv[i + 1].startswith("-")):
            out.append(defaults[arg])
    return out


# A command's first argument may name its directory without the flag: `lilac data validate DIR`.
POSITIONAL_FLAG: dict[tuple[str, ...], str] = {
    ("info",): "--run",
    ("data", "validate"): "--data",
    ("data", "info"): "--data",
    ("data", "view"): "--data",
    ("data", "upgrade"): "--data",
    ("data", "replay"): "--data",
    ("human-study", "validate"): "--study",
    ("human-study", "analyze"): "--study",
    ("human-study", "export"): "--study",
}


def _positional_as_flag(argv: list[str], flag: str | None) -> list[str]:
    if flag and argv and not argv[0].startswith("-"):
        return [flag, *argv]
    return argv


def _many_value_fields(args_type: type) -> set[str]:
    """Names of the fields (nested ones too) that take several values after one flag (``--run A B``)."""
    names: set[str] = set()
    for name, hint in typing.get_type_hints(args_type).items():
        if typing.get_origin(hint) in (tuple, list):
            names.add(name.replace("_", "-"))
        elif dataclasses.is_dataclass(hint):
            names |= _many_value_fields(hint)
    return names


def _repeated_many_value_flag(args_type: type, argv: list[str]) -> str | None:
    """A flag of several values given twice, which would keep only its last values, or None."""
    many = _many_value_fields(args_type)
    flags = [arg.split("=", 1)[0] for arg in argv if arg.startswith("--")]
    return next((f for f in flags if flags.count(f) > 1 and f[2:].rsplit(".", 1)[-1] in many), None)


def _usage(group: str | None = None) -> str:
    usage = f"lilac {group} <command>" if group else "lilac [group] <command>"
    lines = [f"usage: {usage} [options]   (lilac [group] <command> --help)", "", "commands:"]
    for key, (args_type, _) in COMMANDS.items():
        if group is None or key[0] == group:
            summary = (args_type.__doc__ or "").strip().splitlines()[0]
            lines.append(f"  lilac {' '.join(key):<22} {summary}")
    return "\n".join(lines)


def _unknown(argv: list[str]) -> str:
    """The one-line complaint about a command that does not exist, with the nearest real one."""
    groups = {k[0] for k in COMMANDS if len(k) == 2}
    words = argv[:2] if argv[0] in groups and len(argv) > 1 and not argv[1].startswith("-") else argv[:1]
    names = [" ".join(k) for k in COMMANDS] + sorted(groups)
    close = difflib.get_close_matches(" ".join(words), names, n=1, cutoff=0.6)
    hint = f" (did you mean `lilac {close[0]}`?)" if close else " (`lilac --help` lists the commands)"
    return f"lilac: unknown command {' '.join(words)!r}{hint}"


def _dispatch(argv: list[str]) -> int:
    key = next((k for k in (tuple(argv[:2]), tuple(argv[:1])) if k in COMMANDS), None)
    if key is None:
        groups = {k[0] for k in COMMANDS if len(k) == 2}
        asked_for_help = any(a in ("-h", "--help") for a in argv[:2])
        if not argv or argv[0] in ("-h", "--help") or (argv[0] in groups and (len(argv) == 1 or asked_for_help)):
            group = argv[0] if argv and argv[0] in groups else None
            print(_usage(group), file=sys.stdout if asked_for_help else sys.stderr)
            return 0 if asked_for_help else 2  # a bare `lilac` or `lilac data` names no command to run
        print(_unknown(argv), file=sys.stderr)
        return 2
    args_type, run = COMMANDS[key]
    rest = _positional_as_flag(argv[len(key) :], POSITIONAL_FLAG.get(key))
    rest = _fill_flag_defaults(rest, FLAG_DEFAULTS.get(key, {}))
    repeated = _repeated_many_value_flag(args_type, rest)
    if repeated:
        print(
            f"lilac {' '.join(key)}: error: {repeated} is given twice, and the second would replace the first; "
            f"give every value after one {repeated} ({repeated} A B)",
            file=sys.stderr,
        )
        return 2
    try:
        default = _preset_default(key, rest)
    except ValueError as exc:
        print(f"lilac {' '.join(key)}: error: {exc}", file=sys.stderr)
        return 2
    args = tyro.cli(args_type, args=rest, prog=f"lilac {' '.join(key)}", default=default)
    try:
        return int(run(args) or 0)
    except (ValueError, FileNotFoundError, NotADirectoryError, RuntimeError) as exc:  # RobotError too
        print(f"lilac {' '.join(key)}: error: {exc}", file=sys.stderr)
        return 2


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        code = _dispatch(argv)
        sys.stdout.flush()  # a closed pipe shows here, inside the handler, rather than at exit
        return code
    except BrokenPipeError:
        # The reader (`| head`) went away: not an error of ours. Point stdout at /dev/null so the
        # interpreter's final flush does not raise again.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 128 + 13  # as a shell reports a process ended by SIGPIPE


if __name__ == "__main__":
    sys.exit(main())
