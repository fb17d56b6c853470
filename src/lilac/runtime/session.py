"""The shared-autonomy session: one robot, one person, the utterance stack, a watchdog, recording.

Everything a front end does goes through a ``Session``: the stick (``set_input``), the gripper
button, utterances (``say``: instructions, corrections and the dialogue acts), pop, reset, and
record mode. ``tick()`` is one 10 Hz control step; a ``ControlLoop`` calls it on a fixed clock, so
nothing a client does (typing, a slow network, a stalled page) can block the robot.

Safety, on top of the world's envelope (workspace box, per-tick caps, 1 rad/s joint speed):
- watchdog: no input for ``watchdog_seconds`` and the stick reads zero (and an imitation policy,
  which moves on its own, is held too: the input stream is its dead man's switch);
- "stop" holds the robot until the next utterance or reset; ``close()`` holds it for good.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lilac.data.generate import achieved_action
from lilac.world.controller import GRIPPER_CLOSE, GRIPPER_CLOSED, GRIPPER_OPEN_CMD
from lilac.world.sim import DeskSim
from lilac.world.tasks import TASKS, SubtaskTracker, get_task

CONDITIONS = ("imitation", "lila", "lilac")


@dataclass(frozen=True)
class SessionConfig:
    watchdog_seconds: float = 0.3
    """Input older than this is stale: the stick reads zero and the robot holds."""
    arrow_seconds: float = 1.0
    """The drawn control-space arrows show this much motion at full deflection."""


class SessionError(ValueError):
    """A request the session refuses (unknown task or condition, a bad stick value)."""


class Session:
    def __init__(self, policies: dict, sim: DeskSim | None = None, config: SessionConfig | None = None, clock=None):
        unknown = set(policies) - set(CONDITIONS)
        if not policies or unknown:
            raise SessionError(f"policies must be keyed by {CONDITIONS}, got {sorted(policies)}")
        self.policies, self.config = policies, config or SessionConfig()
        self.sim = sim or DeskSim()
        self.clock = clock or time.monotonic
        self.lock = threading.RLock()
        self.condition = "lilac" if "lilac" in policies else next(iter(policies))
        self.task, self.seed = TASKS[0], 0
        self._z, self._input_at, self._input_seq, self._applied_seq = np.zeros(2), -np.inf, 0, 0
        self._applied_z = np.zeros(2)  # the stick as the last tick used it (zero when held)
        self._gripper = 0
        self._history: deque[np.ndarray] = deque(maxlen=10)
        self._stopped = self._closed = False
        self._recording: _Recording | None = None
        self.messages: deque[str] = deque(maxlen=20)
        self.input_delays: deque[float] = deque(maxlen=3000)  # age (s) of the input each tick acts on
        self.last_safety: dict = {}
        self.reset()

    @property
    def policy(self):
        return self.policies[self.condition]

    # --- requests from the person --------------------------------------------------------------
    def set_input(self, z, seq: int = 0) -> None:
        """The stick: two numbers in [-1, 1] (clipped into the unit disc)."""
        z = np.asarray(z, dtype=float).reshape(-1)
        if z.shape != (2,) or not np.all(np.isfinite(z)):
            raise SessionError("the stick must be two finite numbers")
        norm = float(np.linalg.norm(z))
        with self.lock:
            self._z = z / norm if norm > 1.0 else z
            self._input_at, self._input_seq = self.clock(), int(seq)

    def press_gripper(self, command: str) -> None:
        """close, open or toggle, executed on the next tick."""
        with self.lock:
            if command == "toggle":
                closed = self.sim.controller.grip_target == GRIPPER_CLOSED
                command = "open" if closed else "close"
            if command not in ("close", "open"):
                raise SessionError(f"gripper command must be close, open or toggle, got {command!r}")
            self._gripper = GRIPPER_CLOSE if command == "close" else GRIPPER_OPEN_CMD

    def say(self, text: object) -> dict:
        """Any utterance: what it was understood as, and what it did (see ``Policy.say``).

        The words are matched (a sentence-encoder pass) before taking the lock, so a tick never
        waits for the language model; only applying the match is done under the lock.
        """
        match = self.policy.index.match(text)
        with self.lock:
            if match.accepted and match.act == "correction" and self.condition != "lilac":
                reply = match.as_dict()
                reply.update(accepted=False, reason=f"{self.condition} takes no corrections; switch to lilac")
                reply["suggestions"] = []
            else:
                match = self.policy.apply(match)
                reply = match.as_dict()
            if reply["accepted"]:
                self._stopped = match.act == "stop"
                if self._recording:
                    self._recording.language(match, self.policy)
            self.messages.append(_describe(reply))
            return reply

    def pop(self) -> dict:
        with self.lock:
            popped = self.policy.pop()
            if popped and self._recording:
                self._recording.pop()
            self.messages.append(f"popped {popped.text!r}" if popped else "nothing to pop")
            return {"popped": popped.text if popped else None}

    def reset(self, task: str | None = None, seed: int | None = None, condition: str | None = None) -> None:
        """A new episode: the scene of ``seed``, a fresh stack (the instruction is kept if it applies)."""
        with self.lock:
            if condition is not None and condition not in self.policies:
                raise SessionError(f"condition {condition!r} is not loaded; available: {', '.join(self.policies)}")
            task = get_task(task).name if task is not None else self.task
            if seed is not None and not 0 <= int(seed) < 2**32:
                raise SessionError("seed must be in [0, 2**32)")
            if self._recording:
                self._recording.end(self)
            previous = self.policy.instruction
            self.condition = condition or self.condition
            self.task, self.seed = task, int(seed) if seed is not None else self.seed
            self.sim.reset(self.seed)
            self.tracker = SubtaskTracker(self.task)
            self.subtasks = self.tracker.update(self.sim)
            self.policy.instruction, self.policy.stack = None, []
            if previous is not None:
                self.policy.say(previous.text)
            self._history.clear()
            self._stopped, self._gripper = False, 0
            if self._recording:
                self._recording.begin()

    def start_recording(self, root: str | Path) -> None:
        from lilac.data.recorder import Recorder
        from lilac.world.sim import state_names

        with self.lock:
            if self._recording is None:
                self._recording = _Recording(Recorder.open(root, state_names()))
                self._recording.begin()
                # Corrections already in force are events from the recording's first frame.
                self._recording.open_corrections += [(m.text, m.kind or "directional", 0) for m in self.policy.stack]

    def stop_recording(self) -> int | None:
        """End record mode; returns the index of the episode committed, if any."""
        with self.lock:
            recording, self._recording = self._recording, None
            return recording.end(self) if recording else None

    def close(self) -> None:
        """Clean stop: hold the robot, commit any recording, refuse further motion."""
        with self.lock:
            self._closed = True
            self.sim.controller.hold(self.sim.model, self.sim.data)  # first: a failed commit must not skip it
            self.stop_recording()

    # --- the control step -----------------------------------------------------------------------
    def watchdog_tripped(self) -> bool:
        return self.clock() - self._input_at > self.config.watchdog_seconds

    def tick(self) -> None:
        """One control step: read the stick (or let imitation act), step the world, record."""
        with self.lock:
            if self._closed:
                return
            state = self.sim.state()
            self._history.append(state)
            stale = self.watchdog_tripped()
            action = np.zeros(7)
            self._applied_z = np.zeros(2)
            if self.policy.current is not None and not self._stopped and not stale:
                self._applied_z = self._z.copy()
                if self.policy.kind == "imitation":
                    action = self.policy.act(np.stack(self._history))
                else:
                    action = self.policy.act(state, self._z)
            action[6] = self._gripper or (action[6] if self.policy.kind == "imitation" else 0)
            self._gripper = 0
            moving = self.policy.current is not None and not self._stopped and not stale
            if moving and self._input_seq != self._applied_seq:
                self.input_delays.append(self.clock() - self._input_at)
                self._applied_seq = self._input_seq
            before, grip_before = self.sim.tcp_pose(), self.sim.controller.grip_target
            self.last_safety = self.sim.step(action)["safety"]
            if self._recording:
                after, grip_after = self.sim.tcp_pose(), self.sim.controller.grip_target
                self._recording.frame(self, state, achieved_action(before, after, grip_before, grip_after))
            self.subtasks = self.tracker.update(self.sim)

    # --- what clients see -----------------------------------------------------------------------
    def axes(self) -> list[list[float]]:
        """The control space as motions: per stick axis, the 6-D motion of a full deflection held for
        ``arrow_seconds`` (metres, radians); empty without a latent model or an instruction."""
        policy = self.policy
        if policy.kind == "imitation" or policy.current is None:
            return []
        bases = policy.bases(self.sim.state())
        per_tick = bases * (policy.z_scale[None, :]) * policy.action_scale[:, None]
        seconds = self.config.arrow_seconds * self.sim.config.controller.control_hz
        return (per_tick.T * seconds).round(4).tolist()

    def snapshot(self) -> dict:
        with self.lock:
            pos, _ = self.sim.tcp_pose()
            policy = self.policy
            return {
                "tick": self.sim.tick,
                "time": round(self.sim.time, 2),
                "condition": self.condition,
                "conditions": list(self.policies),
                "task": self.task,
                "seed": self.seed,
                "ee": [round(float(v), 4) for v in pos],
                "gripper_opening": round(self.sim.gripper_opening(), 4),
                "subtasks": self.subtasks,
                "instruction": policy.instruction.text if policy.instruction else None,
                "stack": [m.text for m in policy.stack],
                "understood": [m.exemplar for m in policy.stack],
                "axes": self.axes(),
                "z": self._z.round(3).tolist(),
                "applied_input": self._applied_seq,
                "watchdog": self.watchdog_tripped(),
                "stopped": self._stopped,
                "recording": self._recording is not None,
                "safety": {k: v for k, v in self.last_safety.items() if v and k != "ik_residual_m"},
                "messages": list(self.messages)[-5:],
            }


def _describe(reply: dict) -> str:
    if not reply["accepted"]:
        suggestions = "; try: " + " / ".join(reply["suggestions"]) if reply.get("suggestions") else ""
        return f"{reply['text']!r}: {reply['reason']}{suggestions}"
    if reply["act"] in ("instruction", "correction"):
        return f"{reply['text']!r} -> {reply['act']} {reply['exemplar']!r}"
    return f"{reply['text']!r} -> {reply['act']}"


class _Recording:
    """Record mode: one dataset episode per session episode, corrections as events, z and stack in origin."""

    def __init__(self, recorder):
        self.recorder = recorder
        self._open = False

    def begin(self) -> None:
        self.z: list[list[float]] = []
        self.stack_log: list[dict] = []
        self.open_corrections: list[tuple[str, str, int]] = []  # (utterance, kind, start frame)
        self.frames = 0
        self._open = False

    def frame(self, session: Session, state, action) -> None:
        policy = session.policy
        if policy.current is None:
            return  # nothing has been asked for yet: not part of a demonstration
        if not self._open:
            self.recorder.begin_episode("recorded", policy.instruction.text, session.seed)
            self._open = True
        self.recorder.add_frame(state, action, utterance=policy.current.text)
        self.z.append([round(float(v), 4) for v in session._applied_z])
        self.frames += 1

    def language(self, match, policy) -> None:
        self.stack_log.append({"frame": self.frames, "act": match.act, "utterance": match.text})
        if match.act == "reverse":  # the correction in force is now the opposite one
            self._close_corrections(1)
            top = policy.stack[-1]
            self.open_corrections.append((top.text, top.kind or "directional", self.frames))
        elif match.act == "correction":
            self.open_corrections.append((match.text, match.kind or "directional", self.frames))
        elif match.act in ("undo", "restart", "instruction"):
            self._close_corrections(1 if match.act == "undo" else len(self.open_corrections))

    def pop(self) -> None:
        self.stack_log.append({"frame": self.frames, "act": "pop", "utterance": None})
        self._close_corrections(1)

    def _close_corrections(self, count: int) -> None:
        for _ in range(min(count, len(self.open_corrections))):
            text, kind, start = self.open_corrections.pop()
            if self._open and self.frames > start:
                self.recorder.add_event(text, kind, start, self.frames - 1)

    def end(self, session: Session) -> int | None:
        """Commit the episode (None if it has no frames)."""
        if not self._open:
            return None
        self._close_corrections(len(self.open_corrections))  # while the episode is still open
        self._open = False
        origin = {"task": session.task, "condition": session.condition, "z": self.z, "stack": self.stack_log}
        self.recorder.set_origin({**origin, "subtasks": session.subtasks})
        return self.recorder.end_episode()
