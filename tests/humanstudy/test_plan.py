"""The plan: balanced condition orders, tasks used equally often, scenes held out from the training data."""

import itertools
import json
import shutil
from collections import Counter

import pytest

from lilac.humanstudy.design import williams_rows
from lilac.humanstudy.plan import (
    PlanConfig,
    PlanError,
    balance,
    load_plan,
    make_plan,
    markdown,
    training_scenes,
    write_plan,
)
from lilac.world.tasks import TASKS


def within_one(counts) -> bool:
    counts = list(counts)
    return max(counts) - min(counts) <= 1


@pytest.mark.parametrize("n", [6, 12, 7])
def test_orders_tasks_and_scenes_are_balanced(tiny_dataset, n):
    plan = make_plan(PlanConfig(participants=n, seed=5), tiny_dataset)
    stats = balance(plan)
    orders = Counter(tuple(p.order) for p in plan.participants)
    every_order = list(itertools.permutations(plan.config.conditions))
    if n % 6 == 0:  # each of the 6 orders equally often
        assert set(orders) == set(every_order) and set(orders.values()) == {n // 6}
    else:  # a balanced Latin square in turn: positions and carry-over within one
        assert within_one(orders[o] for o in every_order)
    for condition, at in stats["positions"].items():
        assert within_one(at) and sum(at) == n, (condition, at)
    assert within_one(
        stats["follows"].get(f"{a} > {b}", 0) for a, b in itertools.permutations(plan.config.conditions, 2)
    )
    assert within_one(stats["tasks"].values()) and sum(stats["tasks"].values()) == 3 * n

    used, _ = training_scenes(tiny_dataset)
    trial_scenes = []
    for p in plan.participants:
        assert len(set(p.tasks)) == 3 and set(p.order) == set(plan.config.conditions)
        assert set(p.trial_seeds) == set(p.tasks) and all(len(s) == 2 for s in p.trial_seeds.values())
        assert {q["task"] for q in p.practice.values()} == set(p.tasks)  # each condition practises on its own task
        trial_scenes += [(t, s) for t, seeds in p.trial_seeds.items() for s in seeds]
        trial_scenes += [(q["task"], q["seed"]) for q in p.practice.values()]
    trial_scenes += list(plan.video_seeds.items())
    seeds = [s for _, s in trial_scenes]
    assert not set(seeds) & used, "a study scene is in the training data"
    assert len(set(trial_scenes)) == len(trial_scenes), "two episodes of the plan share a scene"


@pytest.mark.parametrize(
    ("n", "seed", "per_participant"), [(6, 0, 3), (7, 3, 3), (12, 5, 3), (12, 11, 3), (9, 2, 2), (10, 4, 5)]
)
def test_the_first_task_every_position_and_each_conditions_practice_are_balanced(
    tiny_dataset, n, seed, per_participant
):
    plan = make_plan(PlanConfig(participants=n, seed=seed, tasks_per_participant=per_participant), tiny_dataset)
    stats = balance(plan)
    assert within_one(stats["first_task"].values()) and sum(stats["first_task"].values()) == n
    for position in range(per_participant):  # the task done first, second, ...: each task equally often
        assert within_one(sum(p.tasks[position] == t for p in plan.participants) for t in TASKS)
    for condition, per_task in stats["practice"].items():  # each condition practises on each task equally often
        assert within_one(per_task[t] for t in TASKS) and sum(per_task.values()) == n, (condition, per_task)
    for p in plan.participants:  # a participant's practices on different tasks while there are enough
        assert len({q["task"] for q in p.practice.values()}) == min(per_participant, 3)
    for prefix in range(1, n + 1):  # a dropout costs little: the first task is balanced in every prefix
        assert within_one(sum(p.tasks[0] == t for p in plan.participants[:prefix]) for t in TASKS)
    text = markdown(plan)
    assert "first task: " in text and "practice of lilac: " in text and "names participants see: " in text


def test_a_practice_task_of_its_own_and_the_neutral_labels(tiny_dataset):
    config = PlanConfig(participants=4, tasks=TASKS[:4], practice_task="water-plant", tasks_per_participant=2)
    plan = make_plan(config, tiny_dataset)
    assert {q["task"] for p in plan.participants for q in p.practice.values()} == {"water-plant"}
    assert "water-plant" in plan.video_seeds and "water-plant" in plan.video_tasks
    seeds = [q["seed"] for p in plan.participants for q in p.practice.values()]
    assert len(set(seeds)) == len(seeds) == 12  # each practice episode its own scene
    assert sorted(plan.labels.values()) == ["Method A", "Method B", "Method C"]
    assert set(plan.labels) == set(plan.config.conditions)
    others = {tuple(make_plan(PlanConfig(participants=1, seed=s), tiny_dataset).labels.items()) for s in range(8)}
    assert len(others) > 1  # the seed draws which letter names which condition
    with pytest.raises(PlanError, match="is one of --tasks"):
        make_plan(PlanConfig(participants=2, practice_task="open-drawer"), tiny_dataset)


def test_the_same_seed_gives_the_same_plan_and_another_seed_another(tiny_dataset):
    a = make_plan(PlanConfig(participants=7, seed=1), tiny_dataset).as_dict()
    b = make_plan(PlanConfig(participants=7, seed=1), tiny_dataset).as_dict()
    c = make_plan(PlanConfig(participants=7, seed=2), tiny_dataset).as_dict()
    assert a == b and a["participants"] != c["participants"]


def test_williams_rows_balance_positions_and_carry_over():
    for k in (2, 3, 4, 5):
        rows = williams_rows(k)
        assert len(rows) == (k if k % 2 == 0 else 2 * k)
        for square in (rows[i : i + k] for i in range(0, len(rows), k)):
            assert all(sorted(column) == list(range(k)) for column in zip(*square, strict=True))
        pairs = Counter(pair for row in rows for pair in itertools.pairwise(row))
        assert len(set(pairs.values())) == 1 and len(pairs) == k * (k - 1)


def test_plan_is_written_with_config_and_materials_and_never_overwritten(tiny_dataset, tmp_path):
    plan = make_plan(PlanConfig(participants=2, tasks_per_participant=2, conditions=("lila", "lilac")), tiny_dataset)
    write_plan(plan, tmp_path / "study")
    root = tmp_path / "study"
    assert json.loads((root / "plan_config.json").read_text())["participants"] == 2
    assert (root / "materials" / "survey.toml").exists() and (root / "materials" / "conditions" / "lila.md").exists()
    assert not (root / "materials" / "conditions" / "imitation.md").exists()
    assert load_plan(root).as_dict() == plan.as_dict()
    with pytest.raises(PlanError, match="already holds a plan"):
        write_plan(plan, root)
    assert [p.id for p in plan.participants] == ["P01", "P02"]


def test_a_second_run_of_a_kind_is_a_condition_of_its_own(tiny_dataset, tiny_runs, tmp_path):
    """lilac and lilac-d3: the plan takes the name serve gives a second LILAC run (its folder), and
    the new condition's description starts as its kind's."""
    from lilac.commands.human_study import _check_runs

    config = PlanConfig(participants=2, tasks_per_participant=1, conditions=("lilac", "lilac-d3"))
    plan = make_plan(config, tiny_dataset)
    write_plan(plan, tmp_path / "study")
    described = tmp_path / "study" / "materials" / "conditions"
    assert (described / "lilac-d3.md").read_text() == (described / "lilac.md").read_text()
    second = tmp_path / "d3" / "lilac"
    shutil.copytree(tiny_runs / "lilac", second)
    _check_runs((tiny_runs / "lilac", second), plan)
    with pytest.raises(ValueError, match="the plan's conditions are lilac, lilac-d3; the runs are lilac, lilac-"):
        _check_runs((second, tiny_runs / "lilac"), plan)  # served first, d3/lilac is the plain lilac


@pytest.mark.parametrize(
    ("config", "message"),
    [
        ({"tasks": ("fly",)}, "unknown task 'fly'"),
        ({"conditions": ("lilac",)}, "at least two conditions"),
        ({"conditions": ("lilac", "teleop")}, "unknown condition 'teleop'"),
        ({"conditions": ("lilac", "lilac d3")}, "unknown condition 'lilac d3'; .* a kind and a label"),
        ({"participants": 0}, "--participants must be 1 to 999"),
        ({"tasks_per_participant": 6}, "--tasks-per-participant must be 1 to 5"),
        ({"trial_seconds": float("nan")}, "--trial-seconds must be 1 to 3600"),
    ],
)
def test_bad_plans_are_refused_in_one_line(tiny_dataset, config, message):
    with pytest.raises(PlanError, match=message):
        make_plan(PlanConfig(**config), tiny_dataset)


def test_a_plan_needs_the_training_data_and_a_broken_plan_file_is_named(tiny_dataset, tmp_path):
    with pytest.raises(FileNotFoundError, match="hold its scenes out"):
        make_plan(PlanConfig(), tmp_path / "nothing")
    write_plan(make_plan(PlanConfig(participants=1, tasks=TASKS[:3]), tiny_dataset), tmp_path / "s")
    (tmp_path / "s" / "plan.json").write_text('{"config": {}}')
    with pytest.raises(PlanError, match="a plan of version 1, this lilac reads version 2"):
        load_plan(tmp_path / "s")
    (tmp_path / "s" / "plan.json").write_text('{"version": 2, "config": {}}')
    with pytest.raises(PlanError, match="not a plan this version can read"):
        load_plan(tmp_path / "s")


def test_every_command_names_the_study_by_study_and_the_old_spellings_still_work(tiny_dataset, tmp_path, capsys):
    from lilac.cli import main

    common = ["--data", str(tiny_dataset), "--participants", "2", "--tasks-per-participant", "1"]
    assert main(["human-study", "plan", "--study", str(tmp_path / "a"), *common]) == 0
    assert main(["human-study", "plan", "--out", str(tmp_path / "b"), *common]) == 0  # the old spelling
    text = capsys.readouterr().out
    assert (
        "first task: " in text and (tmp_path / "a" / "plan.json").exists() and (tmp_path / "b" / "plan.json").exists()
    )
    for command in ("validate", "analyze", "export"):
        assert main(["human-study", command, "--study", str(tmp_path / "a")]) in (0, 2)
    assert "no participant has a log yet" in capsys.readouterr().err  # analyze and export: nothing to read yet
    assert main(["human-study", "serve", "--plan", str(tmp_path / "nowhere"), "--run"]) == 2  # --plan: an alias
    assert "no plan.json" in capsys.readouterr().err
