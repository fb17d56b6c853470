"""open-drawer: pitch the hand forward, pinch the knob's stem behind its head, pull straight out."""

from __future__ import annotations

import numpy as np

from lilac.world.controller import GRIPPER_NONE, GRIPPER_OPEN_CMD
from lilac.world.experts.base import Expert
from lilac.world.rotations import R_NEUTRAL, apply_rotvec
from lilac.world.sim import DeskSim
from lilac.world.tasks import holds

PITCH = np.radians(35)  # fingers tilted towards the cabinet so the palm clears the shelf above
GRASP_ROT = apply_rotvec([0.0, -PITCH, 0.0], R_NEUTRAL)
APPROACH = GRASP_ROT[:, 2]
PULL_TO = 0.145  # drawer opening at which the hand lets go


class OpenDrawerExpert(Expert):
    task = "open-drawer"

    def decide(self, sim: DeskSim):
        opening = sim.drawer_opening()
        tcp, _ = sim.tcp_pose()
        held = holds(sim, "drawer")
        if opening >= PULL_TO - 0.005 or (opening >= 0.10 and not held):
            self.phase = "retreat"
            return self.servo(sim, tcp - APPROACH * 0.05, GRASP_ROT, slow=0.5), GRIPPER_OPEN_CMD
        knob = sim.position("drawer_knob")
        action = self.grasp(sim, "drawer", knob, GRASP_ROT, APPROACH, clearance=0.09)
        if action is not None:
            return action
        self.phase = "pull"
        goal = tcp + np.array([-(PULL_TO - opening), 0.0, 0.0])
        goal[1:] = knob[1:]  # stay on the drawer's line of travel
        return self.servo(sim, goal, GRASP_ROT, slow=0.6), GRIPPER_NONE
