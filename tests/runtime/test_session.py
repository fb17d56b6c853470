"""The shared-autonomy session: watchdog, stop, conditions, recording, clean stop."""

import json

import numpy as np
import pytest

from lilac.data.dataset import load
from lilac.data.validate import validate
from lilac.runtime.policy import Policy
from lilac.runtime.session import Session, SessionError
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
    s = Session(policies, robot=robot, clock=clock)
    s.clock_control = clock
    s.reset("open-drawer", 4, "lilac")
    return s


def instruction(session) -> str:
    return next(e.text for e in session.policy.index.exemplars if e.kind == "instruction")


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
