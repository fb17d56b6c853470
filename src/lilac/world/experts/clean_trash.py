"""clean-trash: pick the paper ball from above, carry it over the bin, let go."""

from __future__ import annotations

import numpy as np

from lilac.world import layout as L
from lilac.world.controller import GRIPPER_NONE, GRIPPER_OPEN_CMD
from lilac.world.experts.base import Expert
from lilac.world.rotations import R_NEUTRAL
from lilac.world.sim import DeskSim
from lilac.world.tasks import completed, holds

DOWN = np.array([0.0, 0.0, -1.0])
GRASP_ROT = R_NEUTRAL
CARRY_Z = 0.26  # TCP height while carrying: the ball clears the bin's rim by ~10 cm
DROP_XY_TOLERANCE = 0.025


class CleanTrashExpert(Expert):
    task = "clean-trash"

    def decide(self, sim: DeskSim):
        ball = sim.position("paper_ball")
        held = holds(sim, "paper_ball")
        if completed(sim, self.task):
            self.phase = "done"
            return self.servo(sim, [*sim.tcp_pose()[0][:2], CARRY_Z], GRASP_ROT), GRIPPER_OPEN_CMD
        if held:
            bin_xy = sim.position("trash_bin")[:2]
            tcp, _ = sim.tcp_pose()
            if np.linalg.norm(tcp[:2] - bin_xy) < DROP_XY_TOLERANCE and tcp[2] > L.TRASH_BIN_HEIGHT + 0.06:
                self.phase = "drop"
                return np.zeros(6), GRIPPER_OPEN_CMD
            self.phase = "carry"
            if tcp[2] < CARRY_Z - 0.04 and np.linalg.norm(tcp[:2] - bin_xy) > 0.06:
                return self.servo(sim, [tcp[0], tcp[1], CARRY_Z], GRASP_ROT), GRIPPER_NONE
            return self.servo(sim, [*bin_xy, CARRY_Z], GRASP_ROT), GRIPPER_NONE
        return self.grasp(sim, "paper_ball", ball, GRASP_ROT, DOWN) or (
            np.zeros(6),
            GRIPPER_NONE,
        )
