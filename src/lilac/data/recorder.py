"""Append episodes to a dataset, crash-safely: the one writer the generator, the app and users share.

Each finished episode is committed in this order, every file written to a temporary name and
renamed into place (atomic on POSIX): new task strings to ``meta/tasks.parquet``, the frames to
``data/...``, then the episode row to ``meta/episodes/...`` — that rename is the commit. Derived
metadata (``info.json``, ``stats.json``) follows. A writer killed at any point (or a full disk)
loses at most the episode in progress; readers skip an episode whose row is missing, with a
warning, and the next writer replaces its leftovers. Committed episodes are never rewritten.

    with Recorder.open("data/mine", state_names()) as rec:
        rec.begin_episode(source="recorded", task="open the drawer", scene_seed=3)
        rec.add_frame(state, action)
        rec.add_event("no, to the left", "directional", start_frame=12)
        rec.end_episode()
"""

from __future__ import annotations

import json
import os
import tempfile
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from lilac.data import schema
from lilac.data.utterances import KINDS, true_alpha


class DatasetError(ValueError):
    """A dataset cannot be opened or written as asked."""


def atomic_write_bytes(path: Path, payload: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(payload)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_table(path: Path, table: pa.Table) -> None:
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink, compression="zstd")
    atomic_write_bytes(path, sink.getvalue().to_pybytes())


@dataclass
class _Episode:
    source: str
    task: str
    instructions: list[str]
    scene_seed: int
    origin: dict | None = None
    states: list[np.ndarray] = field(default_factory=list)
    actions: list[np.ndarray] = field(default_factory=list)
    frame_tasks: list[str] = field(default_factory=list)
    events: list[dict] = field(default_factory=list)


class _RunningStats:
    """count / sum / sum of squares / min / max per feature: merges exactly across appends."""

    def __init__(self, saved: dict | None = None):
        self.data = saved or {}

    def add(self, name: str, values: np.ndarray) -> None:
        values = np.asarray(values, dtype=np.float64).reshape(len(values), -1)
        s = self.data.get(name)
        if s is None:
            s = {
                "count": 0,
                "sum": [0.0] * values.shape[1],
                "sumsq": [0.0] * values.shape[1],
                "min": [np.inf] * values.shape[1],
                "max": [-np.inf] * values.shape[1],
            }
        s["count"] += len(values)
        s["sum"] = (np.asarray(s["sum"]) + values.sum(0)).tolist()
        s["sumsq"] = (np.asarray(s["sumsq"]) + (values**2).sum(0)).tolist()
        s["min"] = np.minimum(s["min"], values.min(0)).tolist()
        s["max"] = np.maximum(s["max"], values.max(0)).tolist()
        self.data[name] = s

    def as_json(self) -> dict:
        out = {}
        for name, s in self.data.items():
            mean = np.asarray(s["sum"]) / s["count"]
            std = np.sqrt(np.maximum(np.asarray(s["sumsq"]) / s["count"] - mean**2, 0.0))
            out[name] = {**s, "mean": mean.tolist(), "std": std.tolist()}
        return out


class Recorder:
    def __init__(self, root: Path, state_names: tuple[str, ...], fps: int, info: dict, tasks: list[str], stats: dict):
        self.root, self.state_names, self.fps = root, tuple(state_names), fps
        self._info, self._tasks = info, tasks
        self._task_index = {t: i for i, t in enumerate(tasks)}
        self._stats = _RunningStats(stats)
        self._episode: _Episode | None = None

    # --- opening ----------------------------------------------------------------------------
    @classmethod
    def open(cls, root: str | Path, state_names: tuple[str, ...], fps: int = schema.FPS) -> Recorder:
        """Create a dataset, or open an existing one to append (its state names must match).

        Opening takes constant time, whatever the dataset's size: the metadata's totals are
        trusted when a few file checks confirm them. Only after a writer died between committing
        an episode and updating the metadata are the committed episodes read to recount them.
        """
        from lilac.data.dataset import committed_episodes, read_info, read_tasks

        root = Path(root)
        if (root / "meta" / "info.json").exists():
            info = read_info(root)
            if tuple(info["features"]["observation.state"]["names"]) != tuple(state_names):
                raise DatasetError(f"{root}: its state names differ from this world's; refusing to append")
            if info["fps"] != fps:
                raise DatasetError(f"{root}: recorded at {info['fps']} fps, not {fps}")
            stats_path = root / "meta" / "stats.json"
            stats = json.loads(stats_path.read_text()) if stats_path.exists() else {}
            saved = {k: {f: v[f] for f in ("count", "sum", "sumsq", "min", "max")} for k, v in stats.items()}
            if _totals_current(root, info, saved):
                leftover = schema.data_path(info["total_episodes"])
                if (root / leftover).exists():
                    warnings.warn(
                        f"{root}: {leftover} was never committed (writer interrupted); replacing it", stacklevel=2
                    )
                return cls(root, state_names, fps, info, read_tasks(root), saved)
            rows = committed_episodes(root)
            if saved and sum(r["length"] for r in rows) != saved.get("action", {}).get("count", 0):
                saved = _recount(root, rows)  # a writer died after committing, before updating stats
            rec = cls(root, state_names, fps, info, read_tasks(root), saved)
            rec._info["total_episodes"] = len(rows)
            rec._info["total_frames"] = sum(r["length"] for r in rows)
            return rec
        if root.exists() and any(root.iterdir()):
            raise DatasetError(f"{root} exists, is not empty and is not a lilac dataset")
        info = {
            "codebase_version": schema.CODEBASE_VERSION,
            "robot_type": schema.ROBOT_TYPE,
            "fps": fps,
            "total_episodes": 0,
            "total_frames": 0,
            "total_tasks": 0,
            "chunks_size": schema.CHUNK_SIZE,
            "data_path": schema.DATA_PATH,
            "episodes_path": schema.EPISODES_PATH,
            "video_path": None,
            "features": schema.features(tuple(state_names)),
            "splits": {},
            "lilac": {
                "action_convention": "achieved end-effector delta t -> t+1 in the base frame: translation (m), "
                "rotation vector of R_t+1 R_t^T (rad); gripper command +1 close, -1 open, 0 none",
                "state_convention": "docs/world.md; orientation (roll, pitch, yaw) of R_tcp R_neutral^T = Rx Ry Rz",
                "utterance_kinds": list(KINDS),
            },
        }
        rec = cls(root, state_names, fps, info, [], {})
        rec._write_meta()
        return rec

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if self._episode is not None:
            self.abort_episode()

    @property
    def num_episodes(self) -> int:
        return int(self._info["total_episodes"])

    # --- one episode --------------------------------------------------------------------------
    def begin_episode(
        self,
        source: str,
        task: str,
        scene_seed: int = -1,
        instructions: list[str] | None = None,
        origin: dict | None = None,
    ) -> None:
        """Open an episode. ``task``: the utterance in force; ``origin``: where it came from (JSON)."""
        if self._episode is not None:
            raise DatasetError("an episode is already open: end_episode() or abort_episode() first")
        if source not in schema.SOURCES:
            raise DatasetError(f"source must be one of {schema.SOURCES}, got {source!r}")
        if not task.strip():
            raise DatasetError("an episode needs a non-empty task utterance")
        self._episode = _Episode(source, task, list(instructions or [task]), int(scene_seed), origin)

    def add_frame(self, state, action, utterance: str | None = None) -> None:
        """One frame: the state, and the action taken from it (6-DoF delta + gripper command)."""
        ep = self._require_episode()
        state = np.asarray(state, dtype=np.float32)
        action = np.asarray(action, dtype=np.float32)
        if state.shape != (len(self.state_names),) or action.shape != (len(schema.ACTION_NAMES),):
            raise DatasetError(
                f"frame shapes must be state ({len(self.state_names)},) and action (7,), "
                f"got {state.shape} and {action.shape}"
            )
        if not (np.all(np.isfinite(state)) and np.all(np.isfinite(action))):
            raise DatasetError(f"frame {len(ep.states)} has a NaN or infinite value; not recorded")
        ep.states.append(state)
        ep.actions.append(action)
        ep.frame_tasks.append(utterance or ep.task)

    def add_event(self, utterance: str, kind: str, start_frame: int, end_frame: int | None = None) -> None:
        """A language event on the open episode; ``end_frame`` defaults to the episode's last frame."""
        ep = self._require_episode()
        if not utterance.strip():
            raise DatasetError("an event needs a non-empty utterance")
        ep.events.append(
            {
                "utterance": utterance,
                "kind": kind,
                "alpha_true": true_alpha(kind),
                "start_frame": int(start_frame),
                "end_frame": end_frame,
            }
        )

    def set_origin(self, origin: dict) -> None:
        """Where the open episode came from (JSON), for what is only known at its end."""
        self._require_episode().origin = origin

    def abort_episode(self) -> None:
        self._episode = None

    def end_episode(self) -> int:
        """Commit the open episode; returns its index."""
        ep = self._require_episode()
        if not ep.states:
            self._episode = None
            raise DatasetError("refusing to commit an episode with no frames")
        length = len(ep.states)
        for event in ep.events:
            event["end_frame"] = length - 1 if event["end_frame"] is None else int(event["end_frame"])
            if not 0 <= event["start_frame"] <= event["end_frame"] < length:
                self._episode = None
                raise DatasetError(f"event {event['utterance']!r} spans frames outside the episode (0..{length - 1})")
        index = self.num_episodes
        start = int(self._info["total_frames"])
        new_tasks = [t for t in dict.fromkeys([*ep.frame_tasks, *ep.instructions]) if t not in self._task_index]
        for task in new_tasks:
            self._task_index[task] = len(self._tasks)
            self._tasks.append(task)
        if new_tasks:
            atomic_write_table(
                self.root / "meta" / "tasks.parquet",
                pa.table({"task_index": np.arange(len(self._tasks)), "task": self._tasks}),
            )
        states, actions = np.stack(ep.states), np.stack(ep.actions)
        frames = pa.table(
            {
                "observation.state": pa.FixedSizeListArray.from_arrays(states.reshape(-1), states.shape[1]),
                "action": pa.FixedSizeListArray.from_arrays(actions.reshape(-1), actions.shape[1]),
                "timestamp": (np.arange(length) / self.fps).astype(np.float32),
                "frame_index": np.arange(length, dtype=np.int64),
                "episode_index": np.full(length, index, dtype=np.int64),
                "index": np.arange(start, start + length, dtype=np.int64),
                "task_index": np.array([self._task_index[t] for t in ep.frame_tasks], dtype=np.int64),
            }
        )
        atomic_write_table(self.root / schema.data_path(index), frames)
        chunk, file = schema.chunk_and_file(index)
        row = {
            "episode_index": [index],
            "tasks": [list(dict.fromkeys(ep.frame_tasks))],
            "length": [length],
            "dataset_from_index": [start],
            "dataset_to_index": [start + length],
            "data/chunk_index": [chunk],
            "data/file_index": [file],
            "source": [ep.source],
            "task": [ep.task],
            "scene_seed": [ep.scene_seed],
            "instructions": [ep.instructions],
            "events": [json.dumps(ep.events)],
            "origin": [json.dumps(ep.origin)],
        }
        atomic_write_table(self.root / schema.episode_path(index), pa.table(row))  # the commit
        self._episode = None
        self._info["total_episodes"] = index + 1
        self._info["total_frames"] = start + length
        self._stats.add("observation.state", states)
        self._stats.add("action", actions)
        self._write_meta()
        return index

    # --- helpers -------------------------------------------------------------------------------
    def _require_episode(self) -> _Episode:
        if self._episode is None:
            raise DatasetError("no episode is open: call begin_episode() first")
        return self._episode

    def _write_meta(self) -> None:
        self._info["total_tasks"] = len(self._tasks)
        self._info["splits"] = {"train": f"0:{self._info['total_episodes']}"}
        atomic_write_bytes(self.root / "meta" / "info.json", json.dumps(self._info, indent=2).encode())
        atomic_write_bytes(self.root / "meta" / "stats.json", json.dumps(self._stats.as_json()).encode())


def _totals_current(root: Path, info: dict, saved: dict) -> bool:
    """Whether ``info.json``'s totals are what is committed, in constant time: the last episode they
    count is committed, the next one is not, and ``stats.json`` counts their frames."""
    total, frames = info.get("total_episodes"), info.get("total_frames")
    if not isinstance(total, int) or not isinstance(frames, int) or total < 0:
        return False
    last_committed = total == 0 or (root / schema.episode_path(total - 1)).exists()
    next_uncommitted = not (root / schema.episode_path(total)).exists()
    counted = saved.get("action", {}).get("count", 0) == frames if saved else frames == 0
    return last_committed and next_uncommitted and counted


def _recount(root: Path, rows: list[dict]) -> dict:
    warnings.warn(f"{root}: stats.json is stale (a writer stopped early); recomputing it", stacklevel=3)
    stats = _RunningStats()
    for row in rows:
        table = pq.read_table(root / schema.data_path(row["episode_index"]))
        for name in ("observation.state", "action"):
            col = table.column(name).combine_chunks()
            stats.add(name, col.flatten().to_numpy().reshape(len(table), -1))
    return stats.data
