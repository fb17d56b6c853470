"""transfer-pen: grasp the standing blue marker near its top, lift it clear, lower it into the tin."""

from __future__ import annotations

import numpy as np

from lilac.world import layout as L
from lilac.world.controller import GRIPPER_NONE, GRIPPER_OPEN_CMD
from lilac.world.experts.base import Expert
from lilac.world.rotations import R_NEUTRAL
from lilac.world.sim import DeskSim
from lilac.world.tasks import completed, grasp_point, holds, marker_bottom_and_axis

DOWN = np.array([0.0, 0.0, -1.0])
LIFT_CLEARANCE = 0.035  # marker bottom above the higher of the shelf and the tin rim while carrying
RELEASE_HEIGHT = 0.02  # marker bottom above the tin floor when the hand opens


class TransferPenExpert(Expert):
    task = "transfer-pen"

    def decide(self, sim: DeskSim):
        tcp, _ = sim.tcp_pose()
        if completed(sim, self.task):
            self.phase = "done"
            return self.servo(sim, [tcp[0], tcp[1], 0.30], R_NEUTRAL), GRIPPER_OPEN_CMD
        if not holds(sim, "blue_marker"):
            action = self.grasp(sim, "blue_marker", grasp_point(sim, self.task), R_NEUTRAL, DOWN)
            if action is not None:
                return action
        bottom, _ = marker_bottom_and_axis(sim)
        tin = sim.position("tin_holder")
        carry_z = max(L.PEN_SHELF_HEIGHT, L.TIN_HEIGHT) + LIFT_CLEARANCE
        offset = np.linalg.norm(bottom[:2] - tin[:2])
        if offset < 0.006 and bottom[2] < tin[2] + RELEASE_HEIGHT + 0.008:
            self.phase = "release"
            return np.zeros(6), GRIPPER_OPEN_CMD
        if offset > 0.01 and bottom[2] < carry_z - 0.01:
            self.phase = "lift"
            goal = [bottom[0], bottom[1], carry_z + 0.01]
        elif offset > 0.006:
            self.phase = "carry"
            goal = [tin[0], tin[1], max(bottom[2], carry_z)]
        else:
            self.phase = "lower"
            goal = [tin[0], tin[1], tin[2] + RELEASE_HEIGHT]
        slow = 0.5 if self.phase == "lower" else 1.0
        return self.servo(sim, tcp + (np.asarray(goal) - bottom), R_NEUTRAL, slow=slow), GRIPPER_NONE
