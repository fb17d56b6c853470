"""Datasets of lilac's first layout: still read, appended to and validated; upgraded in place."""

import json
import shutil

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from lilac.data import schema
from lilac.data.dataset import load, tasks_indexed_by_string
from lilac.data.recorder import Recorder
from lilac.data.upgrade import upgrade
from lilac.data.validate import validate
from lilac.world.sim import state_names


def _first_layout(current, root):
    """What the first recorder wrote for the same content: a plain tasks table, episode rows with
    lilac's columns only, stats with scalar counts and running sums, no card."""
    shutil.copytree(current, root)
    tasks = load(current).tasks
    pq.write_table(pa.table({"task_index": np.arange(len(tasks)), "task": tasks}), root / "meta" / "tasks.parquet")
    for path in (root / "meta" / "episodes").rglob("*.parquet"):
        pq.write_table(pq.read_table(path).select(list(schema.LEGACY_EPISODE_COLUMNS)), path)
    data = load(current)
    old_stats = {}
    for name, values in (("observation.state", data.states), ("action", data.actions)):
        v = values.astype(float)
        old_stats[name] = {"count": len(v), "sum": v.sum(0).tolist(), "sumsq": (v**2).sum(0).tolist()}
        old_stats[name] |= {"min": v.min(0).tolist(), "max": v.max(0).tolist(), "mean": v.mean(0).tolist()}
    (root / "meta" / "stats.json").write_text(json.dumps(old_stats))
    info = json.loads((root / "meta" / "info.json").read_text())
    for key in ("data_files_size_in_mb", "video_files_size_in_mb"):
        info.pop(key)
    (root / "meta" / "info.json").write_text(json.dumps(info))
    (root / "README.md").unlink()
    return root


@pytest.fixture()
def old_dataset(tiny_dataset, tmp_path):
    return _first_layout(tiny_dataset, tmp_path / "old")


def test_first_layout_still_reads_validates_and_appends(old_dataset, tiny_dataset):
    assert not tasks_indexed_by_string(old_dataset)
    assert pd.read_parquet(old_dataset / "meta" / "tasks.parquet").index[0] == 0  # what LeRobot got wrong
    assert load(old_dataset).fingerprint() == load(tiny_dataset).fingerprint()
    report = validate(old_dataset, state_names())
    assert report["ok"], report["problems"]
    assert sum("lilac data upgrade" in w for w in report["warnings"]) == 2
    with pytest.warns(UserWarning, match="old layout"):
        rec = Recorder.open(old_dataset, state_names())
    rec.begin_episode("recorded", "a brand new instruction")
    rec.add_frame(np.zeros(len(state_names())), np.zeros(7))
    assert rec.end_episode() == len(load(tiny_dataset).episodes)
    data = load(old_dataset)
    assert data.tasks[-1] == "a brand new instruction" and tasks_indexed_by_string(old_dataset)
    assert json.loads((old_dataset / "meta" / "stats.json").read_text())["action"]["count"] == [len(data.states)]


def test_upgrade_gives_the_current_layout_and_then_changes_nothing(old_dataset, tiny_dataset):
    changed = upgrade(old_dataset)
    assert changed["tasks"] and changed["stats"] and changed["info"] and changed["card"]
    assert changed["episode_rows"] == len(load(tiny_dataset).episodes)
    report = validate(old_dataset, state_names())
    assert report["ok"] and report["warnings"] == [], report
    tasks = pd.read_parquet(old_dataset / "meta" / "tasks.parquet")
    assert [tasks.iloc[i].name for i in range(len(tasks))] == load(tiny_dataset).tasks
    for rel in [schema.episode_path(0), schema.episode_path(9)]:
        new, ref = pq.read_table(old_dataset / rel).to_pylist()[0], pq.read_table(tiny_dataset / rel).to_pylist()[0]
        assert list(new) == list(ref)
        for key in ref:
            if key.startswith("stats/"):
                np.testing.assert_allclose(new[key], ref[key], rtol=1e-9, atol=1e-12)
            else:
                assert new[key] == ref[key], key
    new_stats = json.loads((old_dataset / "meta" / "stats.json").read_text())
    ref_stats = json.loads((tiny_dataset / "meta" / "stats.json").read_text())
    for name in ref_stats:
        for key in ref_stats[name]:
            np.testing.assert_allclose(new_stats[name][key], ref_stats[name][key], rtol=1e-9, atol=1e-12)
    assert json.loads((old_dataset / "meta" / "info.json").read_text()) == json.loads(
        (tiny_dataset / "meta" / "info.json").read_text()
    )
    for rel in sorted(p.relative_to(tiny_dataset) for p in (tiny_dataset / "data").rglob("*.parquet")):
        assert (old_dataset / rel).read_bytes() == (tiny_dataset / rel).read_bytes()  # frames untouched
    before = {p: p.stat().st_mtime_ns for p in old_dataset.rglob("*") if p.is_file()}
    assert not any(upgrade(old_dataset).values())
    assert before == {p: p.stat().st_mtime_ns for p in old_dataset.rglob("*") if p.is_file()}
