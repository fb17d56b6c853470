"""The on-disk format: LeRobotDataset v3.0, one episode per file, plus language events.

```
DIR/
  meta/info.json                              fps, features (dtype, shape, names), totals, path templates
  meta/stats.json                             per-feature count, mean, std, min, max
  meta/tasks.parquet                          task_index, task (every utterance used as language)
  meta/episodes/chunk-000/file-000.parquet    one row per episode (see EPISODE_COLUMNS)
  data/chunk-000/file-000.parquet             the episode's frames (see FRAME_COLUMNS)
```

Frames carry ``observation.state`` (the world's named state, ``info.json`` lists the names),
``action`` (the 6-DoF end-effector delta achieved between this frame and the next, then the gripper
command), ``timestamp``, ``frame_index``, ``episode_index``, ``index`` (global), ``task_index``
(the utterance in force: the instruction, or the correction being executed).

An episode row carries its length, its global frame range, where its data file is, what produced
it (``source``: demo / correction / recorded), its scene seed, the instructions paired with it, and
``events``: JSON list of language events ``{"utterance", "kind", "alpha_true", "start_frame",
"end_frame"}`` (frames inclusive), and ``origin`` (JSON: for a correction, the demo and tick it
started from). LeRobot keeps many episodes per file; we keep one, so that every
episode is written once, atomically, and never touched again. Episode ``e`` lives in chunk
``e // 1000``, file ``e % 1000``.

Action rotation convention: the rotation vector of ``R_{t+1} R_t^T`` (base frame), see
``lilac.world.rotations``. Gripper command: +1 close, -1 open, 0 leave as is.
"""

from __future__ import annotations

CODEBASE_VERSION = "v3.0"
ROBOT_TYPE = "franka_panda_mujoco"
FPS = 10
CHUNK_SIZE = 1000
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
EPISODES_PATH = "meta/episodes/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
ACTION_NAMES = ("dx", "dy", "dz", "droll", "dpitch", "dyaw", "gripper")
FRAME_COLUMNS = ("observation.state", "action", "timestamp", "frame_index", "episode_index", "index", "task_index")
EPISODE_COLUMNS = (
    "episode_index",
    "tasks",
    "length",
    "dataset_from_index",
    "dataset_to_index",
    "data/chunk_index",
    "data/file_index",
    "source",
    "task",
    "scene_seed",
    "instructions",
    "events",
    "origin",
)
SOURCES = ("demo", "correction", "recorded")


def chunk_and_file(episode_index: int) -> tuple[int, int]:
    return episode_index // CHUNK_SIZE, episode_index % CHUNK_SIZE


def data_path(episode_index: int) -> str:
    chunk, file = chunk_and_file(episode_index)
    return DATA_PATH.format(chunk_index=chunk, file_index=file)


def episode_path(episode_index: int) -> str:
    chunk, file = chunk_and_file(episode_index)
    return EPISODES_PATH.format(chunk_index=chunk, file_index=file)


def features(state_names: tuple[str, ...]) -> dict:
    return {
        "observation.state": {"dtype": "float32", "shape": [len(state_names)], "names": list(state_names)},
        "action": {"dtype": "float32", "shape": [len(ACTION_NAMES)], "names": list(ACTION_NAMES)},
        "timestamp": {"dtype": "float32", "shape": [1], "names": None},
        "frame_index": {"dtype": "int64", "shape": [1], "names": None},
        "episode_index": {"dtype": "int64", "shape": [1], "names": None},
        "index": {"dtype": "int64", "shape": [1], "names": None},
        "task_index": {"dtype": "int64", "shape": [1], "names": None},
    }
