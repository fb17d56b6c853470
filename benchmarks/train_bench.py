"""Wall time to train each model for 50 epochs on a dataset (the default one unless given).

Prints one JSON object. Imitation takes minutes on two cores; leave it out with --models.

    .venv/bin/python benchmarks/train_bench.py --data out/data --models lilac lila imitation
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

from lilac.training.train import TrainConfig, train


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default="out/data")
    parser.add_argument("--models", nargs="+", default=["lilac", "lila", "imitation"])
    args = parser.parse_args()
    report = {}
    with tempfile.TemporaryDirectory() as tmp:
        for model in args.models:
            summary = train(args.data, Path(tmp) / model, TrainConfig(model=model), progress=False)
            report[model] = {k: summary[k] for k in ("train_seconds", "parameters", "best_epoch", "val_loss")}
    print(json.dumps(report))


if __name__ == "__main__":
    main()
