"""``pilot`` (scripted participants through the real server and both screens' messages), then
``analyze`` and ``export`` on what it recorded: the files, their rows and the codebook."""

import csv
import json
import re

import numpy as np
import pytest

from lilac.cli import main
from lilac.humanstudy.materials import load_materials
from lilac.humanstudy.plan import load_plan
from tests.humanstudy.conftest import new_study

CONDITIONS = ("imitation", "lila", "lilac")
PEOPLE = 6


def rows(path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


@pytest.mark.slow  # six people at the pace of quick clicks (the server's rate limit): about 2 minutes
def test_a_pilot_of_six_then_analyze_and_export_with_its_codebook(tiny_dataset, tiny_runs, tmp_path, capsys):
    study = new_study(tmp_path / "study", tiny_dataset, participants=12, nasa_tlx=True)
    runs = [str(tiny_runs / kind) for kind in CONDITIONS]
    argv = ["human-study", "pilot", "--study", str(study), "--run", *runs, "--participants", str(PEOPLE)]
    assert main([*argv, "--speed", "2"]) == 0
    said = capsys.readouterr().out
    assert "validate: ok" in said and "/experimenter?token=" in said
    assert not (study / "participants").exists()  # the study itself is untouched: the pilot has its own
    pilot = study / "pilot"
    assert main(["human-study", "analyze", "--study", str(pilot), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["participants"]["finished"] == PEOPLE and result["trials"] == PEOPLE * 3
    assert result["workload"]["raw_tlx"]["lilac"]["n"] == PEOPLE
    assert main(["human-study", "export", "--study", str(pilot)]) == 0
    assert "trials.csv 18 rows" in capsys.readouterr().out

    out = pilot / "export"
    plan, survey = load_plan(pilot), load_materials(pilot, CONDITIONS, ("open-drawer",), workload=True)
    trials, answers, people = rows(out / "trials.csv"), rows(out / "survey.csv"), rows(out / "participants.csv")
    assert len(trials) == PEOPLE * len(CONDITIONS) * plan.config.tasks_per_participant * plan.config.trials_per_task
    items = len(survey.survey.items) + len(survey.workload.items)
    assert len(answers) == PEOPLE * len(CONDITIONS) * items == 6 * 3 * 13
    assert len(people) == PEOPLE and {p["status"] for p in people} == {"finished"}
    assert len(rows(out / "comments.csv")) == PEOPLE * len(CONDITIONS) and len(rows(out / "notes.csv")) == PEOPLE

    book = rows(out / "codebook.csv")
    for name in ("trials", "survey", "participants", "comments", "notes"):
        header = next(csv.reader(open(out / f"{name}.csv", encoding="utf-8")))
        assert header == [r["column"] for r in book if r["file"] == f"{name}.csv"], name  # every column, in order
    assert all(r["type"] and r["description"] for r in book)
    described = (out / "codebook.md").read_text()
    assert "## trials.csv" in described and "| reach_raw | 0/1 |" in described and "| age | integer |" in described

    for row in trials:  # as R and SPSS read them: 0/1, numbers, empty for missing
        assert row["condition"] in CONDITIONS and re.fullmatch(r"Method [ABC]", row["method"])
        assert row["method"] == plan.labels[row["condition"]]
        assert {row[f"{s}_raw"] for s in ("reach", "grasp", "transfer", "complete")} <= {"0", "1"}
        assert float(row["seconds"]) <= float(row["time_limit"])
    first = [r for r in trials if r["block"] == "1" and r["participant"] != "P02"]  # P02's was redone: see below
    assert all(float(r["paused_seconds"]) > 0 for r in first)  # the pilot's experimenter paused each first trial
    p02 = {r["block"]: r for r in trials if r["participant"] == "P02"}
    assert (p02["1"]["attempt"], p02["1"]["attempts"]) == ("2", "2")  # redone, the second attempt counts
    assert (p02["2"]["outcome"], p02["2"]["aborted"]) == ("aborted", "1")
    assert p02["2"]["abort_reason"] == "pilot: an abort, to rehearse it"
    for person in people:
        assert person["consent"] == "1" and re.fullmatch(
            r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\+00:00", person["consent_time"]
        )
        assert 18 <= int(person["age"]) <= 99 and person["gender"] and person["first_task"] == "open-drawer"
        assert sorted(person["order"].split(">")) == sorted(CONDITIONS)
    scales = {(a["instrument"], a["scale_min"], a["scale_max"]) for a in answers}
    assert scales == {("survey", "1", "7"), ("workload", "0", "100")}


@pytest.mark.slow  # two tiny runs to train, a video to render and two people: about a minute
def test_a_pilot_steers_a_three_axis_space_with_as_many_numbers(tiny_dataset, tiny_runs, encoder, tmp_path, capsys):
    """A run trained with ``--latent-dim 3`` beside the 2-axis one, as two conditions of one plan
    (lilac and lilac-d3): the pilot's stick sends as many numbers as each space has, so the robot it
    rehearses with moves in every recorded trial (with two numbers to three axes it would be refused
    and hold still), and the analysis compares the two runs."""
    from lilac.data.dataset import load
    from lilac.training.train import TrainConfig, train

    config = TrainConfig(model="lilac", latent_dim=3, epochs=20, val_episodes=3)
    train(tiny_dataset, tmp_path / "d3" / "lilac", config, encoder=encoder, progress=False)
    study = new_study(tmp_path / "study", tiny_dataset, participants=2, conditions=("lilac", "lilac-d3"))
    assert (study / "materials" / "conditions" / "lilac-d3.md").read_text().startswith("# How this method works")
    runs = [str(tiny_runs / "lilac"), str(tmp_path / "d3" / "lilac")]
    argv = ["human-study", "pilot", "--study", str(study), "--run", *runs, "--participants", "2", "--speed", "2"]
    assert main(argv) == 0
    assert "validate: ok" in capsys.readouterr().out
    assert main(["human-study", "analyze", "--study", str(study / "pilot"), "--json"]) == 0
    pairs = {(t["a"], t["b"]) for t in json.loads(capsys.readouterr().out)["tests"]["success_pairwise"]}
    assert pairs == {("lilac-d3", "lilac")}
    for person in ("P01", "P02"):
        data = load(study / "pilot" / "participants" / person / "dataset")
        attempts = [row for row in data.episodes if row["length"] >= 5]  # a rehearsed redo may end at once
        assert len(attempts) >= 4, [row["length"] for row in data.episodes]  # each condition: practice, trial
        for row in attempts:
            moved = np.linalg.norm(data.actions[data.episode_slice(row), :3], axis=1).sum()
            assert moved > 0.005, (person, row["episode_index"], moved)
