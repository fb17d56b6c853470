"""The shared-autonomy session: one robot, one person, the utterance stack, a watchdog, recording.

Everything a front end does goes through a ``Session``: the stick (``set_input``), the gripper
button, utterances (``say``: instructions, corrections and the dialogue acts), pop, reset, and
record mode. ``tick()`` is one 10 Hz control step; a ``ControlLoop`` calls it on a fixed clock, so
nothing a client does (typing, a slow network, a stalled page) can block the robot. The robot is
any backend of ``lilac.robot`` (the MuJoCo desk by default, a real Franka through franky).

Safety, on top of the backend's envelope (workspace box, per-tick caps, 1 rad/s joint speed):
- watchdog: input that *arrived* more than ``watchdog_seconds`` ago is stale and the robot is held
  (arm and gripper; an imitation policy, which moves on its own, too: the input stream is its dead
  man's switch). The front end passes each input's arrival time, so input that was read late (a
  stalled network loop) counts as old as it is, never as fresh;
- a non-finite stick value is refused and zeroes the stick at once;
- "stop" holds the robot (arm and gripper) until the next utterance or reset; ``close()`` for good;
- ``paused`` (a reason) holds it and refuses utterances until cleared: what a front end that runs
  timed episodes (the human study) sets between them;
- the correction stack holds at most ``max_stack`` corrections;
- a robot fault (a control exception the backend recovered from) holds the robot until the
  stick has been let go; a lost robot holds everything, commits any recording and refuses motion
  until a reset reconnects it.

Episodes and instructions: a reset starts an episode in which no task is under way. Outside record
mode the instruction in force is carried over (the page shows it) and the next instruction
replaces it as an instruction. Record mode keeps one instruction per episode: a reset (or "start
over") leaves none in force, so an episode's task string is the first instruction said in it; an
instruction other than the episode's own ends that episode and begins the next. With no input
for ``record_idle_seconds`` it stops taking frames until input is back (the episode goes on).

Nothing slow runs under the session lock the control tick needs: utterances are matched (a
sentence-encoder pass) before taking it, and record mode opens its dataset and commits episodes
(file writes, fsyncs, video encoding) outside it.
"""

from __future__ import annotations

import threading
import time
from collections import deque

import numpy as np

from lilac.robot import make_robot
from lilac.robot.base import Robot, RobotError
from lilac.robot.cameras import CameraError
from lilac.runtime.conditions import CONDITION_NAME, CONDITIONS
from lilac.runtime.config import SessionConfig, SessionError
from lilac.runtime.dialogue import Dialogue
from lilac.runtime.keys import KeyFrame
from lilac.runtime.recording import Recording, RecordMode
from lilac.runtime.snapshot import Snapshots
from lilac.world.controller import GRIPPER_CLOSE, GRIPPER_OPEN_CMD
from lilac.world.tasks import get_task

RELEASED = 0.05  # a stick this close to centre counts as let go (re-arms after a fault)


class Session(Dialogue, RecordMode, Snapshots):
    """One robot, one person: the requests, the control step and its safety here; what is said
    (``dialogue``), record mode (``recording``) and what clients see (``snapshot``) mixed in."""

    def __init__(self, policies: dict, robot: Robot | None = None, config: SessionConfig | None = None, clock=None):
        unknown = [name for name in policies if not CONDITION_NAME.fullmatch(name)]
        if not policies or unknown:
            raise SessionError(
                f"policies must be keyed by {', '.join(CONDITIONS)} (or a model kind and a label, 'lilac-seed2'), "
                f"got {sorted(policies)}"
            )
        self.policies, self.config = policies, config or SessionConfig()
        for policy in policies.values():
            if self.config.keys_follow_words and hasattr(policy, "keys"):
                policy.keys = KeyFrame()
        self.robot = robot or make_robot("desk")
        self.clock = clock or time.monotonic
        self.lock = threading.RLock()
        self.condition = "lilac" if "lilac" in policies else next(iter(policies))
        self.task = self.robot.tasks[0] if self.robot.tasks else None  # None: the instruction is the task
        self.seed, self.tick_count = 0, 0
        self._stick = (np.zeros(2), -np.inf, 0)  # (z, arrival time, seq): replaced whole, so read without the lock
        self._applied_seq = 0
        self.applied_z = np.zeros(2)  # the stick as the last tick used it (zero when held)
        self._gripper = 0
        self._history: deque[np.ndarray] = deque(maxlen=10)
        self._stopped = self._closed = False
        self._announced = False  # "task complete" was said in this episode
        self.paused: str | None = None  # why the robot is held and utterances refused, set by a front end
        self.labels: dict[str, str] = {}  # condition -> the name its person knows it by (a blind study's)
        self.fault: str | None = None  # why the robot is held by a fault, until the stick is let go
        self.lost: str | None = None  # the robot is gone: why; cleared by a reset that reconnects
        self._recording: Recording | None = None
        self._unattended = False  # record mode stopped taking frames for want of input, and input is still gone
        self._camera_failed: str | None = None  # a camera stopped while recording: record mode ends
        self.recorded: dict[str, int] = {}  # instruction -> episodes record mode saved with it
        self._track = None
        self.subtasks: dict[str, bool] = {}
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

    @property
    def stick_axes(self) -> int:
        """How many numbers the stick sends in this condition (6 for teleop, else the latent size)."""
        return int(self.policy.z_scale.size) if self.policy.kind != "imitation" else 2

    # --- requests from the person --------------------------------------------------------------
    def set_input(self, z, seq: int = 0, arrived: float | None = None) -> None:
        """The stick: numbers in [-1, 1] (clipped into the unit ball), as many as ``stick_axes``.

        ``arrived``: when the input arrived (``clock`` time; default now). The watchdog ages input
        from it, so a caller that read the input late must pass the earlier time. The value is
        replaced in one assignment, without the lock, so a network thread never waits for a tick.
        """
        z = np.asarray(z, dtype=float).reshape(-1)
        if not np.all(np.isfinite(z)):
            self._stick = (np.zeros(self.stick_axes), -np.inf, self._stick[2])  # hold now, not at the watchdog
            raise SessionError("the stick must be finite numbers; the robot holds")
        if z.shape != (self.stick_axes,):
            raise SessionError(f"the stick sends {self.stick_axes} numbers in {self.condition}, got {z.size}")
        norm = float(np.linalg.norm(z))
        self._stick = (z / norm if norm > 1.0 else z, self.clock() if arrived is None else arrived, int(seq))
        if self.fault and norm < RELEASED:
            with self.lock:  # only after a fault: re-arming must not race the tick that reports one
                if self.fault:
                    self.messages.append("stick let go: the robot is armed again")
                    self.fault = None

    def release_input(self) -> None:
        """The input stream ended (its page left): stale at once, so the robot holds on the next tick."""
        self._stick = (np.zeros_like(self._stick[0]), -np.inf, self._stick[2])

    def set_view_yaw(self, degrees: float) -> None:
        """Where the person looks from (``lilac.language.viewpoint``: 0 behind the robot, 180 across
        the desk): directional corrections are read in that frame, in every condition."""
        if not np.isfinite(degrees):
            raise SessionError("the view's yaw must be a finite number of degrees")
        with self.lock:
            for policy in self.policies.values():
                if hasattr(policy, "view_yaw"):
                    policy.view_yaw = float(degrees) % 360.0

    def press_gripper(self, command: str) -> None:
        """close, open or toggle, executed on the next tick."""
        with self.lock:
            if command == "toggle":
                command = "open" if self.robot.gripper_closed else "close"
            if command not in ("close", "open"):
                raise SessionError(f"gripper command must be close, open or toggle, got {command!r}")
            self._gripper = GRIPPER_CLOSE if command == "close" else GRIPPER_OPEN_CMD

    def reset(
        self,
        task: str | None = None,
        seed: int | None = None,
        condition: str | None = None,
        carry_instruction: bool = True,
    ) -> None:
        """A new episode: the scene of ``seed``, a fresh stack, and the instruction kept if it applies
        (unless ``carry_instruction`` is False: a study's trial starts with nothing said)."""
        if condition is not None and condition not in self.policies:
            raise SessionError(f"condition {condition!r} is not loaded; available: {', '.join(self.policies)}")
        if task is not None and not self.robot.tasks:
            raise SessionError(f"the {self.robot.name} robot has no desk tasks: say the task as an instruction")
        task = get_task(task).name if task is not None else self.task
        if seed is not None and not 0 <= int(seed) < 2**32:
            raise SessionError("seed must be in [0, 2**32)")
        carry = carry_instruction and self._recording is None  # record mode: every episode's own instruction
        previous = self.policy.instruction if carry else None
        carried = self._match_for(condition or self.condition, previous)  # outside the lock: an encoder pass
        with self.lock:
            finished = self._finish_recording()
            if carry and self.policy.instruction is not previous:  # changed while matching (a say)
                previous = self.policy.instruction
                carried = self._match_for(condition or self.condition, previous)
            if (condition or self.condition) != self.condition and "kinesthetic" in (condition, self.condition):
                self.robot.guide(condition == "kinesthetic")  # the arm is free only while teaching by hand
            self.condition = condition or self.condition
            if self._stick[0].size != self.stick_axes:
                self._stick = (np.zeros(self.stick_axes), -np.inf, self._stick[2])
            self.task, self.seed = task, int(seed) if seed is not None else self.seed
            self.robot.reset(self.seed)  # a lost robot reconnects here, or this raises RobotError
            self.lost = self.fault = None
            self.tick_count = 0
            self._track = self.robot.track(self.task)
            self.subtasks = self._track() if self._track else {}
            self.policy.instruction, self.policy.stack, self.policy.carried = None, [], False
            if carried is not None and self._recording is None:
                self.policy.apply(carried)
                self.policy.carried = self.policy.instruction is not None
            self._history.clear()
            self._stopped, self._gripper = False, 0
            self._announced = False
            if self._recording:
                self._recording.begin()
        self._commit(finished)

    def _match_for(self, condition: str, instruction):
        """``instruction`` matched again by ``condition``'s policy (None if there is none)."""
        return None if instruction is None else self.policies[condition].index.match(instruction.text)

    def close(self) -> None:
        """Clean stop: hold the robot, commit any recording, refuse further motion."""
        with self.lock:
            self._closed = True
            try:
                self.robot.hold()  # first: a failed commit must not skip it
            finally:
                try:
                    self.stop_recording()
                finally:
                    self.robot.close()

    # --- the control step -----------------------------------------------------------------------
    def watchdog_tripped(self) -> bool:
        return self.clock() - self._stick[1] > self.config.watchdog_seconds

    def _hold_reason(self) -> str | None:
        """Why the arm holds and gripper presses are dropped (stopped, paused, faulted or stale), in
        the words a dropped press is reported with; None: it does not hold."""
        if self._stopped:
            return "stopped"
        if self.paused:
            return str(self.paused)
        if self.fault:
            return "robot fault: let go of the stick"
        if self.watchdog_tripped():
            return "no fresh stick input: press again"
        return None

    def tick(self) -> None:
        """One control step: read the stick (or let imitation act), step the robot, record."""
        with self.lock:
            if self._closed or self.lost:
                return
            try:
                self._tick()
            except RobotError as exc:
                self._lose(str(exc))
                return
            self._pause_if_idle()
            finished = self._end_for_camera() if self._camera_failed else None
        if finished is not None:  # written on its own thread: the control loop never waits for the disk
            threading.Thread(target=self._commit, args=(finished,), name="lilac-commit", daemon=True).start()

    def _tick(self) -> None:
        robot = self.robot
        state = robot.state()
        self._history.append(state)
        z, arrived, seq = self._stick
        now = self.clock()
        ready, hold = robot.ready, self._hold_reason()
        held = hold is not None
        moving = ready and not held and self.policy.current is not None
        action = np.zeros(7)
        self.applied_z = np.zeros_like(z)
        if moving:
            self.applied_z = z.copy()
            if self.policy.kind == "imitation":
                action = self.policy.act(np.stack(self._history))
            else:
                action = self.policy.act(state, z)
        action[6] = self._gripper or (action[6] if self.policy.kind == "imitation" else 0)
        self._gripper = 0
        if moving and seq != self._applied_seq:
            self.input_delays.append(now - arrived)
            self._applied_seq = seq
        if self._unattended and not self.watchdog_tripped():
            self._unattended = False
            self.messages.append("input is back: recording again")
        if self._recording and ready and not self._unattended:  # a homing or unattended arm shows nothing
            try:
                self._recording.frame(self, state, robot.tcp_pose(), robot.gripper_closed)
            except CameraError as exc:  # the tick goes on; record mode ends after it
                self._camera_failed = str(exc)
        if held and ready:
            robot.hold()
            report = {"safety": {}}
            if action[6]:  # hold means hold: the press is dropped, and the person is told, not left guessing
                self.messages.append(f"gripper press dropped: the robot is holding ({hold})")
            action = np.zeros(7)
        else:  # moving, idle before an instruction (the gripper still works), or homing
            report = robot.step(action)
        self.motion_log.append((now, bool(np.any(action != 0.0)), robot.tcp_pose()[0]))
        self.tick_count += 1
        self.last_safety = report["safety"]
        if report.get("fault"):
            self.fault = report["fault"]
            self.messages.append(f"robot fault: {self.fault}; holding until the stick is let go")
        if self._track:
            self.subtasks = self._track()
        if self.subtasks.get("complete") and not self._announced:
            self._announced = True
            self.messages.append(f"task complete: {self.task}")

    def _lose(self, reason: str) -> None:
        """The robot is gone: hold what can be held, keep what was recorded, tell the person."""
        self.lost = reason
        self.messages.append(f"robot lost: {reason}; reset to reconnect")
        try:
            self._commit(self._finish_recording())  # under the lock here: the robot is gone anyway
        except Exception as exc:  # keep the server up whatever the dataset says
            self.messages.append(f"recording not committed: {exc}")
