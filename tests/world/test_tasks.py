"""Each subtask predicate on hand-placed states: the object put exactly where it should (not) count."""

import math

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from lilac.world import layout as L
from lilac.world.objects import MARBLES
from lilac.world.tasks import (
    SubtaskTracker,
    book_inside_fraction,
    completed,
    get_task,
    marbles_in_bowl,
    transferred,
)


def place(sim, body: str, pos, rot: np.ndarray | None = None) -> None:
    adr = sim.model.joint(body).qposadr[0]
    sim.data.qpos[adr : adr + 3] = pos
    quat = [1, 0, 0, 0] if rot is None else Rotation.from_matrix(rot).as_quat(scalar_first=True)
    sim.data.qpos[adr + 3 : adr + 7] = quat
    mujoco.mj_forward(sim.model, sim.data)


@pytest.fixture()
def fresh(sim):
    sim.reset(0)
    return sim


def test_unknown_task_is_refused():
    with pytest.raises(ValueError, match="unknown task"):
        get_task("make-coffee")


def test_clean_trash(fresh):
    bin_ = fresh.position("trash_bin")
    assert not transferred(fresh, "clean-trash") and not completed(fresh, "clean-trash")
    place(fresh, "paper_ball", bin_ + [0.01, -0.02, L.TRASH_BIN_HEIGHT + 0.08])
    assert transferred(fresh, "clean-trash") and not completed(fresh, "clean-trash")
    place(fresh, "paper_ball", bin_ + [0.01, -0.02, 0.03])
    assert completed(fresh, "clean-trash")
    place(fresh, "paper_ball", bin_ + [L.TRASH_BIN_HALF + 0.03, 0.0, 0.03])  # beside the bin
    assert not transferred(fresh, "clean-trash") and not completed(fresh, "clean-trash")


def test_transfer_pen(fresh):
    tin = fresh.position("tin_holder")
    assert not completed(fresh, "transfer-pen")
    place(fresh, "blue_marker", tin + [0, 0, L.TIN_HEIGHT + 0.05 + L.MARKER_HALF_LENGTH])
    assert transferred(fresh, "transfer-pen") and not completed(fresh, "transfer-pen")
    place(fresh, "blue_marker", tin + [0.005, 0, 0.01 + L.MARKER_HALF_LENGTH])
    assert completed(fresh, "transfer-pen")
    place(fresh, "blue_marker", tin + [0.10, 0, 0.01 + L.MARKER_HALF_LENGTH])  # on the table next to it
    assert not completed(fresh, "transfer-pen")


def test_open_drawer(fresh):
    joint = fresh.model.joint("drawer").qposadr[0]
    for opening, transfer, complete in ((0.0, False, False), (0.06, True, False), (0.11, True, True)):
        fresh.data.qpos[joint] = opening
        mujoco.mj_forward(fresh.model, fresh.data)
        assert transferred(fresh, "open-drawer") == transfer
        assert completed(fresh, "open-drawer") == complete


def _book_in_slot(sim, fraction: float, tilt_deg: float = 0.0, across: float = 0.0):
    inward = np.asarray(L.SLOT_INWARD)
    up = np.array([0.0, 0.0, 1.0])
    rot = np.column_stack([inward, up, np.cross(inward, up)])
    rot = Rotation.from_rotvec(np.radians(tilt_deg) * inward).as_matrix() @ rot
    slot = sim.position("bookshelf_slot")
    w, h, _ = L.BOOK_SIZE
    opening = slot - inward * L.SLOT_DEPTH / 2
    centre = opening + inward * (fraction * w - w / 2) + np.cross(inward, up) * across
    centre[2] = L.BOOKSHELF_BASE + h / 2 + 0.001
    place(sim, "book", centre, rot)


def test_insert_book(fresh):
    assert book_inside_fraction(fresh) == 0.0 and not completed(fresh, "insert-book")
    _book_in_slot(fresh, 0.9)
    assert book_inside_fraction(fresh) == pytest.approx(0.9, abs=1e-3)
    assert transferred(fresh, "insert-book") and completed(fresh, "insert-book")
    _book_in_slot(fresh, 0.5)
    assert transferred(fresh, "insert-book") and not completed(fresh, "insert-book")
    _book_in_slot(fresh, 0.9, tilt_deg=25)
    assert not completed(fresh, "insert-book")
    _book_in_slot(fresh, 0.9, across=0.05)  # in front of the neighbouring wall, not in the slot
    assert book_inside_fraction(fresh) == 0.0 and not completed(fresh, "insert-book")


def test_water_plant(fresh):
    bowl = fresh.position("bowl")
    assert marbles_in_bowl(fresh) == 0 and not completed(fresh, "water-plant")
    for count, complete in ((2, False), (3, True), (6, True)):
        fresh.reset(0)
        for i, name in enumerate(MARBLES[:count]):
            angle = 2 * math.pi * i / count
            place(fresh, name, bowl + [0.05 * math.cos(angle), 0.05 * math.sin(angle), L.MARBLE_RADIUS + 0.005])
        assert marbles_in_bowl(fresh) == count
        assert completed(fresh, "water-plant") == complete
    fresh.reset(0)
    place(fresh, "yellow_cup", bowl + [0, 0, 0.12])
    assert transferred(fresh, "water-plant")


def test_tracker_needs_contact_for_grasp(fresh):
    tracker = SubtaskTracker("clean-trash")
    place(fresh, "paper_ball", fresh.position("paper_ball") + [0, 0, 0.1])  # moved, but not by the hand
    assert not tracker.update(fresh)["grasp"]
