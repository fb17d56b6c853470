"""`lilac study trace`: one study episode, tick by tick, without changing it."""

import json

import pytest

from lilac.cli import main
from lilac.study.episode import Condition
from lilac.study.workers import Job, WorkerSpec, run_job


def _trace(tiny_runs, tmp_path, *flags: str) -> tuple[list[dict], dict]:
    path = tmp_path / "trace.jsonl"
    common = ["study", "trace", "--task", "open-drawer", "--scene-seed", "11", "--runs", str(tiny_runs)]
    assert main([*common, "--max-seconds", "3", "--out", str(path), *flags]) == 0
    rows = [json.loads(line) for line in path.read_text().splitlines()]
    return rows[:-1], rows[-1]["episode"]


def test_a_trace_follows_the_episode_tick_by_tick_and_changes_nothing(tiny_runs, tmp_path):
    ticks, episode = _trace(tiny_runs, tmp_path)
    assert [row["tick"] for row in ticks] == list(range(episode["steps"])) and episode["steps"] == 30
    assert all(len(row["z"]) == 2 and -1.0 <= row["fit"] <= 1.0 and row["phase"] for row in ticks)
    assert all(len(row["want"]) == 6 and len(row["action"]) == 6 for row in ticks) and any(
        any(row["want"]) for row in ticks
    )
    assert all(len(row["tcp"]) == 3 and len(row["drawer"]) == 3 for row in ticks)
    said = [[row["tick"], words] for row in ticks for words in row["said"]]
    assert said == [list(u) for u in episode["utterances"]]  # the words, on the ticks the record has them
    assert set(ticks[-1]["subtasks"]) == {name for name, done in episode["subtasks"].items() if done}
    # The hand's path in the trace is the record's: what the operator met before each move.
    assert [row["tcp"] for row in ticks] == episode["ee_path"][:-1]
    spec = WorkerSpec(runs=(("lilac", str(tiny_runs / "lilac")),), preset="default", max_seconds=3.0)
    untraced = run_job(spec, Job(Condition("lilac", "lilac", corrections=True), "open-drawer", 0, 11))
    assert json.loads(json.dumps(untraced)) == episode  # tracing did not change the episode


def test_an_imitation_trace_has_no_operator(tiny_runs, tmp_path):
    ticks, episode = _trace(tiny_runs, tmp_path, "--condition", "imitation")
    assert len(ticks) == episode["steps"] and episode["condition"] == "imitation"
    assert all("phase" not in row and "z" not in row and len(row["drawer"]) == 3 for row in ticks)


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--task", "fold-laundry", "--scene-seed", "1"], "unknown task 'fold-laundry'"),
        (["--task", "open-drawer", "--scene-seed", "1", "--runs", "nowhere"], "no lilac run here"),
    ],
)
def test_a_trace_of_something_that_is_not_there_is_a_one_line_error(tmp_path, capsys, flags, message):
    assert main(["study", "trace", *flags, "--out", str(tmp_path / "t.jsonl")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and not (tmp_path / "t.jsonl").exists()
