"""The ``lilac`` console script, run as a user would run it."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import imageio.v2 as imageio
import numpy as np
import pytest

LILAC = [sys.executable, "-m", "lilac.cli"]


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([*LILAC, *args], capture_output=True, text=True, timeout=600)


def test_world_check_prints_one_json_object():
    proc = run("world", "check", "--task", "open-drawer", "--episodes", "1", "--workers", "1", "--json")
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    row = report["tasks"]["open-drawer"]
    assert row["episodes"] == 1 and row["complete"] == 1.0 and row["mean_steps"] > 10
    assert 0 < report["tick_ms_median"] < 1000


def test_world_render_writes_a_video(tmp_path: Path):
    out = tmp_path / "drawer.gif"
    proc = run(
        *("world", "render", "--task", "open-drawer", "--seed", "2", "--out", str(out)),
        *("--width", "96", "--height", "72", "--json"),
    )
    assert proc.returncode == 0, proc.stderr
    frames = imageio.mimread(out)
    assert len(frames) > 20 and frames[0].shape[:2] == (72, 96)
    assert json.loads(proc.stdout)["subtasks"]["complete"]


def test_bad_input_gets_one_line_and_exit_2(tmp_path: Path):
    proc = run("world", "check", "--task", "fly", "--episodes", "1")
    assert proc.returncode == 2 and proc.stderr.strip().count("\n") == 0 and "unknown task 'fly'" in proc.stderr
    proc = run("world", "render", "--out", str(tmp_path / "video.avi"))
    assert proc.returncode == 2 and ".mp4 or .gif" in proc.stderr
    proc = run("nonsense")
    assert proc.returncode == 2 and "unknown command 'nonsense'" in proc.stderr


def test_a_flag_of_several_values_given_twice_is_refused_not_cut_to_its_last(tmp_path: Path):
    """``--run A --run B`` would serve B alone; so would ``--tasks``, nested under a config too."""
    for argv in (
        ("serve", "--run", "out/a", "--run", "out/b"),
        ("human-study", "plan", "--study", str(tmp_path / "s"), "--tasks", "open-drawer", "--tasks=water-plant"),
    ):
        proc = run(*argv)
        flag = argv[-2] if argv[-2].startswith("--") else "--tasks"
        assert proc.returncode == 2 and proc.stderr.strip().count("\n") == 0, proc.stderr
        assert f"{flag} is given twice" in proc.stderr and f"({flag} A B)" in proc.stderr
    assert not (tmp_path / "s").exists()


def test_commands_groups_and_help_exit_as_a_shell_expects():
    proc = run("trian")
    assert (
        proc.returncode == 2 and proc.stderr.strip() == "lilac: unknown command 'trian' (did you mean `lilac train`?)"
    )
    proc = run("data", "valdiate")
    assert proc.returncode == 2 and "did you mean `lilac data validate`" in proc.stderr
    proc = run()
    assert proc.returncode == 2 and "usage: lilac" in proc.stderr  # no command to run
    proc = run("world", "--help")
    assert proc.returncode == 0 and "lilac world render" in proc.stdout and "lilac train " not in proc.stdout
    assert run("--help").returncode == 0


def test_output_cut_short_by_its_reader_is_not_a_traceback():
    with subprocess.Popen([*LILAC, "--help"], stdout=subprocess.PIPE, stderr=subprocess.PIPE) as proc:
        proc.stdout.close()  # like `| head` that has already gone
        err = proc.stderr.read().decode()
        assert proc.wait(timeout=120) == 141 and "Traceback" not in err


def test_data_validate_and_info(tiny_dataset, tmp_path: Path):
    proc = run("data", "validate", str(tiny_dataset), "--json")
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["ok"]
    proc = run("data", "validate", "--data", str(tiny_dataset))  # the flag every other command takes
    assert proc.returncode == 0 and proc.stdout.strip().endswith("frames") and "{" not in proc.stdout
    plot = tmp_path / "paths.png"
    proc = run("data", "info", str(tiny_dataset), "--plot", str(plot), "--json")
    assert proc.returncode == 0, proc.stderr
    info = json.loads(proc.stdout)
    assert set(info["per_task"]) == {"clean-trash", "transfer-pen", "open-drawer", "insert-book", "water-plant"}
    assert plot.stat().st_size > 10_000
    assert not (tiny_dataset / "meta" / "ee_paths.png").exists()  # looking never writes into the dataset


def test_data_commands_refuse_bad_paths(tmp_path: Path):
    proc = run("data", "validate", str(tmp_path / "nowhere"), "--json")
    assert proc.returncode == 2 and "no such directory" in proc.stderr
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "file.txt").write_text("x")
    proc = run("data", "generate", "--out", str(tmp_path / "junk"))
    assert proc.returncode == 2 and "not empty" in proc.stderr
    proc = run("data", "validate", str(tmp_path / "junk"), "--json")
    assert proc.returncode == 1 and "not a dataset" in json.loads(proc.stdout)["problems"][0]


def test_language_label_and_match(tiny_dataset):
    proc = run("language", "label", "--json", "no, the blue!", "move the robot left", "never mind", "")
    assert proc.returncode == 0, proc.stderr
    labels = json.loads(proc.stdout)["labels"]
    assert [(r["alpha"], r["act"]) for r in labels] == [
        (1.0, "correction"),
        (0.0, "correction"),
        (None, "undo"),
        (None, "none"),
    ]
    proc = run("language", "match", "--data", str(tiny_dataset), "--json", "what time is it")
    assert proc.returncode == 0, proc.stderr
    (match,) = json.loads(proc.stdout)["matches"]
    assert not match["accepted"] and len(match["suggestions"]) == 3
    proc = run("language", "label", "--backend", "llm", "--base-url", "http://127.0.0.1:9/v1", "left")
    assert proc.returncode == 2 and "cannot reach the labeling server" in proc.stderr


def test_language_match_names_what_is_not_on_the_desk(tiny_dataset, tmp_path: Path):
    proc = run("language", "match", "--data", str(tiny_dataset), "--json", "put the banana in the bin")
    assert proc.returncode == 0, proc.stderr
    (match,) = json.loads(proc.stdout)["matches"]
    assert not match["accepted"] and "I don't see a banana here" in match["reason"]
    proc = run("language", "eval", "--data", str(tmp_path / "missing"))
    assert proc.returncode == 2 and proc.stderr.strip().count("\n") == 0 and "no such dataset" in proc.stderr


@pytest.mark.slow
def test_language_eval_reports_the_splits_as_text_and_json(tiny_dataset):
    proc = run("language", "eval", "--data", str(tiny_dataset), "--split", "test", "--threshold", "0.6")
    assert proc.returncode == 0, proc.stderr
    assert "threshold 0.60" in proc.stdout and "out-of-scene false accepts" in proc.stdout
    assert "threshold sweep (test)" in proc.stdout
    proc = run("language", "eval", "--data", str(tiny_dataset), "--split", "tune", "--json")
    report = json.loads(proc.stdout)
    assert set(report) == {"exemplars", "threshold", "tune"} and len(report["tune"]["sweep"]) >= 5


def test_world_render_rolls_out_a_trained_run_with_the_simulated_operator(tiny_runs, tmp_path: Path):
    out = tmp_path / "lilac.gif"
    proc = run(
        *("world", "render", "--run", str(tiny_runs / "lilac"), "--task", "open-drawer", "--seed", "1"),
        *("--max-seconds", "1.5", "--out", str(out), "--width", "96", "--height", "72", "--json"),
    )
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert report["by"].startswith("lilac run") and report["steps"] == 15 and set(report["subtasks"]) >= {"reach"}
    assert len(imageio.mimread(out)) == 15 and None not in report.values()


@pytest.mark.skipif(shutil.which("espeak-ng") is None, reason="espeak-ng is not installed")
def test_language_transcribe_and_eval_speech_on_generated_clips(tiny_dataset, tmp_path: Path):
    pytest.importorskip("faster_whisper")
    from lilac.language.speech.audio import RATE, wav_bytes
    from lilac.language.speech.synth import speak

    (tmp_path / "drawer.wav").write_bytes(wav_bytes(speak("open the drawer")))
    (tmp_path / "quiet.wav").write_bytes(wav_bytes(np.zeros(RATE, np.float32)))
    (tmp_path / "broken.wav").write_bytes(b"RIFF\x00\x00\x00\x00WAVEnot audio at all")
    proc = run(
        "language", "transcribe", *(str(tmp_path / f) for f in ("drawer.wav", "quiet.wav", "broken.wav")), "--json"
    )
    assert proc.returncode == 0, proc.stderr
    drawer, quiet, broken = json.loads(proc.stdout)["transcripts"]
    assert "drawer" in drawer["text"].lower() and drawer["understood"]["act"] == "instruction"
    assert quiet["text"] == "" and "heard nothing" in quiet["reason"]
    assert broken["text"] == "" and "does not decode" in broken["reason"]
    proc = run("language", "transcribe", str(tmp_path / "missing.wav"))
    assert proc.returncode == 2 and "missing.wav: no such file" in proc.stderr and proc.stderr.count("\n") == 1

    speech_dir = tmp_path / "speech"
    proc = run("language", "eval", "--data", str(tiny_dataset), "--speech", "--split", "test", "--limit", "3",
               "--speech-dir", str(speech_dir), "--json")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)["test"]
    assert report["all"]["clips"] == 3 and 0 <= report["all"]["word_error_rate"] and report["latency_ms_p90"] > 0
    assert len(list(speech_dir.glob("test/*.wav"))) == 3  # only the clips evaluated were spoken
