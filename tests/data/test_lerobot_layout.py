"""The dataset as LeRobot v3's reader sees it: tasks by string, info keys, episode columns, stats, card."""

import json

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

from lilac.data import schema
from lilac.data.dataset import load

# The keys LeRobot 0.4.4's create_empty_dataset_info writes into info.json.
LEROBOT_INFO_KEYS = {
    "codebase_version",
    "robot_type",
    "total_episodes",
    "total_frames",
    "total_tasks",
    "chunks_size",
    "data_files_size_in_mb",
    "video_files_size_in_mb",
    "fps",
    "splits",
    "data_path",
    "video_path",
    "features",
}


def test_tasks_table_is_indexed_by_the_task_string(tiny_dataset):
    data = load(tiny_dataset)
    tasks = pd.read_parquet(tiny_dataset / "meta" / "tasks.parquet")  # LeRobot's load_tasks
    assert len(tasks) == len(data.tasks) == data.info["total_tasks"]
    for i, task in enumerate(data.tasks):
        assert tasks.iloc[i].name == task  # LeRobotDataset.__getitem__: meta.tasks.iloc[task_index].name
        assert int(tasks.loc[task, "task_index"]) == i  # LeRobotDatasetMetadata.get_task_index
    frame = 17
    assert tasks.iloc[int(data.task_index[frame])].name == data.tasks[data.task_index[frame]]


def test_info_has_lerobot_keys_and_every_frame_feature(tiny_dataset):
    info = json.loads((tiny_dataset / "meta" / "info.json").read_text())
    assert LEROBOT_INFO_KEYS <= set(info)
    assert info["video_path"] is None  # no cameras in this dataset
    table = pq.read_table(tiny_dataset / schema.data_path(0))
    assert set(info["features"]) == set(table.column_names)
    for name, feature in info["features"].items():
        assert {"dtype", "shape", "names"} <= set(feature), name


def test_episode_rows_carry_lerobots_columns_and_episode_stats(tiny_dataset):
    data = load(tiny_dataset)
    episodes = pd.read_parquet(tiny_dataset / "meta" / "episodes")  # every row, as one table
    assert list(episodes["episode_index"]) == list(range(len(data.episodes)))
    for column in schema.EPISODE_COLUMNS:
        assert column in episodes.columns, column
    row = episodes.iloc[3]
    part = data.episode_slice(data.episodes[3])
    assert (row["meta/episodes/chunk_index"], row["meta/episodes/file_index"]) == (0, 3)
    np.testing.assert_allclose(row["stats/action/mean"], data.actions[part].mean(0), rtol=1e-5, atol=1e-9)
    np.testing.assert_allclose(row["stats/observation.state/q50"], np.median(data.states[part], 0), atol=1e-6)
    assert list(row["stats/observation.state/count"]) == [row["length"]]


def test_dataset_stats_are_the_aggregate_lerobot_expects(tiny_dataset):
    data = load(tiny_dataset)
    saved = json.loads((tiny_dataset / "meta" / "stats.json").read_text())
    assert set(saved) == set(schema.FRAME_COLUMNS)
    for name, values in (("observation.state", data.states.astype(float)), ("action", data.actions.astype(float))):
        s = saved[name]
        assert set(s) == set(schema.STATS)
        assert s["count"] == [len(values)]  # shape (1,), as LeRobot's stats validation requires
        np.testing.assert_allclose(s["mean"], values.mean(0), rtol=1e-5, atol=1e-9)
        np.testing.assert_allclose(s["std"], values.std(0), rtol=1e-4, atol=1e-9)
        np.testing.assert_allclose(s["min"], values.min(0))
        np.testing.assert_allclose(s["max"], values.max(0))
        assert (np.array(s["q01"]) <= np.array(s["q50"]) + 1e-12).all()
    assert saved["index"]["max"] == [len(data.states) - 1]


def test_dataset_card(tiny_dataset):
    card = (tiny_dataset / "README.md").read_text()
    header, body = card.split("---\n")[1], card.split("---\n", 2)[2]
    assert "- LeRobot" in header and "data_files: data/*/*.parquet" in header and "- robotics" in header
    info = json.loads((tiny_dataset / "meta" / "info.json").read_text())
    assert f"**Episodes:** {info['total_episodes']}" in body and f"{info['total_frames']}" in body
    assert '"demos_per_task": 1' in body  # the generator's config, so the card says how it was made
    assert "@inproceedings" in body
