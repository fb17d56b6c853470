"""A per-tick trace of one study episode: what the operator saw, wanted and did, and what the world did.

Failed episodes are diagnosed from such traces (docs/results/): where the task's object was, the
phase of the task the operator was in, how well the space in force served it (the fit), the stick,
the words, and which subtasks held. ``run_episode(trace=...)`` gets one row per tick; ``lilac study
trace`` writes them as JSON lines, then the episode's record, for one scene of a study.
"""

from __future__ import annotations

import numpy as np

from lilac.world.tasks import get_task


def rounded(values, digits: int = 4) -> list[float]:
    return [round(float(v), digits) for v in np.asarray(values).reshape(-1)]


def observe(tick: int, sim, task: str, person, decision, policy, action) -> dict:
    """The tick as the operator met it, before the robot moved, and the ``action`` the policy then
    commanded; ``decision`` is None without an operator."""
    body = get_task(task).object_body
    tcp, _ = sim.tcp_pose()
    row = {
        "tick": tick,
        "tcp": rounded(tcp),
        "gripper_opening": round(sim.gripper_opening(), 4),
        body: rounded(sim.position(body)),
    }
    if decision is not None:
        current = policy.current
        row |= {
            "phase": person.expert.phase,  # of the task, as the operator's intent (its expert) sees it
            "fit": round(float(person.fit), 3),
            "want": rounded(person.want, 3),  # a*, normalised action units
            "action": rounded(np.asarray(action[:6]) / policy.action_scale, 3),  # commanded, in the same units
            "z": rounded(decision.z, 3),
            "button": int(decision.gripper),
            "said": list(decision.said),
            "space": current.text if current is not None and policy.stack else None,  # a correction's words
        }
    return row
