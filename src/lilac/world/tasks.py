"""The five tasks and their subtask predicates, judged from simulator state alone.

Subtasks follow the paper: reach the object, grasp it, transfer it to the target, complete the task.
``SubtaskTracker`` latches reach / grasp / transfer the first time they hold (the paper counts a
subtask as achieved once reached); ``complete`` is the state of the world at the moment it is read.

Thresholds (metres unless noted):
- reach: the TCP within ``REACH_RADIUS`` of the task object's grasp point.
- grasp: both fingers touch the object, the hand is not shut (opening above 4 mm), and it has
  moved at least ``GRASP_DISPLACEMENT`` from where it started (lifted or carried; for the drawer:
  the drawer opened that far while the knob is held).
- transfer / complete, per task:
  - clean-trash: transfer = ball over the bin's opening, below 15 cm above its rim;
    complete = ball centre inside the bin (within the walls, below the rim), not held.
  - transfer-pen: transfer = marker axis within the tin's radius + 2 cm and its bottom within
    10 cm above the rim; complete = marker bottom below the rim, axis inside the tin, not held.
  - open-drawer: transfer = drawer open at least 5 cm; complete = open at least 10 cm.
  - insert-book: transfer = book upright (height axis within 20 deg of vertical) with at least 20%
    of its width inside the slot; complete = upright within 15 deg, centred in the slot (within its
    clearance + 5 mm), at least 80% of its width inside, standing on the shelf floor, not held.
  - water-plant: transfer = cup's base over the bowl (within its inner radius) and above its rim;
    complete = at least half of the marbles inside the bowl.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lilac.world import layout as L
from lilac.world.sim import DeskSim

TASKS = ("clean-trash", "transfer-pen", "open-drawer", "insert-book", "water-plant")
SUBTASKS = ("reach", "grasp", "transfer", "complete")
REACH_RADIUS = 0.03
GRASP_DISPLACEMENT = 0.01
MIN_GRASP_OPENING = 0.004  # a hand closed tighter than this holds nothing, whatever it touches
BOOK_GRASP_DEPTH = 0.016  # how far in from the spine the fingers pinch the book

_OBJECT = {
    "clean-trash": "paper_ball",
    "transfer-pen": "blue_marker",
    "open-drawer": "drawer",
    "insert-book": "book",
    "water-plant": "yellow_cup",
}


@dataclass(frozen=True)
class Task:
    name: str
    instruction: str  # one canonical phrasing; the language issue adds paraphrases

    @property
    def object_body(self) -> str:
        return _OBJECT[self.name]


TASK_INSTRUCTIONS = {
    "clean-trash": "throw the crumpled paper into the black trash bin",
    "transfer-pen": "put the blue marker in the metal tin holder",
    "open-drawer": "open the bottom drawer of the shelf",
    "insert-book": "pick up the book and insert it into the bookshelf",
    "water-plant": "water the plant with the marbles in the yellow cup",
}


def get_task(name: str) -> Task:
    if name not in TASKS:
        raise ValueError(f"unknown task {name!r}; choose one of {', '.join(TASKS)}")
    return Task(name, TASK_INSTRUCTIONS[name])


# --- geometry helpers -------------------------------------------------------------------------
def marker_bottom_and_axis(sim: DeskSim, name: str = "blue_marker") -> tuple[np.ndarray, np.ndarray]:
    rot = sim.rotation(name)
    axis = rot[:, 2]
    return sim.position(name) - axis * L.MARKER_HALF_LENGTH, axis


def book_axes(sim: DeskSim) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The book's width (spine -> fore-edge), height and thickness directions."""
    rot = sim.rotation("book")
    return rot[:, 0], rot[:, 1], rot[:, 2]


def grasp_point(sim: DeskSim, task: str) -> np.ndarray:
    """Where the TCP should be to grasp the task's object."""
    if task == "clean-trash":
        return sim.position("paper_ball")
    if task == "transfer-pen":
        bottom, axis = marker_bottom_and_axis(sim)
        return bottom + axis * (2 * L.MARKER_HALF_LENGTH - 0.03)
    if task == "open-drawer":
        return sim.position("drawer_knob")
    if task == "insert-book":
        width_axis, _, _ = book_axes(sim)
        return sim.position("book") - width_axis * (L.BOOK_SIZE[0] / 2 - BOOK_GRASP_DEPTH)
    if task == "water-plant":
        return sim.position("yellow_cup") + [0, 0, L.CUP_HEIGHT - 0.025]
    raise ValueError(f"unknown task {task!r}")


def is_held(sim: DeskSim, task: str) -> bool:
    return holds(sim, _OBJECT[task])


def holds(sim: DeskSim, body: str) -> bool:
    """Both fingers touch ``body`` and the hand is not shut (closed fingertips pushing is no grasp)."""
    return sim.gripper_opening() > MIN_GRASP_OPENING and len(sim.finger_contacts(body)) == 2


def displacement(sim: DeskSim, task: str) -> float:
    if task == "open-drawer":
        return sim.drawer_opening() - float(sim.initial_positions["drawer"][0])
    name = _OBJECT[task]
    return float(np.linalg.norm(sim.position(name) - sim.initial_positions[name]))


def book_inside_fraction(sim: DeskSim) -> float:
    """Fraction of the book's width that lies between the slot's opening and its back.

    Zero unless the book is in line with the slot (its centre within the slot's walls).
    """
    if book_offset_across_slot(sim) > L.SLOT_CLEARANCE + L.BOOK_SIZE[2] / 2:
        return 0.0
    inward = np.asarray(L.SLOT_INWARD)
    slot_depth = float(np.dot(sim.position("bookshelf_slot"), inward))
    width_axis, _, _ = book_axes(sim)
    centre = float(np.dot(sim.position("book"), inward))
    reach = abs(float(np.dot(width_axis, inward))) * L.BOOK_SIZE[0] / 2
    opening, back = slot_depth - L.SLOT_DEPTH / 2, slot_depth + L.SLOT_DEPTH / 2
    inside = max(0.0, min(centre + reach, back) - max(centre - reach, opening))
    return inside / L.BOOK_SIZE[0]


def book_offset_across_slot(sim: DeskSim) -> float:
    """How far the book's centre is from the slot's centre line, across the slot (metres)."""
    across = np.cross(L.SLOT_INWARD, [0.0, 0.0, 1.0])
    return abs(float(np.dot(sim.position("book") - sim.position("bookshelf_slot"), across)))


def book_tilt_deg(sim: DeskSim) -> float:
    _, height_axis, _ = book_axes(sim)
    return float(np.degrees(np.arccos(min(1.0, abs(height_axis[2])))))


def marbles_in_bowl(sim: DeskSim) -> int:
    bowl = sim.position("bowl")
    marbles = sim.marble_positions()
    radial = np.linalg.norm(marbles[:, :2] - bowl[:2], axis=1)
    return int(np.sum((radial < L.BOWL_INNER_RADIUS) & (marbles[:, 2] < L.BOWL_HEIGHT + 0.01)))


# --- predicates ---------------------------------------------------------------------------------
def transferred(sim: DeskSim, task: str) -> bool:
    if task == "clean-trash":
        ball, bin_ = sim.position("paper_ball"), sim.position("trash_bin")
        over = np.all(np.abs(ball[:2] - bin_[:2]) < L.TRASH_BIN_HALF)
        return bool(over and ball[2] < L.TRASH_BIN_HEIGHT + 0.15)
    if task == "transfer-pen":
        bottom, _ = marker_bottom_and_axis(sim)
        tin = sim.position("tin_holder")
        near = np.linalg.norm(bottom[:2] - tin[:2]) < L.TIN_INNER_RADIUS + 0.02
        return bool(near and bottom[2] < L.TIN_HEIGHT + 0.10)
    if task == "open-drawer":
        return sim.drawer_opening() >= 0.05
    if task == "insert-book":
        return book_tilt_deg(sim) < 20 and book_inside_fraction(sim) >= 0.2
    if task == "water-plant":
        cup, bowl = sim.position("yellow_cup"), sim.position("bowl")
        over = np.linalg.norm(cup[:2] - bowl[:2]) < L.BOWL_INNER_RADIUS
        return bool(over and cup[2] > L.BOWL_HEIGHT)
    raise ValueError(f"unknown task {task!r}")


def completed(sim: DeskSim, task: str) -> bool:
    if task == "clean-trash":
        ball, bin_ = sim.position("paper_ball"), sim.position("trash_bin")
        inside = np.all(np.abs(ball[:2] - bin_[:2]) < L.TRASH_BIN_HALF) and ball[2] < L.TRASH_BIN_HEIGHT
        return bool(inside and not is_held(sim, task))
    if task == "transfer-pen":
        bottom, axis = marker_bottom_and_axis(sim)
        tin = sim.position("tin_holder")
        inside = np.linalg.norm(bottom[:2] - tin[:2]) < L.TIN_INNER_RADIUS and bottom[2] < L.TIN_HEIGHT
        return bool(inside and not is_held(sim, task))
    if task == "open-drawer":
        return sim.drawer_opening() >= 0.10
    if task == "insert-book":
        centred = book_offset_across_slot(sim) < L.SLOT_CLEARANCE + 0.005
        standing = sim.position("book")[2] - L.BOOK_SIZE[1] / 2 < L.BOOKSHELF_BASE + 0.02
        upright = book_tilt_deg(sim) < 15
        deep = book_inside_fraction(sim) >= 0.8
        return bool(centred and standing and upright and deep and not is_held(sim, task))
    if task == "water-plant":
        return marbles_in_bowl(sim) >= (L.MARBLE_COUNT + 1) // 2
    raise ValueError(f"unknown task {task!r}")


class SubtaskTracker:
    """Latches the subtasks of one task over an episode."""

    def __init__(self, task: str):
        self.task = get_task(task).name
        self.achieved = dict.fromkeys(SUBTASKS, False)

    def update(self, sim: DeskSim) -> dict[str, bool]:
        a, task = self.achieved, self.task
        tcp, _ = sim.tcp_pose()
        a["reach"] |= bool(np.linalg.norm(tcp - grasp_point(sim, task)) < REACH_RADIUS)
        a["grasp"] |= is_held(sim, task) and displacement(sim, task) >= GRASP_DISPLACEMENT
        a["transfer"] |= transferred(sim, task)
        a["complete"] = completed(sim, task)
        return dict(a)
