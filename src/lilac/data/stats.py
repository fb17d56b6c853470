"""Feature statistics as LeRobot keeps them: per episode, and their aggregate over the dataset.

Each feature's stats are ``min, max, mean, std`` (per dimension), ``count`` (shape (1,)) and the
quantiles ``q01, q10, q50, q90, q99``. Images are summarised per channel in [0, 1], shape (3, 1, 1).
The dataset's stats are the aggregate of its episodes' with LeRobot's ``aggregate_stats`` rules:
count-weighted mean, the parallel-variance std, min of mins, max of maxes, and count-weighted
quantiles; so appending an episode updates ``stats.json`` without reading the others.
"""

from __future__ import annotations

import numpy as np

QUANTILES = {"q01": 0.01, "q10": 0.10, "q50": 0.50, "q90": 0.90, "q99": 0.99}


def vector_stats(values: np.ndarray) -> dict[str, np.ndarray]:
    """Stats of one episode's values, (frames,) or (frames, dims), per dimension."""
    values = np.asarray(values, dtype=np.float64)
    flat = values.reshape(len(values), -1)
    out = {
        "min": flat.min(0),
        "max": flat.max(0),
        "mean": flat.mean(0),
        "std": flat.std(0),
        "count": np.array([len(values)]),
    }
    out |= {key: np.quantile(flat, q, axis=0) for key, q in QUANTILES.items()}
    return out


class ImageStats:
    """Per-channel stats of 8-bit RGB frames, exact, from a running 256-bin histogram per channel."""

    def __init__(self):
        self.histogram = np.zeros((3, 256), dtype=np.int64)
        self.frames = 0

    def add(self, frame: np.ndarray) -> None:
        step = max(1, max(frame.shape[:2]) // 150)  # LeRobot's stats downsample large frames too
        pixels = frame[::step, ::step].reshape(-1, 3)
        for channel in range(3):
            self.histogram[channel] += np.bincount(pixels[:, channel], minlength=256)
        self.frames += 1

    def stats(self) -> dict[str, np.ndarray]:
        levels = np.arange(256) / 255.0
        total = self.histogram.sum(1)
        mean = (self.histogram * levels).sum(1) / total
        var = (self.histogram * levels**2).sum(1) / total - mean**2
        present = self.histogram > 0
        cdf = np.cumsum(self.histogram, 1) / total[:, None]
        out = {
            "min": levels[present.argmax(1)],
            "max": levels[255 - present[:, ::-1].argmax(1)],
            "mean": mean,
            "std": np.sqrt(np.maximum(var, 0.0)),
        }
        out |= {key: levels[(cdf < q).sum(1)] for key, q in QUANTILES.items()}
        out = {key: value.reshape(3, 1, 1) for key, value in out.items()}
        return out | {"count": np.array([self.frames])}


def aggregate(parts: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """One feature's stats over several episodes (LeRobot's ``aggregate_feature_stats``)."""
    counts = np.array([float(p["count"][0]) for p in parts])
    total = counts.sum()
    weights = (counts / total).reshape(-1, *[1] * np.ndim(parts[0]["mean"]))
    means = np.stack([p["mean"] for p in parts])
    mean = (means * weights).sum(0)
    variance = ((np.stack([p["std"] for p in parts]) ** 2 + (means - mean) ** 2) * weights).sum(0)
    out = {
        "min": np.min([p["min"] for p in parts], axis=0),
        "max": np.max([p["max"] for p in parts], axis=0),
        "mean": mean,
        "std": np.sqrt(variance),
        "count": np.array([int(total)]),
    }
    return out | {key: (np.stack([p[key] for p in parts]) * weights).sum(0) for key in QUANTILES}


def merge(dataset: dict[str, dict], episode: dict[str, dict]) -> dict[str, dict]:
    """The dataset's stats after adding one episode's (both as {feature: stats})."""
    return {
        name: aggregate([dataset[name], stats]) if name in dataset else stats for name, stats in episode.items()
    } | {name: stats for name, stats in dataset.items() if name not in episode}


def to_json(stats: dict[str, dict]) -> dict:
    return {name: {key: np.asarray(v).tolist() for key, v in s.items()} for name, s in stats.items()}


def from_json(saved: dict) -> dict[str, dict]:
    """Stats as written by ``to_json``; None for a file in lilac's first layout (scalar counts, sums)."""
    out = {}
    for name, s in saved.items():
        if np.ndim(s.get("count")) != 1 or any(key not in s for key in QUANTILES):
            return None
        out[name] = {key: np.asarray(s[key], dtype=np.int64 if key == "count" else np.float64) for key in s}
    return out


def episode_columns(stats: dict[str, dict]) -> dict[str, list]:
    """Per-episode stats as episode-row columns ``stats/<feature>/<stat>``, as LeRobot's writer stores them."""
    return {f"stats/{name}/{key}": [np.asarray(v).tolist()] for name, s in stats.items() for key, v in s.items()}


def from_episode_row(row: dict) -> dict[str, dict]:
    out: dict[str, dict] = {}
    for column, value in row.items():
        if column.startswith("stats/"):
            _, name, key = column.split("/", 2)
            out.setdefault(name, {})[key] = np.asarray(value, dtype=np.int64 if key == "count" else np.float64)
    return out
