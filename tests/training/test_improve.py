"""`lilac improve`: use teaches the instruction's own space what was corrected for; lineage is kept."""

import json

import pytest

from benchmarks.improve_rules import SIDEWAYS, correction_demo, fit, handmade_use
from lilac.cli import main
from lilac.data.dataset import load
from lilac.runtime.policy import Policy
from lilac.training.improve import ImproveConfig, improve
from lilac.training.run import read_config


@pytest.fixture(scope="module")
def handmade(tiny_dataset, tmp_path_factory):
    """Use of the tiny run on the drawer (``benchmarks/improve_rules.py``): a sideways motion under a
    correction popped as done, in two completed episodes; the opposite one under a correction then
    undone; and a failed episode."""
    root = tmp_path_factory.mktemp("use") / "use"
    return (root, *handmade_use(load(tiny_dataset), root))


def test_the_instructions_space_moves_towards_the_corrected_motion(tiny_dataset, tiny_run, handmade, encoder, tmp_path):
    root, states, instruction, correction = handmade
    out = tmp_path / "improved"
    summary = improve(tiny_run, [tiny_dataset], [root], out, encoder=encoder, progress=False)
    frames = summary["lineage"]["use_frames"]
    # Two completed episodes of 35 moving frames each, the failed one's up to its last subtask; the
    # undone correction's frames and the still ones are left out.
    assert frames["use_episodes"] == 4 and frames["completed"] == 3
    assert frames["dropped"] == {"after_failure": 20, "wrong_correction": 35, "still": 5 * 3 + 5}
    assert frames["kept"] == 2 * 35 + 15 == frames["kept_corrected"]
    before, after = Policy.load(tiny_run, encoder=encoder), Policy.load(out, encoder=encoder)
    was, now = fit(before, states, instruction, SIDEWAYS), fit(after, states, instruction, SIDEWAYS)
    assert now - was > 0.5 * (1 - was), (was, now)  # it closes at least half of what its space lacked
    # The correction keeps its meaning: its space still makes its own demonstrations' motion.
    shown = correction_demo(load(tiny_dataset), correction)
    assert fit(after, *shown[:1], correction, shown[1]) > fit(before, *shown[:1], correction, shown[1]) - 0.1


def test_improve_records_its_lineage_and_info_shows_it(tiny_dataset, tiny_run, handmade, tmp_path, capsys):
    root = handmade[0]
    out = tmp_path / "next"
    argv = ["improve", "--run", str(tiny_run), "--data", str(tiny_dataset), str(root), "--out", str(out)]
    assert main([*argv, "--epochs", "5", "--json"]) == 0
    lineage = read_config(out)["lineage"]
    assert lineage["generation"] == 1 and lineage["parent"]["run"] == str(tiny_run.resolve())
    assert [d["path"] for d in lineage["training_data"]] == [str(tiny_dataset.resolve())]
    assert [d["path"] for d in lineage["use_data"]] == [str(root.resolve())]
    assert lineage["derived_data"]["fingerprint"] == load(out.parent / "next-use-data").fingerprint()
    assert json.loads(capsys.readouterr().out)["lineage"]["rules"] == {**ImproveConfig().__dict__, "epochs": 5}
    assert main(["info", str(out), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["improved_from"] == str(tiny_run.resolve()) and info["generation"] == 1
    assert info["use_data"] == [str(root.resolve())]
    # A second generation keeps the chain; a folder improve did not make is never replaced.
    again = tmp_path / "again"
    assert (
        main(
            [
                "improve",
                "--run",
                str(out),
                "--data",
                str(tiny_dataset),
                str(root),
                "--out",
                str(again),
                "--epochs",
                "5",
                "--json",
            ]
        )
        == 0
    )
    chain = read_config(again)["lineage"]
    assert chain["generation"] == 2 and chain["parent_lineage"]["parent"]["run"] == str(tiny_run.resolve())
    (tmp_path / "third-use-data").mkdir()
    with pytest.raises(Exception, match="was not made by lilac improve"):
        improve(out, [tiny_dataset], [root], tmp_path / "third", ImproveConfig(epochs=5), progress=False)


def test_a_horizon_teaches_where_the_hand_went_over_the_next_frames():
    """A stair of one-axis motions (a correction along x, then the instruction's space along y)
    becomes the diagonal it made; the gripper's events stay on their own frames."""
    import numpy as np

    from lilac.training.improve import achieved

    actions = np.zeros((4, 7))
    actions[:2, 0], actions[2:, 1], actions[3, 6] = 0.01, 0.01, 1.0
    np.testing.assert_array_equal(achieved(actions, 1), actions)
    two = achieved(actions, 2)
    np.testing.assert_allclose(two[1, :3], [0.005, 0.005, 0.0])
    np.testing.assert_allclose(two[3, :3], [0.0, 0.01, 0.0])  # the last frame has only itself
    np.testing.assert_array_equal(two[:, 6], actions[:, 6])
    np.testing.assert_allclose(achieved(actions, 10)[0, :2], [0.005, 0.005])
    with pytest.raises(ValueError, match="horizon must be at least 1"):
        achieved(actions, 0)
