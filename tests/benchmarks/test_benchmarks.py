"""Every benchmark runs: each script is run as ``python benchmarks/NAME.py ARGS`` runs it (its
``__main__``, its own argument parsing and printing) with tiny sizes, on the tests' tiny dataset and
runs, and must print one JSON object with the keys its readers quote. Speeds are not checked here
(the machine is shared); that the numbers are there and of the right kind is.

The scripts run inside the test process (``runpy``), so they share its loaded encoder weights and
parse cache: as separate processes each would spend its first 15-20 s on the language stack's
start-up. The children a benchmark starts itself (servers, watching pages, workers) are processes
of their own as always."""

from __future__ import annotations

import contextlib
import io
import json
import runpy
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture()
def bench(encoder, monkeypatch, tmp_path):
    """Runs one benchmark script and returns what it printed, parsed; the encoder's cache is shared."""
    monkeypatch.setenv("LILAC_CACHE", str(encoder.path.parents[1]))
    monkeypatch.setenv("MUJOCO_GL", "egl")
    monkeypatch.chdir(tmp_path)

    def run(name: str, *args) -> dict:
        script = ROOT / "benchmarks" / f"{name}.py"
        monkeypatch.setattr(sys, "argv", [str(script), *map(str, args)])
        monkeypatch.setattr(sys, "path", list(sys.path))  # a script may put the repository first
        printed = io.StringIO()
        with contextlib.redirect_stdout(printed):
            runpy.run_path(str(script), run_name="__main__")
        report = json.loads(printed.getvalue())  # the whole output is one JSON object
        assert isinstance(report, dict)
        return report

    return run


def number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def test_world_bench(bench):
    report = bench("world_bench", "--episodes", 1, "--tasks", "open-drawer", "--render-frames", 2)
    for key in ("build_seconds", "reset_ms", "tick_ms_median", "tick_ms_p90", "realtime_factor"):
        assert number(report[key]) and report[key] > 0, key
    assert list(report["tick_ms_median_by_task"]) == ["open-drawer"]
    split = report["tick_split_by_task"]["open-drawer"]
    assert set(split) == {"plan_ms", "physics_ms", "contacts_mean", "constraint_rows_mean", "solver_iterations_mean"}
    assert split["physics_ms"] > 0 and split["solver_iterations_mean"] > 0
    assert report["render_fps_320x240_fast"] > 0 and report["render_fps_320x240_shadows"] > 0


def test_data_bench(bench):
    report = bench("data_bench", "--demos-per-task", 1, "--segments-per-correction", 0, "--workers", 1, "--loads", 1)
    assert report["episodes"] == 5 and report["failed"] == []
    for key in ("generate_seconds", "frames", "load_seconds_median", "megabytes", "frames_per_second"):
        assert number(report[key]) and report[key] > 0, key


def test_language_bench(bench):
    report = bench("language_bench", "--utterances", 4, "--repeats", 1)
    assert report["utterances"] == 4 and report["exemplars"] > 100
    for key in (
        "encoder_load_seconds",
        "index_build_seconds",
        "match_ms_median",
        "match_ms_p90",
        "worst_utterance_median_ms",
        "encode_ms_median_direct",
        "encode_ms_median_transformers",
    ):
        assert number(report[key]) and report[key] > 0, key
    assert report["worst_utterance"] and (report["understood"] == 0 or number(report["worst_understood_median_ms"]))


def test_train_bench(bench, tiny_dataset):
    report = bench("train_bench", "--data", tiny_dataset, "--models", "lilac", "--epochs", 2)
    assert list(report) == ["lilac"]
    assert report["lilac"]["epochs"] == 2 and report["lilac"]["parameters"] > 0
    assert number(report["lilac"]["train_seconds"]) and number(report["lilac"]["val_loss"])


def test_policy_bench(bench, tiny_runs):
    report = bench("policy_bench", "--run", tiny_runs / "lilac", "--ticks", 5)
    for key in ("cached_ms_median", "cached_ms_p99", "naive_ms_median", "naive_ms_p99", "speedup_median"):
        assert number(report[key]) and report[key] > 0, key


def test_study_bench(bench, tiny_dataset, tiny_runs):
    report = bench(
        "study_bench",
        "--data",
        tiny_dataset,
        "--runs",
        tiny_runs,
        "--episodes",
        1,
        "--tasks",
        "open-drawer",
        "--max-seconds",
        1,
        "--workers",
        1,
    )
    assert report["episodes"] == 3  # one scene, three conditions
    assert set(report["robot_ticks_per_condition"]) == {"imitation", "lila", "lilac"}
    assert number(report["wall_seconds"]) and isinstance(report["h1_holds"], bool)


def test_app_bench(bench, tiny_runs):
    report = bench("app_bench", "--runs", tiny_runs, "--clients", 2, "--trials", 1, "--flood-seconds", 0.5, 0.5)
    assert report["clients"]["pages"] == 2
    for phase in ("idle", "clients"):
        assert set(report[phase]["hold"]) == {"last_commanded_ms", "motion_ends_ms", "hold_tick_ms", "at_rest_ms"}
        assert number(report[phase]["tick_period_ms_median"])
    for phase in ("controller_flood", "watcher_flood"):
        assert number(report[phase]["tick_period_ms_median"]) and "hold_tick_ms" in report[phase]


def test_speech_bench(bench, tiny_runs, tmp_path):
    pytest.importorskip("faster_whisper", reason="the speech benchmark needs lilac[speech]")
    report = bench(
        "speech_bench",
        "--runs",
        tiny_runs,
        "--out",
        tmp_path,
        "--clips",
        1,
        "--load-processes",
        1,
        "--heldout-utterances",
        2,
    )
    assert report["heldout"]["all"]["clips"] == 2 and number(report["heldout"]["all"]["word_error_rate"])
    assert number(report["heldout"]["latency_ms_median"])
    for phase in ("idle", "loaded"):
        served = report["served"][phase]
        assert served["clips"] == 1 and number(served["release_to_reply_ms_median"])


def test_robot_bench(bench):
    pytest.importorskip("franky", reason="the robot benchmark needs lilac[franka] (franky-control, franky-sim)")
    report = bench("robot_bench", "--seconds", 1, "--pushes", 1, "--joint-ticks", 4)
    assert report["onsets_measured"] == 1 and number(report["onset_ms_median"])
    assert number(report["loop"]["period_ms_median"]) and number(report["loop"]["jitter_ms_p99"])
    assert report["joint_speed"]["ticks"] == 4 and number(report["joint_speed"]["measured_peak_rad_s"])


def test_drawer_pull(bench, tiny_runs):
    report = bench("drawer_pull", "--run", tiny_runs / "lilac", "--seeds", 1, "--ticks", 3)
    for way in ("key", "best"):
        assert report[way]["scenes"] == 1 and len(report[way]["rows"]) == 1


def test_midtask_eval(bench, tiny_runs):
    report = bench("midtask_eval", "--run", tiny_runs / "lilac", "--split", "tune")
    assert report["items"] == len(report["rows"]) > 0
    assert set(report["by_expectation"]) == {"correction", "new-task", "not-understood"}


def test_person_keys(bench, tiny_runs):
    report = bench("person_keys", "--run", tiny_runs / "lilac")
    for served in ("served", "model's own"):
        assert len(report[served]["cosines"]) == 24 and report[served]["mostly_the_said_way"].endswith("/24")


def test_small_data_bench(bench, tmp_path):
    report = bench("small_data_bench", "--episodes", 3, "--epochs", 2, "--out", tmp_path)
    (row,) = report["results"]
    assert row["episodes"] == 3 and row["epochs"] == 2
    assert number(row["axis_cosine_median"]) and number(row["speed_ratio_median"])


def test_grasp_quality(bench):
    report = bench(
        "grasp_quality",
        "--models",
        "robotblockset_lilac",
        "kitchen_stock",
        "--objects",
        "cube_3cm",
        "--levels",
        "gentle",
        "--shake-seconds",
        0.2,
    )
    row = report["robotblockset_lilac"]["cube_3cm/gentle"]
    assert number(row["max_slip_mm"]) and isinstance(row["dropped"], bool)
    assert "cube_3cm/gentle" in report["kitchen_stock"]  # a row, or why it could not be measured


@pytest.mark.slow
def test_view_bench(bench, tiny_runs):
    pytest.importorskip("playwright")
    report = bench("view_bench", "--runs", tiny_runs, "--seconds", 0.5)
    assert report["scene_bytes_gzipped"] < report["scene_bytes"]
    assert number(report["one_page"]["moving_1366x768"]["fps"]) and number(report["one_page"]["bytes_per_tick"])
    assert number(report["one_fallback_page"]["server_cpu_percent"])
    assert number(report["cpu_ratio_no_page_vs_jpeg_stream"])


def test_improve_rules(bench, tiny_dataset, tiny_runs):
    report = bench(
        "improve_rules", "--data", tiny_dataset, "--run", tiny_runs / "lilac", "--epochs", 2, "--rules", "default"
    )
    assert set(report) == {"before", "default"} and report["default"]["kept"] > 0
    assert all(0 <= row["instruction_fit"] <= 1.0001 for row in report.values())


def test_study_grid(bench, tiny_dataset, tiny_runs, tmp_path):
    from lilac.study.config import StudyConfig
    from lilac.study.results import FAILURES
    from lilac.study.study import run_study

    for training in (1, 2):  # two cells of one data seed; the tiny runs stand in for both trainings
        config = StudyConfig(episodes=1, tasks=("open-drawer",), max_seconds=1.0, workers=1, videos=0, seed=training)
        run_study(tiny_dataset, tmp_path / "grid" / f"study-0-{training}", config, runs=tiny_runs, progress=False)
    report = bench("study_grid", "--root", tmp_path / "grid")
    assert {(c["training_seed"], c["condition"]) for c in report["cells"]} == {
        (t, c) for t in (1, 2) for c in ("imitation", "lila", "lilac")
    }
    lilac = report["spread"]["lilac"]
    assert lilac["cells"] == 2 and lilac["complete"]["min"] <= lilac["complete"]["mean"] <= lilac["complete"]["max"]
    assert set(lilac["lowest_task_complete_per_data_seed"]["0"]) == {"open-drawer"}
    assert all(list(c["failures"]) == list(FAILURES) for c in report["cells"])


def test_operator_realism(bench, tiny_dataset, tiny_runs, tmp_path):
    from lilac.study.config import StudyConfig
    from lilac.study.study import run_study

    config = StudyConfig(
        episodes=1, tasks=("open-drawer",), conditions=("lilac",), max_seconds=1.0, workers=1, videos=0
    )
    run_study(tiny_dataset, tmp_path / "study", config, runs=tiny_runs, progress=False)
    report = bench("operator_realism", "--study", tmp_path / "study", "--workers", 1)
    variants = report["variants"]
    assert list(variants) == ["default", "fit_from_arrows", "choice_temperature", "compound_corrections", "realistic"]
    assert all(v["open-drawer"]["episodes"] == 1 and 0 <= v["pooled"]["complete"] <= 1 for v in variants.values())


def test_improve_fit(bench, tiny_dataset, tiny_runs, encoder, tmp_path):
    from benchmarks.improve_rules import SIDEWAYS, fit, handmade_use
    from lilac.data.dataset import load
    from lilac.runtime.policy import Policy

    states, instruction, _ = handmade_use(load(tiny_dataset), tmp_path / "use")
    run = tiny_runs / "lilac"
    report = bench("improve_fit", "--runs", run, "--use", tmp_path / "use", "--fresh", tiny_dataset)
    drawer = report[str(run)]["open-drawer"]
    # Four use episodes, each moving under its correction from frame 5 on; sideways either way fits alike.
    assert drawer["corrected"]["frames"] == 4 * (len(states) - 5)
    expected = fit(Policy.load(run, encoder=encoder), states[5:], instruction, SIDEWAYS)
    assert drawer["corrected"]["fit"] == pytest.approx(expected, abs=1e-3)
    assert drawer["expert"]["frames"] > 0 and 0 <= drawer["expert"]["fit"] <= 1.0001


def test_where_corrections(bench, tiny_dataset, tiny_runs, tmp_path):
    from lilac.study.config import StudyConfig
    from lilac.study.study import run_study

    config = StudyConfig(
        episodes=1, tasks=("open-drawer",), conditions=("lilac",), max_seconds=3.0, workers=1, videos=0
    )
    run_study(tiny_dataset, tmp_path / "study", config, runs=tiny_runs, progress=False)
    report = bench("where_corrections", "--study", tmp_path / "study", "--workers", 1)
    drawer = report["tasks"]["open-drawer"]
    study = json.loads((tmp_path / "study" / "results.json").read_text())
    assert drawer["complete"] == study["conditions"]["lilac"]["open-drawer"]["complete"]  # the study's episode, again
    said = json.loads((tmp_path / "study" / "episodes.jsonl").read_text())["utterances"]  # after the instruction
    assert sum(p["corrections"] for p in drawer["phases"].values()) == sum(w != "<pop>" for _, w in said)
    assert sum(p["instruction_ticks"] for p in drawer["phases"].values()) > 0
    for p in drawer["phases"].values():
        assert p["low_fit_share"] is None or 0 <= p["low_fit_share"] <= 1
        assert p["turn_share_when_low"] is None or 0 <= p["turn_share_when_low"] <= 1
        assert (
            p["commanded_turn_share_when_a_move_is_wanted"] is None
            or 0 <= p["commanded_turn_share_when_a_move_is_wanted"] <= 1
        )
    corrected = drawer["under_corrections"]
    steps = json.loads((tmp_path / "study" / "episodes.jsonl").read_text())["steps"]
    assert 0 <= corrected["ticks"] + sum(p["instruction_ticks"] for p in drawer["phases"].values()) <= steps
    share = corrected["commanded_turn_share_when_a_move_is_wanted"]
    assert share is None or 0 <= share <= 1
