"""Scripted experts complete every task, and recover when the episode is disturbed."""

import numpy as np
import pytest

from lilac.world.controller import GRIPPER_OPEN_CMD
from lilac.world.experts import make_expert
from lilac.world.rollout import run_expert_episode, scene_seed
from lilac.world.rotations import rotvec_between
from lilac.world.tasks import TASKS, SubtaskTracker, holds


@pytest.mark.parametrize("task", TASKS)
def test_expert_completes_task(sim, task):
    result = run_expert_episode(sim, task, scene_seed(0, task, 0))
    assert result.subtasks == {"reach": True, "grasp": True, "transfer": True, "complete": True}, result


def test_expert_variation_comes_from_its_seed(sim):
    paths = []
    for seed in (1, 1, 2):
        sim.reset(100)
        expert = make_expert("clean-trash", seed=seed)
        paths.append(np.array([expert.act(sim) for _ in range(1)] + [sim.step(expert.act(sim)) and expert.act(sim)]))
    np.testing.assert_array_equal(paths[0], paths[1])
    assert np.abs(paths[0] - paths[2]).max() > 0


def _run(sim, expert, tracker, ticks, disturb=None):
    for t in range(ticks):
        action = expert.act(sim)
        if disturb is not None:
            action = disturb(t, action)
        sim.step(action)
        if tracker.update(sim)["complete"]:
            return True
    return False


def test_clean_trash_expert_regrasps_a_dropped_ball(sim):
    sim.reset(scene_seed(0, "clean-trash", 3))
    expert, tracker = make_expert("clean-trash", seed=3), SubtaskTracker("clean-trash")
    for _ in range(200):
        sim.step(expert.act(sim))
        if expert.phase == "carry" and sim.tcp_pose()[0][2] > 0.15:
            break
    assert expert.phase == "carry"
    for _ in range(6):  # someone opens the hand mid-carry: the ball drops
        sim.step(np.concatenate([np.zeros(6), [GRIPPER_OPEN_CMD]]))
    assert not tracker.update(sim)["complete"]
    assert _run(sim, expert, tracker, 500)


def test_open_drawer_expert_recovers_from_shoves(sim):
    sim.reset(scene_seed(0, "open-drawer", 4))
    expert, tracker = make_expert("open-drawer", seed=4), SubtaskTracker("open-drawer")
    rng = np.random.default_rng(0)

    def shove(t, action):
        if 20 <= t < 30:  # ten ticks of someone pushing the arm around
            return np.concatenate([rng.uniform(-0.03, 0.03, 3), rng.uniform(-0.08, 0.08, 3), [0.0]])
        return action

    assert _run(sim, expert, tracker, 500, disturb=shove)


def test_a_finger_landing_on_the_cups_rim_backs_the_hand_off_to_come_in_again(sim, monkeypatch):
    """Scene 497781722: the noise has the hand 1.4 cm off the cup's axis as it comes down, and a
    fingertip lands on the rim and holds there. Pressing on, the hand never gets round the cup."""
    from lilac.world.experts.base import Expert

    def attempt() -> tuple[dict, set[str]]:
        sim.reset(497781722)
        expert, tracker, phases = make_expert("water-plant", seed=497781722), SubtaskTracker("water-plant"), set()
        _run(sim, expert, tracker, 250, disturb=lambda t, action: phases.add(expert.phase) or action)
        return tracker.update(sim), phases

    subtasks, phases = attempt()
    assert subtasks["complete"] and "re-aim" in phases
    monkeypatch.setattr(Expert, "_landed_on", staticmethod(lambda sim, body: False))
    subtasks, phases = attempt()
    assert not subtasks["grasp"] and "re-aim" not in phases


def test_a_persons_expert_lines_up_beside_the_book_instead_of_rising_past_its_spine(sim):
    """Off the approach line with the fingers at the spine, rising (the demonstrator's way back to
    the point above) lifts the book with the lower finger; a person lines up where the hand is."""
    from lilac.world.experts import ExpertConfig
    from lilac.world.tasks import book_axes, grasp_point

    sim.reset(scene_seed(0, "insert-book", 2))
    person = make_expert("insert-book", seed=2, config=ExpertConfig(approach_cone=0.5, line_up_beside=True))
    for _ in range(300):  # head for the spine until the hand is 1-2 cm before it
        sim.step(person.act(sim))
        along = float(np.dot(grasp_point(sim, "insert-book") - sim.tcp_pose()[0], book_axes(sim)[0]))
        if person.phase == "approach" and along < 0.02:
            break
    assert person.phase == "approach" and along < 0.02
    for _ in range(3):  # a hand that slips 3 cm along the spine, off the line
        sim.step(np.array([0.01, 0, 0, 0, 0, 0, 0.0]))
    shelf_height, snapshot = sim.position("book")[2], sim.snapshot()

    demonstrator = make_expert("insert-book", seed=2, config=ExpertConfig(noise=0.0))
    demonstrator.act(sim)
    assert demonstrator.phase == "pregrasp" and demonstrator.act(sim)[2] > 0.005  # it would rise
    sim.restore(snapshot)
    for _ in range(150):
        action = person.act(sim)
        assert person.phase != "pregrasp"  # lining up or backing out, never the climb back above
        sim.step(action)
        if holds(sim, "book"):
            break
        assert abs(sim.position("book")[2] - shelf_height) < 0.005  # the book stays on its shelf
    assert holds(sim, "book")


def test_a_pinched_book_does_not_turn_in_the_grip_while_the_hand_holds_still(sim):
    """Friction holds: a person lines the book up for seconds, and it must not creep round in the
    pinch meanwhile (with the solver's default friction impedance it turned 3.9 degrees in 6 s)."""
    sim.reset(scene_seed(0, "insert-book", 0))
    expert = make_expert("insert-book", seed=0)
    for _ in range(400):  # grasp, lift and stand the book up, to where the line-up starts
        action = expert.act(sim)
        if expert.phase == "line up":
            break
        sim.step(action)
    assert expert.phase == "line up" and holds(sim, "book")
    before = sim.rotation("book").copy()
    for _ in range(60):
        sim.step(np.zeros(7))
    turned = np.degrees(np.linalg.norm(rotvec_between(before, sim.rotation("book"))))
    assert holds(sim, "book") and turned < 1.5, f"the book turned {turned:.2f} degrees in the pinch"


def test_water_plant_expert_rocks_the_cup_when_the_marbles_stay_in(sim, monkeypatch):
    """Scene 2511254575: tipped to full tilt, the marbles rest against the hand over the cup's mouth
    and stay in (held still, for 40 s). Rocking the cup about the vertical lets them out; holding it
    still does not."""
    import lilac.world.experts.water_plant as water_plant

    def pour(rock_after: int) -> tuple[bool, set[str]]:
        monkeypatch.setattr(water_plant, "ROCK_AFTER", rock_after)
        sim.reset(2511254575)
        expert, tracker, phases = make_expert("water-plant", seed=2511254575), SubtaskTracker("water-plant"), set()
        done = _run(sim, expert, tracker, 300, disturb=lambda t, action: phases.add(expert.phase) or action)
        return done, phases

    shipped = water_plant.ROCK_AFTER
    held_still, phases = pour(rock_after=10**6)
    assert not held_still and "pour" in phases and "rock" not in phases
    rocked, phases = pour(rock_after=shipped)
    assert rocked and "rock" in phases


def _touching(sim, body: str, other: str) -> bool:
    a, b = sim.model.body(body).id, sim.model.body(other).id
    for i in range(sim.data.ncon):
        c = sim.data.contact[i]
        pair = {int(sim.model.geom_bodyid[c.geom1]), int(sim.model.geom_bodyid[c.geom2])}
        if pair == {a, b}:
            return True
    return False


def _insert_book_until(sim, expert, phase: str, ticks: int = 400) -> None:
    for _ in range(ticks):
        action = expert.act(sim)
        if expert.phase == phase:
            return
        sim.step(action)
    raise AssertionError(f"the expert never reached {phase!r}")


def test_a_carried_book_that_strays_towards_the_bookshelf_passes_over_its_walls(sim):
    """The book is carried above the bookshelf's walls, so a hand that strays towards the shelf on
    the way (a person's stick is never exact) cannot knock the book against a wall's front edge."""
    from lilac.world.experts import ExpertConfig

    sim.reset(scene_seed(0, "insert-book", 5))
    expert = make_expert("insert-book", seed=5, config=ExpertConfig(noise=0.0))
    _insert_book_until(sim, expert, "carry")
    strayed = 0
    for _ in range(300):
        action = expert.act(sim)
        if expert.phase != "carry":
            break
        if strayed < 8:  # 4 cm towards the back of the slot, beside the carry
            action, strayed = action + np.array([0, -0.005, 0, 0, 0, 0, 0]), strayed + 1
        sim.step(action)
        assert not _touching(sim, "book", "bookshelf"), f"the book hit the bookshelf at {sim.position('book')}"
    assert strayed == 8 and holds(sim, "book")


def test_a_book_pushed_in_askew_comes_back_out_along_the_line_and_goes_in(sim):
    """Pushed across and on as it goes in, the book backs out along the slot's line and lines up
    again, low in front of the slot, instead of lifting back over the walls to start the carry again."""
    from lilac.world.experts import ExpertConfig
    from lilac.world.tasks import book_offset_across_slot

    sim.reset(scene_seed(0, "insert-book", 6))
    expert, tracker = make_expert("insert-book", seed=6, config=ExpertConfig(noise=0.0)), SubtaskTracker("insert-book")
    _insert_book_until(sim, expert, "insert")
    for _ in range(3):  # someone pushes the hand 1.2 cm across the slot and 2 cm on towards it
        sim.step(np.array([0.004, -0.007, 0, 0, 0, 0, 0.0]))
    assert book_offset_across_slot(sim) > 0.006
    height = sim.position("book")[2]
    for _ in range(400):
        action = expert.act(sim)
        assert expert.phase != "carry"
        sim.step(action)
        assert sim.position("book")[2] < height + 0.03  # it stays low, in front of the slot
        if tracker.update(sim)["complete"]:
            break
    assert tracker.update(sim)["complete"]
