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
DROP_SPEED = 0.05  # m/s: the ball is let go only when it has (nearly) stopped moving
DROP_Z = L.TRASH_BIN_HEIGHT - 0.005  # ball centre height when it is let go: inside the walls, so it cannot spring out


class CleanTrashExpert(Expert):
    task = "clean-trash"

    def decide(self, sim: DeskSim):
        ball = sim.position("paper_ball")
        held = holds(sim, "paper_ball")
        if completed(sim, self.task):
            self.phase = "done"
            return self.servo(sim, [*sim.tcp_pose()[0][:2], CARRY_Z], GRASP_ROT), GRIPPER_OPEN_CMD
        if held:
            # The ball, not the hand, goes over the bin, then down inside its walls, and is let go
            # once still: the lumpy ball can sit centimetres off the TCP in the fingers and springs
            # away as they open, so let go above the rim or moving it lands on the rim.
            bin_xy = sim.position("trash_bin")[:2]
            tcp, _ = sim.tcp_pose()
            off = float(np.linalg.norm(ball[:2] - bin_xy))
            over = bin_xy + tcp[:2] - ball[:2]  # the hand's place that puts the ball over the bin
            if off < DROP_XY_TOLERANCE and ball[2] > DROP_Z - 0.01:
                if ball[2] > DROP_Z + 0.01:
                    self.phase = "lower"
                    return self.servo(sim, [*over, tcp[2] + DROP_Z - ball[2]], GRASP_ROT, slow=0.5), GRIPPER_NONE
                still = float(np.linalg.norm(sim.data.joint("paper_ball").qvel[:3])) < DROP_SPEED
                self.phase = "drop" if still else "settle"
                return np.zeros(6), GRIPPER_OPEN_CMD if still else GRIPPER_NONE
            self.phase = "carry"
            if tcp[2] < CARRY_Z - 0.04 and off > 0.06:
                return self.servo(sim, [tcp[0], tcp[1], CARRY_Z], GRASP_ROT), GRIPPER_NONE
            return self.servo(sim, [*over, max(CARRY_Z, tcp[2])], GRASP_ROT), GRIPPER_NONE
        return self.grasp(sim, "paper_ball", ball, GRASP_ROT, DOWN) or (
            np.zeros(6),
            GRIPPER_NONE,
        )
