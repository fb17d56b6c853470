"""The shared-autonomy session: watchdog, stop, conditions, recording, clean stop."""

import json
import threading

import numpy as np
import pytest

from lilac.data.dataset import load
from lilac.data.use import read_use
from lilac.data.validate import validate
from lilac.runtime.policy import Policy
from lilac.runtime.session import Session, SessionConfig, SessionError
from lilac.world.sim import state_names


class Clock:
    def __init__(self):
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


@pytest.fixture()
def session(tiny_runs, encoder, robot):
    policies = {kind: Policy.load(tiny_runs / kind, encoder=encoder) for kind in ("lilac", "lila", "imitation")}
    clock = Clock()
    s = Session(policies, robot=robot, config=SessionConfig(min_episode_frames=1), clock=clock)
    s.clock_control = clock
    s.reset("open-drawer", 4, "lilac")
    return s


def instruction(session) -> str:
    """An instruction for the session's own task (one for another task would switch tasks)."""
    instructions = [e for e in session.policy.index.exemplars if e.kind == "instruction"]
    return next((e.text for e in instructions if e.meaning == session.task), instructions[0].text)


def correction(session) -> str:
    return next(e.text for e in session.policy.index.exemplars if e.kind == "directional")


def steer(session, z, ticks: int) -> float:
    """Hold the stick for ``ticks`` ticks (fresh input each tick); how far the hand moved."""
    start = session.robot.tcp_pose()[0]
    for _ in range(ticks):
        session.set_input(z)
        session.tick()
        session.clock_control.now += 0.1
    return float(np.linalg.norm(session.robot.tcp_pose()[0] - start))


def test_watchdog_holds_the_robot_when_input_goes_stale(session):
    session.say(instruction(session))
    assert steer(session, [1.0, 0.0], 5) > 0.001
    session.set_input([1.0, 0.0])
    session.clock_control.now += 0.31  # no new input for longer than the watchdog allows
    start = session.robot.tcp_pose()[0]
    for _ in range(3):
        session.tick()
    assert session.watchdog_tripped()
    assert np.linalg.norm(session.robot.tcp_pose()[0] - start) < 0.002


def test_stop_holds_until_the_next_utterance_and_nan_is_refused(session):
    session.say(instruction(session))
    assert session.say("stop")["act"] == "stop"
    assert steer(session, [1.0, 0.0], 4) < 0.002
    session.say(correction(session))
    assert steer(session, [1.0, 0.0], 4) > 0.001
    with pytest.raises(SessionError, match="finite"):
        session.set_input([np.nan, 0.0])


def test_conditions_lila_refuses_corrections_and_imitation_acts_alone(session):
    session.reset(condition="lila")
    assert session.policy.instruction is None
    session.say(instruction(session))
    reply = session.say(correction(session))
    assert not reply["accepted"] and "no corrections" in reply["reason"] and session.policy.stack == []
    session.reset(condition="imitation")
    assert session.policy.instruction is not None  # the instruction carries over to the new condition
    assert session.snapshot()["axes"] == []
    assert steer(session, [0.0, 0.0], 5) > 0.0005  # it moves with the stick at rest
    with pytest.raises(SessionError, match="not loaded"):
        session.reset(condition="teleop")
    with pytest.raises(ValueError):
        session.reset(task="make-coffee")


def test_record_mode_writes_a_valid_dataset_episode(session, tmp_path):
    root = tmp_path / "recorded"
    session.start_recording(root)
    session.say(instruction(session))
    steer(session, [0.8, 0.2], 6)
    session.say(correction(session))
    steer(session, [0.5, -0.5], 5)
    session.pop()
    steer(session, [0.0, 1.0], 4)
    session.press_gripper("close")
    steer(session, [0.0, 0.0], 2)
    assert session.stop_recording() == 0
    data = load(root)
    assert validate(root, state_names())["ok"]
    row = data.episodes[0]
    assert row["source"] == "recorded" and row["length"] == 17
    events = data.events(row)
    assert [e["utterance"] for e in events] == [correction(session)] and events[0]["end_frame"] == 10
    origin = json.loads(row["origin"])
    assert len(origin["z"]) == 17 and [s["act"] for s in origin["stack"]] == ["instruction", "correction", "pop"]
    assert origin["condition"] == "lilac" and origin["task"] == "open-drawer"
    assert 1.0 in data.actions[:, 6]  # the gripper press is recorded as an event
    # The stack in force at every frame, and how each stretch of it ended: use data for `lilac improve`.
    stacks = [(s["start"], s["end"], s["stack"], s["closed_by"]) for s in origin["stacks"]]
    assert stacks == [(0, 5, [], "correction"), (6, 10, [correction(session)], "pop"), (11, 16, [], None)]
    assert origin["instruction_exemplar"] == instruction(session) and origin["subtask_frames"] == {}
    use = read_use(row, row["length"])
    assert use.depth.tolist() == [0] * 6 + [1] * 5 + [0] * 6 and use.closed_by[6:11] == ["pop"] * 5


def test_close_holds_and_commits(session, tmp_path):
    session.start_recording(tmp_path / "r")
    session.say(instruction(session))
    steer(session, [1.0, 0.0], 3)
    session.close()
    assert load(tmp_path / "r").episodes[0]["length"] == 3
    assert steer(session, [1.0, 0.0], 3) < 1e-4


def test_recording_labels_the_other_way_and_corrections_already_in_force(session, tmp_path):
    right = next(e for e in session.policy.index.exemplars if e.meaning == "right")
    session.say(instruction(session))
    session.say(right.text)
    session.start_recording(tmp_path / "r")  # a correction is already on the stack
    steer(session, [0.5, 0.0], 3)
    assert session.say("no, the other way")["act"] == "reverse"
    steer(session, [0.5, 0.0], 4)
    session.stop_recording()
    data = load(tmp_path / "r")
    events = data.events(data.episodes[0])
    left = session.policy.stack[-1].text
    assert [(e["utterance"], e["start_frame"], e["end_frame"]) for e in events] == [(right.text, 0, 2), (left, 3, 6)]
    stacks = json.loads(data.episodes[0]["origin"])["stacks"]
    assert [(s["start"], s["end"], s["stack"], s["closed_by"]) for s in stacks] == [
        (0, 2, [right.text], "reverse"),
        (3, 6, [left], None),
    ]


def lock_is_free(session) -> bool:
    """Whether another thread could take the session lock now (the control tick's view)."""
    result = []

    def probe():
        result.append(session.lock.acquire(timeout=0.05))
        if result[0]:
            session.lock.release()

    thread = threading.Thread(target=probe)
    thread.start()
    thread.join()
    return result[0]


def test_input_is_aged_from_its_arrival_not_from_when_it_was_handed_over(session):
    session.say(instruction(session))
    assert steer(session, [1.0, 0.0], 3) > 0.001
    # Input that arrived 0.4 s ago but was read only now (a stalled network loop) is stale.
    session.set_input([1.0, 0.0], seq=7, arrived=session.clock_control.now - 0.4)
    start = session.robot.tcp_pose()[0]
    session.tick()
    assert session.watchdog_tripped() and not session.motion_log[-1][1]  # no motion commanded
    assert np.linalg.norm(session.robot.tcp_pose()[0] - start) < 0.001  # only the last motion settling
    assert session.snapshot()["applied_input"] != 7
    session.set_input([1.0, 0.0])
    session.release_input()  # its page left: the robot holds at once
    session.tick()
    assert session.watchdog_tripped() and not session.motion_log[-1][1]


def test_stop_and_the_watchdog_hold_the_gripper_too(session):
    session.say(instruction(session))
    opening = session.robot.gripper_opening()
    session.say("stop")
    session.set_input([0.0, 0.0])
    session.press_gripper("close")
    for _ in range(5):
        session.tick()
    assert abs(session.robot.gripper_opening() - opening) < 1e-4, "a close ran while stopped"
    assert session.messages[-1] == "gripper press dropped: the robot is holding (stopped)"
    session.say(correction(session))  # resumes; the press made while stopped was dropped, not kept
    steer(session, [0.0, 0.0], 5)
    assert abs(session.robot.gripper_opening() - opening) < 1e-4
    session.clock_control.now += 1.0  # input stale
    session.press_gripper("close")
    q_before = session.robot.state()[:7].copy()
    for _ in range(5):
        session.tick()
    assert abs(session.robot.gripper_opening() - opening) < 1e-4, "a close ran under the watchdog"
    assert session.messages[-1].endswith("(no fresh stick input: press again)"), session.messages[-1]
    assert np.abs(session.robot.state()[:7] - q_before).max() < 1e-3
    assert not any(commanded for _, commanded, _ in list(session.motion_log)[-5:])
    session.set_input([0.0, 0.0])
    session.press_gripper("close")
    steer(session, [0.0, 0.0], 8)
    assert session.robot.gripper_opening() < opening - 0.01, "with fresh input the gripper closes"


def test_the_stack_is_limited_with_a_clear_reason(tiny_runs, encoder, robot):
    policies = {"lilac": Policy.load(tiny_runs / "lilac", encoder=encoder)}
    session = Session(policies, robot=robot, config=SessionConfig(max_stack=4))
    session.reset("open-drawer", 1)
    session.say(instruction(session))
    for _ in range(4):
        assert session.say(correction(session))["accepted"]
    reply = session.say(correction(session))
    assert not reply["accepted"] and "stack is full (4 corrections)" in reply["reason"]
    assert len(session.snapshot()["stack"]) == 4
    session.pop()
    assert session.say(correction(session))["accepted"]


def test_slow_work_runs_outside_the_lock(session, tmp_path, monkeypatch):
    from lilac.data import recorder as recorder_module
    from lilac.runtime import recording as recording_module

    seen = {}
    session.say(instruction(session))
    index = session.policies["lila"].index
    real_match, real_open, real_commit = index.match, recorder_module.Recorder.open, recording_module.Finished.commit

    def match(text, **kwargs):
        seen["match"] = lock_is_free(session)
        return real_match(text, **kwargs)

    def open_(*args, **kwargs):
        seen["open"] = lock_is_free(session)
        return real_open(*args, **kwargs)

    def commit(self):
        seen["commit"] = lock_is_free(session)
        return real_commit(self)

    monkeypatch.setattr(index, "match", match)
    monkeypatch.setattr(recorder_module.Recorder, "open", open_)
    monkeypatch.setattr(recording_module.Finished, "commit", commit)
    session.reset(condition="lila")  # re-matches the carried instruction with LILA's words
    assert session.policy.instruction is not None and session.snapshot()["instruction_carried"]
    session.start_recording(tmp_path / "r")
    session.say(instruction(session))
    steer(session, [1.0, 0.0], 3)
    session.reset()  # commits the episode
    assert seen == {"match": True, "open": True, "commit": True}
    assert load(tmp_path / "r").episodes[0]["length"] == 3


def test_record_mode_limits_short_episodes_and_disk_space(tiny_runs, encoder, robot, tmp_path):
    policies = {"lilac": Policy.load(tiny_runs / "lilac", encoder=encoder)}
    clock = Clock()
    session = Session(policies, robot=robot, config=SessionConfig(min_episode_frames=5), clock=clock)
    session.clock_control = clock
    session.reset("open-drawer", 2)
    session.say(instruction(session))
    session.start_recording(tmp_path / "r")
    steer(session, [1.0, 0.0], 3)
    session.reset()  # a 3-frame episode: not saved
    session.say(instruction(session))
    steer(session, [1.0, 0.0], 6)
    assert session.stop_recording() == 0
    assert [e["length"] for e in load(tmp_path / "r").episodes] == [6]
    assert any("3 frames, under the 5-frame minimum" in m for m in session.messages)

    full = Session(policies, robot=robot, config=SessionConfig(min_free_mb=1e12), clock=clock)
    with pytest.raises(SessionError, match="not recording: .* MB free on the record disk, under the"):
        full.start_recording(tmp_path / "r2")
    assert not (tmp_path / "r2").exists()
    # Space running out while recording: the episode is saved, then recording stops, saying why.
    session.start_recording(tmp_path / "r")
    session.config = SessionConfig(min_episode_frames=1, min_free_mb=1e12)
    session.say(instruction(session))
    steer(session, [1.0, 0.0], 2)
    session.reset()
    assert session.snapshot()["recording"] is False
    assert any(m.startswith("recording stopped:") for m in session.messages)
    assert len(load(tmp_path / "r").episodes) == 2


def test_an_instruction_selects_its_task(session):
    session.reset("clean-trash", 4, "lilac")
    drawer = next(e.text for e in session.policy.index.exemplars if e.meaning == "open-drawer")
    session.say(drawer)
    assert session.task == "open-drawer" and session.snapshot()["task"] == "open-drawer"
    assert set(session.subtasks) == {"reach", "grasp", "transfer", "complete"}


def test_record_mode_pauses_an_unattended_episode_and_goes_on_with_it(session, tmp_path):
    session.start_recording(tmp_path / "r")
    session.say(instruction(session))
    session.say(correction(session))
    steer(session, [1.0, 0.0], 4)
    for _ in range(70):  # 7 s with no input: the page froze
        session.tick()
        session.clock_control.now += 0.1
    assert "no input for 5 s: recording paused until input is back" in session.messages
    assert not any("inf" in m for m in session.messages)
    steer(session, [1.0, 0.0], 3)  # the person is back: the same episode, the correction still in force
    assert "input is back: recording again" in session.messages
    assert session.stop_recording() == 0
    data = load(tmp_path / "r")
    (row,) = data.episodes
    held = round((session.config.watchdog_seconds + session.config.record_idle_seconds) * 10)
    assert abs(row["length"] - (4 + held + 3)) <= 2  # the held seconds before the pause, not the still robot after
    (event,) = data.events(row)
    assert event["utterance"] == correction(session) and event["end_frame"] == row["length"] - 1


def test_two_runs_of_one_kind_are_served_side_by_side(tiny_runs, encoder, robot, tmp_path):
    from lilac.runtime.conditions import condition_name

    first = Policy.load(tiny_runs / "lilac", encoder=encoder)
    second = Policy.load(tiny_runs / "lilac", encoder=encoder)
    assert condition_name("lilac", tmp_path / "runs-seed2" / "lilac", {}) == "lilac"
    assert condition_name("lilac", tmp_path / "runs-seed2" / "lilac", {"lilac": first}) == "lilac-runs-seed2"
    assert condition_name("lilac", tmp_path / "lilac-b", {"lilac": first}) == "lilac-b"
    with pytest.raises(ValueError, match="another name"):
        condition_name("lilac", tmp_path / "lilac-b", {"lilac": first, "lilac-b": first})
    s = Session({"lilac": first, "lilac-seed2": second}, robot=robot, config=SessionConfig(min_episode_frames=1))
    s.reset("open-drawer", 4, "lilac-seed2")
    assert s.policy is second
    s.say(instruction(s))
    assert s.say(correction(s))["accepted"]
    with pytest.raises(SessionError, match="model kind and a label"):
        Session({"lilac seed": first}, robot=robot)


def test_a_lila_condition_refuses_corrections(tiny_runs, encoder, robot):
    lila = Policy.load(tiny_runs / "lila", encoder=encoder)
    s = Session({"lila": lila}, robot=robot)
    s.reset("open-drawer", 4, "lila")
    s.say(instruction(s))
    reply = s.say(correction(s))
    assert not reply["accepted"] and "takes no corrections" in reply["reason"] and not lila.stack


def test_record_mode_starts_a_new_episode_at_another_instruction(session, tmp_path):
    session.start_recording(tmp_path / "r")
    drawer = instruction(session)
    trash = next(e.text for e in session.policy.index.exemplars if e.meaning == "clean-trash")
    session.say(drawer)
    steer(session, [1.0, 0.0], 4)
    assert session.say(trash)["act"] == "instruction"  # another task: the drawer's episode ends here
    steer(session, [0.0, 1.0], 5)
    assert session.stop_recording() == 1
    data = load(tmp_path / "r")
    assert [(row["task"], row["length"]) for row in data.episodes] == [(drawer, 4), (trash, 5)]
    origins = [json.loads(row["origin"]) for row in data.episodes]
    assert [o["task"] for o in origins] == ["open-drawer", "clean-trash"]
    assert origins[1]["stack"][0] == {"frame": 0, "act": "instruction", "utterance": trash}
    assert validate(tmp_path / "r", state_names())["ok"]
