"""The ``lilac`` command line: ``lilac <group> <command> [--options]``, one dataclass per command.

Each command's arguments are a dataclass whose field docstrings become its ``--help`` (tyro).
Errors the user can fix (a bad task name, a missing file) end in one line on stderr and exit 2.
"""

from __future__ import annotations

import sys
from collections.abc import Callable

import tyro

from lilac.commands import data as data_commands
from lilac.commands import language as language_commands
from lilac.commands import world as world_commands

# (group, command) -> (arguments dataclass, function taking it and returning an exit code)
COMMANDS: dict[tuple[str, str], tuple[type, Callable]] = {
    ("world", "check"): (world_commands.CheckArgs, world_commands.check),
    ("world", "render"): (world_commands.RenderArgs, world_commands.render),
    ("data", "generate"): (data_commands.GenerateArgs, data_commands.run_generate),
    ("data", "validate"): (data_commands.ValidateArgs, data_commands.run_validate),
    ("data", "info"): (data_commands.InfoArgs, data_commands.run_info),
    ("language", "label"): (language_commands.LabelArgs, language_commands.run_label),
    ("language", "match"): (language_commands.MatchArgs, language_commands.run_match),
    ("language", "eval"): (language_commands.EvalArgs, language_commands.run_eval),
}


def _usage() -> str:
    lines = ["usage: lilac <group> <command> [options]   (lilac <group> <command> --help)", "", "commands:"]
    for (group, name), (args_type, _) in COMMANDS.items():
        summary = (args_type.__doc__ or "").strip().splitlines()[0]
        lines.append(f"  lilac {group} {name:<10} {summary}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    key = tuple(argv[:2])
    if len(argv) < 2 or key not in COMMANDS:
        print(_usage(), file=sys.stderr if argv and argv[0] not in ("-h", "--help") else sys.stdout)
        return 0 if not argv or argv[0] in ("-h", "--help") else 2
    args_type, run = COMMANDS[key]
    args = tyro.cli(args_type, args=argv[2:], prog=f"lilac {key[0]} {key[1]}")
    try:
        return int(run(args) or 0)
    except (ValueError, FileNotFoundError, NotADirectoryError, RuntimeError) as exc:
        print(f"lilac {key[0]} {key[1]}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
