"""water-plant: grasp the yellow cup below its rim, carry it over the bowl, tip the marbles out.

The hand holds the cup with its fingers closing along x and pours by rolling about x, the axis
through both fingers, so the grip does not change as the cup turns (the Panda rolls its hand
comfortably; pitching it forward that far runs joint 6 into its limit).
"""

from __future__ import annotations

import numpy as np

from lilac.world.controller import GRIPPER_NONE
from lilac.world.experts.base import Expert
from lilac.world.rotations import R_NEUTRAL, apply_rotvec, rotvec_between
from lilac.world.sim import DeskSim
from lilac.world.tasks import completed, grasp_point, holds

DOWN = np.array([0.0, 0.0, -1.0])
CARRY_Z = 0.29  # TCP height while carrying: the cup clears the bowl and the plant
POUR_Z = 0.28  # TCP height while pouring: the wrist, rolled down beside the cup, clears the bin
POUR_ANGLE = np.radians(115)  # tipped past horizontal so the marbles roll out
GRASP_ROT = apply_rotvec([0.0, 0.0, np.pi / 2], R_NEUTRAL)
POUR_ROT = apply_rotvec([POUR_ANGLE, 0.0, 0.0], GRASP_ROT)
POUR_OFFSET = np.array([0.0, 0.03, 0.0])  # the tipped cup's mouth lies to the hand's -y: aim it at the bowl
# Now and then the marbles come to rest against the fingers over the mouth and stay in at full
# tilt (docs/world.md). A person then rocks the cup: turning it about the vertical one way and the
# other moves the mouth's lowest point past the fingers.
ROCK_AFTER = 20  # ticks at the pour pose with the task not yet complete
ROCK_ANGLE = np.radians(15)  # about the vertical, each way
ROCK_TICKS = 10  # per swing; the hand lags its target, so it swings to +15 and about -10 degrees


class WaterPlantExpert(Expert):
    task = "water-plant"

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.poured_ticks = 0  # ticks in the pour phase since the hand first reached the pour pose

    def decide(self, sim: DeskSim):
        tcp, tcp_rot = sim.tcp_pose()
        bowl = sim.position("bowl")
        if completed(sim, self.task):
            self.phase = "done"
            return self.servo(sim, [tcp[0], tcp[1], CARRY_Z], GRASP_ROT, slow=0.5), GRIPPER_NONE
        if not holds(sim, "yellow_cup"):
            action = self.grasp(sim, "yellow_cup", grasp_point(sim, self.task), GRASP_ROT, DOWN)
            if action is not None:
                self.poured_ticks = 0
                return action
        pour_at = np.array([bowl[0], bowl[1], POUR_Z]) + POUR_OFFSET
        tilt = float(np.linalg.norm(rotvec_between(GRASP_ROT, tcp_rot)))
        if np.linalg.norm(tcp[:2] - pour_at[:2]) > 0.015 and tilt < 0.2:
            self.phase, self.poured_ticks = "carry", 0
            if tcp[2] < CARRY_Z - 0.03 and np.linalg.norm(tcp[:2] - pour_at[:2]) > 0.05:
                return self.servo(sim, [tcp[0], tcp[1], CARRY_Z], GRASP_ROT), GRIPPER_NONE
            return self.servo(sim, [pour_at[0], pour_at[1], CARRY_Z], GRASP_ROT), GRIPPER_NONE
        if tcp[2] > POUR_Z + 0.01 and tilt < 0.2:
            self.phase, self.poured_ticks = "lower", 0
            return self.servo(sim, pour_at, GRASP_ROT, slow=0.5), GRIPPER_NONE
        self.phase = "pour"
        if self.poured_ticks or self.at_pose(sim, pour_at, POUR_ROT, tolerance=0.02):
            self.poured_ticks += 1
        if self.poured_ticks <= ROCK_AFTER:
            return self.servo(sim, pour_at, POUR_ROT, slow=0.4), GRIPPER_NONE
        self.phase = "rock"
        way = 1 if (self.poured_ticks - ROCK_AFTER - 1) // ROCK_TICKS % 2 == 0 else -1
        return self.servo(sim, pour_at, apply_rotvec([0.0, 0.0, way * ROCK_ANGLE], POUR_ROT)), GRIPPER_NONE
