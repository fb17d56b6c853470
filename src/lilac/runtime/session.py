"""The shared-autonomy session: one robot, one person, the utterance stack, a watchdog, recording.

Everything a front end does goes through a ``Session``: the stick (``set_input``), the gripper
button, utterances (``say``: instructions, corrections and the dialogue acts), pop, reset, and
record mode. ``tick()`` is one 10 Hz control step; a ``ControlLoop`` calls it on a fixed clock, so
nothing a client does (typing, a slow network, a stalled page) can block the robot.

Safety, on top of the world's envelope (workspace box, per-tick caps, 1 rad/s joint speed):
- watchdog: input that *arrived* more than ``watchdog_seconds`` ago is stale and the robot is held
  (arm and gripper; an imitation policy, which moves on its own, too: the input stream is its dead
  man's switch). The front end passes each input's arrival time, so input that was read late (a
  stalled network loop) counts as old as it is, never as fresh;
- "stop" holds the robot (arm and gripper) until the next utterance or reset; ``close()`` for good;
- the correction stack holds at most ``max_stack`` corrections.

Nothing slow runs under the session lock the control tick needs: utterances are matched (a
sentence-encoder pass) before taking it, record mode opens its dataset and commits episodes
(file writes and fsyncs) outside it.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lilac.data.generate import achieved_action
from lilac.data.recorder import DatasetError
from lilac.runtime.recording import Finished, Recording, free_space_shortfall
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
    max_stack: int = 32
    """Corrections the stack holds; one more is refused with a reason (pop, or say "start over")."""
    min_episode_frames: int = 10
    """Record mode saves no episode shorter than this (a reset storm must not fill the disk)."""
    min_free_mb: float = 1024.0
    """Record mode stops (with a message) when the record disk has less free space than this."""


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
        self._stick = (np.zeros(2), -np.inf, 0)  # (z, arrival time, seq): replaced whole, so read without the lock
        self._applied_seq = 0
        self._applied_z = np.zeros(2)  # the stick as the last tick used it (zero when held)
        self._gripper = 0
        self._history: deque[np.ndarray] = deque(maxlen=10)
        self._stopped = self._closed = False
        self._recording: Recording | None = None
        self.messages: deque[str] = deque(maxlen=20)
        self.input_delays: deque[float] = deque(maxlen=3000)  # age (s) of the input each tick acts on
        # Per tick: (time, whether it commanded motion, TCP position after it): the benchmark's and
        # tests' record of when the robot was last told to move and when the hand came to rest.
        self.motion_log: deque[tuple[float, bool, np.ndarray]] = deque(maxlen=600)
        self.last_safety: dict = {}
        self.reset()

    @property
    def policy(self):
        return self.policies[self.condition]

    # --- requests from the person --------------------------------------------------------------
    def set_input(self, z, seq: int = 0, arrived: float | None = None) -> None:
        """The stick: two numbers in [-1, 1] (clipped into the unit disc).

        ``arrived``: when the input arrived (``clock`` time; default now). The watchdog ages input
        from it, so a caller that read the input late must pass the earlier time. No lock is
        taken: the value is replaced in one assignment, so a network thread never waits for a tick.
        """
        z = np.asarray(z, dtype=float).reshape(-1)
        if z.shape != (2,) or not np.all(np.isfinite(z)):
            raise SessionError("the stick must be two finite numbers")
        norm = float(np.linalg.norm(z))
        self._stick = (z / norm if norm > 1.0 else z, self.clock() if arrived is None else arrived, int(seq))

    def release_input(self) -> None:
        """The input stream ended (its page left): stale at once, so the robot holds on the next tick."""
        self._stick = (np.zeros(2), -np.inf, self._stick[2])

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
            elif match.accepted and match.act == "correction" and len(self.policy.stack) >= self.config.max_stack:
                reply = match.as_dict()
                reply.update(accepted=False, suggestions=[])
                reply["reason"] = (
                    f"the stack is full ({self.config.max_stack} corrections): pop one or say 'start over'"
                )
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
        if condition is not None and condition not in self.policies:
            raise SessionError(f"condition {condition!r} is not loaded; available: {', '.join(self.policies)}")
        task = get_task(task).name if task is not None else self.task
        if seed is not None and not 0 <= int(seed) < 2**32:
            raise SessionError("seed must be in [0, 2**32)")
        previous = self.policy.instruction
        carried = self._match_for(condition or self.condition, previous)  # outside the lock: an encoder pass
        with self.lock:
            finished = self._recording.finish(self) if self._recording else None
            if self.policy.instruction is not previous:  # changed while matching (a concurrent say)
                previous = self.policy.instruction
                carried = self._match_for(condition or self.condition, previous)
            self.condition = condition or self.condition
            self.task, self.seed = task, int(seed) if seed is not None else self.seed
            self.sim.reset(self.seed)
            self.tracker = SubtaskTracker(self.task)
            self.subtasks = self.tracker.update(self.sim)
            self.policy.instruction, self.policy.stack = None, []
            if carried is not None:
                self.policy.apply(carried)
            self._history.clear()
            self._stopped, self._gripper = False, 0
            if self._recording:
                self._recording.begin()
        self._commit(finished)

    def _match_for(self, condition: str, instruction):
        """``instruction`` matched again by ``condition``'s policy (None if there is none)."""
        return None if instruction is None else self.policies[condition].index.match(instruction.text)

    def start_recording(self, root: str | Path) -> None:
        """Record every episode from now on into the dataset at ``root`` (created if missing)."""
        from lilac.data.recorder import Recorder
        from lilac.world.sim import state_names

        if self._recording is not None:
            return
        short = free_space_shortfall(Path(root), self.config.min_free_mb)
        if short:
            raise SessionError(f"not recording: {short}")
        recorder = Recorder.open(root, state_names())  # outside the lock: it reads the dataset's metadata
        with self.lock:
            if self._recording is None:
                self._recording = Recording(recorder)
                self._recording.begin()
                # Corrections already in force are events from the recording's first frame.
                self._recording.open_corrections += [(m.text, m.kind or "directional", 0) for m in self.policy.stack]

    def stop_recording(self) -> int | None:
        """End record mode; returns the index of the episode committed, if any."""
        with self.lock:
            recording, self._recording = self._recording, None
            finished = recording.finish(self) if recording else None
        return self._commit(finished)

    def _commit(self, finished: Finished | None) -> int | None:
        """Write a finished episode (outside the lock: file writes and fsyncs can take 100s of ms).

        Too short an episode is dropped, and a disk short of space stops record mode, each with a
        message saying so.
        """
        if finished is None:
            return None
        recording = finished.recording
        if finished.frames < self.config.min_episode_frames:
            self.messages.append(
                f"episode not saved: {finished.frames} frames, under the {self.config.min_episode_frames}-frame minimum"
            )
            return None
        try:
            index = recording.commit(finished)
        except (DatasetError, OSError) as exc:  # a full disk, an unwritable folder: say so, keep serving
            self.messages.append(f"episode not saved: {exc}")
            return None
        self.messages.append(f"saved episode {index}")
        short = free_space_shortfall(recording.recorder.root, self.config.min_free_mb)
        if short:
            with self.lock:
                if self._recording is recording:
                    self._recording = None
            self.messages.append(f"recording stopped: {short}")
        return index

    def close(self) -> None:
        """Clean stop: hold the robot, commit any recording, refuse further motion."""
        with self.lock:
            self._closed = True
            self._hold()  # first: a failed commit must not skip it
        self.stop_recording()

    # --- the control step -----------------------------------------------------------------------
    def watchdog_tripped(self) -> bool:
        return self.clock() - self._stick[1] > self.config.watchdog_seconds

    def tick(self) -> None:
        """One control step: read the stick (or let imitation act), step the world, record.

        Held (stopped, or the input stale): the robot is told to hold, arm and gripper, and a
        gripper press made meanwhile is dropped, not kept for later.
        """
        with self.lock:
            if self._closed:
                return
            state = self.sim.state()
            self._history.append(state)
            z, arrived, seq = self._stick
            now = self.clock()
            held = self._stopped or now - arrived > self.config.watchdog_seconds
            steering = self.policy.current is not None and not held
            gripper, self._gripper = (0 if held else self._gripper), 0
            action = np.zeros(7)
            self._applied_z = z.copy() if steering else np.zeros(2)
            if steering:
                if self.policy.kind == "imitation":
                    action = self.policy.act(np.stack(self._history))
                else:
                    action = self.policy.act(state, z)
                if seq != self._applied_seq:
                    self.input_delays.append(now - arrived)
                    self._applied_seq = seq
            action[6] = gripper or (action[6] if self.policy.kind == "imitation" else 0)
            before, grip_before = self.sim.tcp_pose(), self.sim.controller.grip_target
            if steering or gripper:
                self.last_safety = self.sim.step(action)["safety"]
            else:
                self._hold()
                self.last_safety = {}
            self.motion_log.append((now, bool(np.any(action != 0.0)), self.sim.tcp_pose()[0]))
            if self._recording:
                after, grip_after = self.sim.tcp_pose(), self.sim.controller.grip_target
                self._recording.frame(self, state, achieved_action(before, after, grip_before, grip_after))
            self.subtasks = self.tracker.update(self.sim)

    def _hold(self) -> None:
        """Command no motion: the arm stays at its target, the gripper where it is."""
        self.sim.controller.hold(self.sim.model, self.sim.data)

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
                "z": self._stick[0].round(3).tolist(),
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
