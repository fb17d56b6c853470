"""``lilac train`` and ``lilac info``: train a model into a run directory, describe a run."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal

import tyro


@dataclass
class TrainArgs:
    """Train LILAC, LILA or imitation on a dataset into a self-contained run directory."""

    model: Literal["lilac", "lila", "imitation"] = "lilac"
    """Which model."""
    data: Path = Path("out/data")
    """Dataset directory."""
    out: Path = Path("runs/lilac")
    """Run directory to write."""
    seed: int = 21
    epochs: int = 50
    batch_size: int = 512
    lr: float = 1e-3
    weight_decay: float = 0.01
    val_episodes: int = 5
    """Whole episodes held out for validation and model selection."""
    latent_dim: int = 2
    """Joystick axes (latent models)."""
    action_normalisation: Literal["std", "unit"] = "std"
    """std: per-dimension standard deviation; unit: unit-length actions (the original release)."""
    labeler: Literal["offline", "manual", "llm"] = "offline"
    """Who labels alpha for each exemplar."""
    json: bool = False
    """Print the summary as JSON."""


@dataclass
class InfoArgs:
    """Describe a run: model, parameters, best epoch, validation loss, training time, dimensions."""

    run: Annotated[Path, tyro.conf.Positional]
    """Run directory."""
    json: bool = False
    """Print one JSON object."""


def run_train(args: TrainArgs) -> int:
    from lilac.training.train import TrainConfig, train

    if not args.data.exists():
        raise FileNotFoundError(f"{args.data}: no such dataset (make one with `lilac data generate`)")
    config = TrainConfig(
        model=args.model,
        epochs=args.epochs,
        batch_size=args.batch_size,
        lr=args.lr,
        weight_decay=args.weight_decay,
        val_episodes=args.val_episodes,
        seed=args.seed,
        action_normalisation=args.action_normalisation,
        latent_dim=args.latent_dim,
        labeler=args.labeler,
    )
    summary = train(args.data, args.out, config, progress=not args.json)
    print(json.dumps(summary) if args.json else f"wrote {args.out}: {summary}")
    return 0


def run_info(args: InfoArgs) -> int:
    from lilac.training.run import read_config

    summary = read_config(args.run)["summary"]
    keys = ("model", "parameters", "best_epoch", "val_loss", "train_seconds", "state_dim", "action_dim", "latent_dim")
    report = {k: summary[k] for k in keys}
    print(json.dumps(report) if args.json else "\n".join(f"{k}: {v}" for k, v in report.items()))
    return 0
