"""insert-book: pinch the spine from the side, lift, stand the book up, shelve it, push it home.

The book lies flat on the low side shelf, its spine along the shelf's left edge, over the finger
notch the lower finger reaches under it through. The hand
points to the robot's right (-y) with one finger above and one below the spine, lifts, turns 90
degrees about its pointing axis so the book stands upright, carries it above the bookshelf's walls,
comes down in front of the slot and slides it spine-out in, as one shelves a book. It lets go with
most of the book inside, closes, and pushes the spine home.
"""

from __future__ import annotations

import numpy as np

from lilac.world import layout as L
from lilac.world.controller import GRIPPER_CLOSE, GRIPPER_NONE, GRIPPER_OPEN_CMD
from lilac.world.experts.base import Expert
from lilac.world.rotations import R_NEUTRAL, apply_rotvec, rotvec_between
from lilac.world.sim import DeskSim
from lilac.world.tasks import (
    book_axes,
    book_inside_fraction,
    book_offset_across_slot,
    book_tilt_deg,
    completed,
    grasp_point,
    holds,
)

POINT_RIGHT = apply_rotvec([-np.pi / 2, 0.0, 0.0], R_NEUTRAL)  # fingers towards -y, closing vertical
HAND_UPRIGHT = apply_rotvec([0.0, np.pi / 2, 0.0], POINT_RIGHT)  # turned about the pointing axis
LIFT_Z = 0.34  # book centre height while it turns upright and is carried: it clears the bookshelf
RELEASE_FRACTION = 0.76  # share of the book's width inside the slot when the hand lets go
HOME_FRACTION = 0.95  # pushed this far in
LINE_UP_RADIUS = 0.012  # the book's centre this close (xy) to the line-up point: come down to it...
LINE_UP_KEEP = 0.03  # ...and, coming down or going in, keep to it unless pushed this far off the line
FINGERTIP_REACH = 0.019  # closed fingertips lie this far beyond the TCP along the pointing axis
INWARD = np.asarray(L.SLOT_INWARD)


def _yaw(rot: np.ndarray) -> float:
    return float(np.arctan2(rot[1, 0], rot[0, 0]))


def _depth(point: np.ndarray) -> float:
    return float(np.dot(point, INWARD))


class InsertBookExpert(Expert):
    task = "insert-book"

    def decide(self, sim: DeskSim):
        width_axis, height_axis, _ = book_axes(sim)
        slot = sim.position("bookshelf_slot")
        opening = _depth(slot) - L.SLOT_DEPTH / 2
        w, h, _ = L.BOOK_SIZE
        held = holds(sim, "book")
        upright = book_tilt_deg(sim) < 20
        inside = book_inside_fraction(sim)
        tcp, _ = sim.tcp_pose()
        book = sim.position("book")
        if completed(sim, self.task) or (upright and inside >= HOME_FRACTION - 0.01 and not held):
            self.phase = "done"
            return self.servo(sim, tcp - INWARD * 0.05, sim.tcp_pose()[1]), GRIPPER_OPEN_CMD
        in_slot = inside > 0.5 and book[2] < L.BOOKSHELF_BASE + h  # between the walls, not above them
        if upright and in_slot and (inside >= RELEASE_FRACTION - 0.02 or not held):
            return self._push_home(sim, held, opening, width_axis)
        if not held:
            yaw = _yaw(sim.rotation("book")) + np.pi / 2
            grasp_rot = apply_rotvec([0.0, 0.0, yaw], POINT_RIGHT)
            action = self.grasp(sim, "book", grasp_point(sim, self.task), grasp_rot, width_axis, clearance=0.06)
            return action if action is not None else (np.zeros(6), GRIPPER_NONE)

        upright_rot = self._upright_target(sim)
        stand_z = L.BOOKSHELF_BASE + h / 2 + 0.008
        if not upright and book[2] < LIFT_Z - 0.01:
            self.phase = "lift"
            return self.servo_object(
                sim, "book", [book[0], book[1], LIFT_Z], sim.rotation("book"), slow=0.6
            ), GRIPPER_NONE
        if not upright:
            self.phase = "turn upright"  # about the hand, which stays where it is
            hand_rot = upright_rot @ sim.rotation("book").T @ sim.tcp_pose()[1]
            return self.servo(sim, tcp, hand_rot), GRIPPER_NONE
        on_line = slot + INWARD * (opening - _depth(slot))  # the slot's opening, at its centre
        pre_insert = on_line + INWARD * (-w / 2 - 0.03)
        pre_insert[2] = stand_z
        across, height_off = book_offset_across_slot(sim), abs(book[2] - stand_z)
        lined_up = across < 0.0025 and height_off < 0.006 and book_tilt_deg(sim) < 3
        low = height_off < 0.02  # a book above the walls is not entering, however deep
        entering = low and inside > 0.0 and across < 0.006
        if not entering and not (lined_up and _depth(book) > _depth(pre_insert) - 0.01):
            coming_down = self.phase in ("line up", "insert")
            off = np.linalg.norm(book[:2] - pre_insert[:2])
            if coming_down and _depth(book) > _depth(pre_insert):
                off = across  # a book that went in askew comes back out along the line
            if off > (LINE_UP_KEEP if coming_down else LINE_UP_RADIUS):
                self.phase = "carry"  # at lifting height, above the bookshelf's walls
                goal = np.array([pre_insert[0], pre_insert[1], max(book[2], LIFT_Z - 0.02)])
                return self.servo_object(sim, "book", goal, upright_rot, slow=0.7), GRIPPER_NONE
            self.phase = "line up"
            slow = 0.7 if np.linalg.norm(book - pre_insert) > 0.05 else 0.35
            return self.servo_object(sim, "book", pre_insert, upright_rot, slow=slow), GRIPPER_NONE
        self.phase = "insert"
        goal = pre_insert + INWARD * (RELEASE_FRACTION * w + 0.03)
        return self.servo_object(sim, "book", goal, upright_rot, slow=0.4), GRIPPER_NONE

    @staticmethod
    def _upright_target(sim: DeskSim) -> np.ndarray:
        """The upright book rotation (height axis up or down) that the Panda can turn the hand to.

        Of the two, take the one whose hand rotation is closer to ``HAND_UPRIGHT`` (turning the
        other way runs the wrist into its joint limits).
        """
        book_rot, tcp_rot = sim.rotation("book"), sim.tcp_pose()[1]
        best, best_angle = None, np.inf
        for sign in (1.0, -1.0):
            up = np.array([0.0, 0.0, sign])
            target = np.column_stack([INWARD, up, np.cross(INWARD, up)])
            angle = np.linalg.norm(rotvec_between(HAND_UPRIGHT, target @ book_rot.T @ tcp_rot))
            if angle < best_angle:
                best, best_angle = target, angle
        return best

    def _push_home(self, sim: DeskSim, held: bool, opening: float, width_axis: np.ndarray):
        if held:
            self.phase = "let go"
            return np.zeros(6), GRIPPER_OPEN_CMD
        tcp, tcp_rot = sim.tcp_pose()
        spine = sim.position("book") - width_axis * L.BOOK_SIZE[0] / 2
        behind = spine - INWARD * (FINGERTIP_REACH + 0.02)
        if sim.gripper_opening() > 0.01:
            self.phase = "back off"
            if _depth(tcp) > _depth(behind) + 0.003:
                return self.servo(sim, tcp + INWARD * (_depth(behind) - _depth(tcp)), tcp_rot, slow=0.5), GRIPPER_NONE
            return np.zeros(6), GRIPPER_CLOSE
        self.phase = "push"
        home_depth = opening - (1 - HOME_FRACTION) * L.BOOK_SIZE[0] - FINGERTIP_REACH + 0.004
        goal = spine + INWARD * (home_depth - _depth(spine))
        return self.servo(sim, goal, tcp_rot, slow=0.4), GRIPPER_CLOSE
