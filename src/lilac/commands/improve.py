"""``lilac improve``: retrain a LILAC run on its training data plus recorded use (``lilac.training.improve``)."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated

import tyro

from lilac.commands.output import lines
from lilac.training.improve import ImproveConfig


@dataclass
class ImproveArgs:
    """Retrain a LILAC run on its training data plus recorded use, so its instruction learns what was corrected."""

    run: Path
    """The run that was used (its training configuration trains the new one)."""
    data: tuple[Path, ...]
    """Datasets: the training data, and the use (record mode's sessions, a study's OUT/round-K/use). A dataset
    whose every episode is use is use; any other is training data."""
    out: Path
    """The new run's directory (beside it, OUT-use-data: the frames the use teaches, as demonstrations)."""
    control: bool = False
    """The control: train on as many frames of new expert demonstrations per task as the use would add."""
    force: bool = False
    """Replace an existing run at --out (only once the new one is complete)."""
    config: Annotated[ImproveConfig, tyro.conf.OmitArgPrefixes] = field(default_factory=ImproveConfig)
    json: bool = False
    """Print the summary (with the lineage) as JSON."""


def run_improve(args: ImproveArgs) -> int:
    from lilac.training.improve import improve, split_data

    training, use = split_data(list(args.data))
    summary = improve(
        args.run,
        training,
        use,
        args.out,
        args.config,
        progress=not args.json,
        overwrite=args.force,
        control=args.control,
    )
    if args.json:
        print(json.dumps(summary))
        return 0
    frames = summary["lineage"]["use_frames"]
    report = {
        "training data": [str(p) for p in training],
        "use data": [str(p) for p in use],
        "use episodes": f"{frames['use_episodes']} ({frames['completed']} completed)",
        "use frames kept": f"{frames['kept']} of {frames['frames']} ({frames['kept_corrected']} under a correction)",
        "dropped": frames["dropped"],
        "val loss": summary["val_loss"],
        "train seconds": summary["train_seconds"],
    }
    print(f"wrote {args.out}\n" + lines(report))
    return 0
