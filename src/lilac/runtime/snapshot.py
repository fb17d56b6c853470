"""What clients see of a session: its state after a tick, and the control space as arrows.

Mixed into ``session.Session``; ``snapshot`` is the state every page is sent (the app adds the
bodies' poses), read under the session's lock.
"""

from __future__ import annotations

import numpy as np

from lilac.runtime.keys import describe
from lilac.world.tasks import get_task


class Snapshots:
    """The state and the control space's arrows, mixed into ``session.Session``."""

    def axes(self) -> list[list[float]]:
        """The control space as motions: per stick axis, the 6-D motion of a full deflection held for
        ``arrow_seconds`` (metres, radians); empty without a latent model or an instruction."""
        policy = self.policy
        if policy.kind == "imitation" or policy.current is None or self.lost:
            return []
        seconds = self.config.arrow_seconds * self.robot.control_hz
        return (policy.stick_motion(self.robot.state()).T * seconds).round(4).tolist()

    def _instructions(self) -> list[list]:
        """For a desk without the simulated tasks: what this condition knows to do (a run's
        instructions), or what record mode saved this session, with its count of episodes."""
        exemplars = getattr(self.policy.index, "exemplars", None)
        if exemplars is not None:
            return [[e.text, None] for e in exemplars if e.kind == "instruction"][:12]
        return [[text, count] for text, count in self.recorded.items()][:12]

    def _task_object(self) -> dict | None:
        """The task's object for the view: its body and where the point that stands for it is."""
        if self.task is None:  # a real desk: the instruction is the task, its object is not known
            return None
        body = get_task(self.task).object_body
        anchor = next((o.anchor for o in self.robot.objects() if o.name == body), body)
        names = self.robot.state_names
        if f"{anchor}_x" not in names:
            return {"body": body, "at": None}
        state = self.robot.state()
        at = [round(float(state[names.index(f"{anchor}_{axis}")]), 4) for axis in "xyz"]
        return {"body": body, "at": at}

    def snapshot(self) -> dict:
        with self.lock:
            policy = self.policy
            alive = not self.lost
            axes = self.axes()
            return {
                "tick": self.tick_count,
                "time": round(self.tick_count / self.robot.control_hz, 2),
                "robot": self.robot.name,
                "condition": self.condition,
                "conditions": list(self.policies),
                "stick_axes": self.stick_axes,
                "task": self.task,
                "seed": self.seed,
                "ee": [round(float(v), 4) for v in self.robot.tcp_pose()[0]] if alive else None,
                "gripper_opening": round(self.robot.gripper_opening(), 4) if alive else None,
                "subtasks": self.subtasks,
                "complete": self._announced,
                "task_object": self._task_object() if alive else None,
                "under_way": self.task_under_way(),
                "instruction": policy.instruction.text if policy.instruction else None,
                "instruction_carried": bool(policy.instruction and policy.carried),
                "stack": [m.text for m in policy.stack],
                "understood": [m.exemplar for m in policy.stack],
                "axes": axes,
                "keys": describe(np.array(axes).T, getattr(policy, "view_yaw", 0.0)) if 0 < len(axes) < 6 else [],
                "z": self._stick[0].round(3).tolist(),
                "applied_input": self._applied_seq,
                "watchdog": self.watchdog_tripped(),
                "stopped": self._stopped,
                "paused": self.paused,
                "fault": self.fault,
                "lost": self.lost,
                "ready": self.robot.ready if alive else False,
                "recording": self._recording is not None,
                "instructions": self._instructions() if not self.robot.tasks else [],
                "safety": {k: v for k, v in self.last_safety.items() if v and k != "ik_residual_m"},
                "messages": list(self.messages)[-5:],
            }
