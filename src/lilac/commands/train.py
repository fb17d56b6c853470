"""``lilac train`` and ``lilac info``: train a model into a run directory, describe a run."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Literal

import tyro

from lilac.training.train import PRESETS, TrainConfig


@dataclass
class TrainArgs:
    """Train LILAC, LILA or imitation on a dataset into a self-contained run directory."""

    data: Path = Path("out/data")
    """Dataset directory."""
    out: Path = Path("runs/lilac")
    """Run directory to write."""
    preset: Literal["lilac", "paper"] = "lilac"
    """Named configuration the other options start from: lilac (this project's) or paper (the paper's)."""
    config: Annotated[TrainConfig, tyro.conf.OmitArgPrefixes] = field(default_factory=TrainConfig)
    json: bool = False
    """Print the summary as JSON."""


@dataclass
class InfoArgs:
    """Describe a run: model, parameters, best epoch, validation loss, training time, dimensions."""

    run: Annotated[Path, tyro.conf.Positional]
    """Run directory."""
    json: bool = False
    """Print one JSON object."""


def preset_args(name: str) -> TrainArgs:
    if name not in PRESETS:
        raise ValueError(f"unknown preset {name!r}; expected one of {', '.join(PRESETS)}")
    return TrainArgs(preset=name, config=PRESETS[name])


def run_train(args: TrainArgs) -> int:
    from lilac.training.train import train

    if not args.data.exists():
        raise FileNotFoundError(f"{args.data}: no such dataset (make one with `lilac data generate`)")
    summary = train(args.data, args.out, args.config, progress=not args.json)
    print(json.dumps(summary) if args.json else f"wrote {args.out}: {summary}")
    return 0


def run_info(args: InfoArgs) -> int:
    from lilac.training.run import read_config

    summary = read_config(args.run)["summary"]
    keys = ("model", "parameters", "best_epoch", "val_loss", "train_seconds", "state_dim", "action_dim", "latent_dim")
    report = {k: summary[k] for k in keys}
    print(json.dumps(report) if args.json else "\n".join(f"{k}: {v}" for k, v in report.items()))
    return 0
