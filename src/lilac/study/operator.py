"""The simulated operator: a person who knows the task, holds a 2-axis stick and may speak.

It knows what it wants: from the current simulator state, the task's scripted expert says which
end-effector motion and gripper command come next (a*), but as a person wants it: heading
straight for the object and correcting sideways on the way down (``ExpertConfig.approach_cone``),
not waiting on the demonstrator's approach line. It does not see inside the model; like a person
watching the arrows the app draws, it sees what each stick direction of the space in force does
(the bases B) and steers with z = B^T a*, scaled into the stick's unit disc. Its hand is
imperfect in configurable ways: reaction lag, Gaussian noise, a deadband, occasional overshoot,
and a delay before it presses the gripper button.

In every condition that steers it watches the hand as a person would (``lilac.study.watch``): a
stall (no progress for two seconds) or a drift (the hand steadily farther from where it wants it)
sends its hand the same way out, whether or not the condition takes words: a firm push through
the deadband, backing off and coming again, or closing the gripper when close enough.

When it may speak (LILAC), it also watches how well the space in force serves it, the fit
cos(a*, B B^T a*). When the fit stays low, or the hand stalls or drifts, it picks the
correction that best explains what the space is missing (``corrections.choose``) and says a
test-split paraphrase of it (in its own frame, ``stance_degrees``). It pops (the button) when the
correction has done its job, that is when it no longer wants the motion it asked for and the space
no longer serves what it wants instead, or when the hand is stuck with it, and then it does not
say that correction again while the hand is still where it got stuck; it never looks at a space
that is not in force. If the correction was understood as the opposite direction it says "no, the
other way"; if it was understood as something else it says "undo that". A budget caps what it says
per episode; the pop button is free.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from lilac.study.corrections import Candidate, choose, direction
from lilac.study.watch import Watch, WayOut
from lilac.world.experts import ExpertConfig, make_expert
from lilac.world.sim import DeskSim

UNDO, REVERSE = "undo that", "no, the other way"
POP = "<pop>"  # the pop button, logged among the utterances


@dataclass(frozen=True)
class OperatorConfig:
    # --- the hand on the stick
    lag_ticks: int = 1
    """Reaction lag: z follows what was wanted this many ticks ago (0.1 s per tick)."""
    noise: float = 0.15
    """Signal-dependent noise: std of the stick error per unit of deflection (none when let go)."""
    deadband: float = 0.05
    """Stick deflections shorter than this read as zero, like a real stick's centre."""
    overshoot_probability: float = 0.03
    """Chance per tick of starting an overshoot: pushing too far for a few ticks."""
    overshoot_gain: float = 1.6
    """How much too far an overshoot pushes."""
    overshoot_ticks: int = 3
    """How long an overshoot lasts."""
    gripper_delay_ticks: int = 2
    """Ticks the expert must keep calling for the gripper before the button is pressed."""
    grasp_tolerance: float = 0.01
    """How close (metres) to the grasp pose the operator is content to close the hand."""
    approach_cone: float = 0.5
    """Heading for an object, sideways offset (m) it corrects on the way per metre still to descend."""
    line_up_beside: bool = True
    """Off the line near the object, line up sideways where it is (backing out first if the fingers
    are around it) rather than rise beside it and start again from above, dragging it along."""
    # --- watching the hand, and the hand's way out (every condition that steers: lilac.study.watch)
    stall_ticks: int = 20
    """No progress: the hand moved less than ``stall_distance`` over this many ticks..."""
    stall_distance: float = 0.01
    """...and turned less than ``stall_angle`` (turning the hand in place is progress too)..."""
    stall_angle: float = 0.1
    """...while the operator wanted it to move (metres, radians)."""
    notice_drift: bool = True
    """Notice a drift: the hand's distance from where the operator wants it growing steadily..."""
    drift_ticks: int = 15
    """...over this many ticks..."""
    drift_distance: float = 0.02
    """...by more than this (metres), while that goal stays put."""
    escape: bool = True
    """On a stall or drift the hand finds a way out (``lilac.study.watch.WayOut``); False: it holds
    the stick where the space puts it, however long that leaves the hand still."""
    push: float = 0.6
    """How far the hand pushes the stick (of its unit disc) along the best direction to get out..."""
    push_ticks: int = 10
    """...for this many ticks; backing off lasts as long."""
    close_enough: float = 0.02
    """A hand stalled this close (metres) to where the operator wanted to grasp closes the gripper there."""
    # --- speaking (LILAC only)
    fit_threshold: float = 0.75
    """The current space "cannot do it" when cos(a*, B B^T a*) is below this..."""
    patience_ticks: int = 5
    """...for this many ticks in a row; also how long the motion a correction asked for must be
    unwanted before the operator pops it."""
    min_motion: float = 0.15
    """a* shorter than this (normalised units) is "hold still": nothing to judge a fit by; a
    correction is done when a* moves less than this along it."""
    speak_ticks: int = 8
    """Ticks from deciding to correct to the words arriving (typing or saying them); the robot runs on."""
    cooldown_ticks: int = 15
    """After a correction or pop, ticks before the next decision, so the new space gets a try."""
    pop_when_done: bool = True
    """Pop a correction once its job is done (over ``patience_ticks`` the hand has not needed what it
    asked for, and the space in force has not served what it wants instead), within the cooldown
    too, as a person who sees the hand there lets go of the words. False: pop a finished correction
    only after the cooldown, served or not. A stuck one is popped after the cooldown either way."""
    stuck_radius: float = 0.03
    """A correction that got the hand stuck is not said again until the hand is this far (metres)
    from where it stuck: a person tries other words rather than repeat what just did not work."""
    max_corrections: int = 8
    """Budget: utterances (corrections, undo, the other way) per episode; pops are free."""
    stance_degrees: float = 0.0
    """Where the operator stands, as the view_yaw of lilac.language.viewpoint (0: behind the robot,
    180: across the desk); its directional words mean its own frame, and the policy reads them so."""
    fit_from_arrows: bool = False
    """Judge the fit from what the page draws, the stick directions' straight arrows for a wanted move
    and their curved arrows for a wanted turn, each alone, not from the full 6-D space (``seen_lack``)."""
    choice_temperature: float = 0.0
    """0: say the correction that best explains what the space lacks; above 0, draw one of those that
    explain it at all, with odds exp(alignment / temperature)."""
    compound_corrections: bool = False
    """Also say compound corrections, two directions at once, outside the training vocabulary."""


# The fields that matter only when the operator speaks: a silent operator is the same person without them
# (``stuck_radius`` is not one: the hand's way out backs off by it too).
SPEAKING = (
    "fit_threshold",
    "patience_ticks",
    "speak_ticks",
    "cooldown_ticks",
    "max_corrections",
    "stance_degrees",
    "fit_from_arrows",
    "choice_temperature",
    "compound_corrections",
    "pop_when_done",
)


PresetName = Literal[
    "perfect", "default", "sloppy", "unaided", "blind-to-drift", "no-way-out", "realistic", "pop-after-cooldown"
]
PRESETS: dict[str, OperatorConfig] = {
    "perfect": OperatorConfig(
        lag_ticks=0, noise=0.0, deadband=0.0, overshoot_probability=0.0, gripper_delay_ticks=0, speak_ticks=0
    ),
    "default": OperatorConfig(),
    "sloppy": OperatorConfig(
        lag_ticks=3,
        noise=0.35,
        deadband=0.12,
        overshoot_probability=0.1,
        overshoot_gain=2.0,
        gripper_delay_ticks=5,
        grasp_tolerance=0.014,
        fit_threshold=0.65,
        patience_ticks=8,
        speak_ticks=15,
        max_corrections=6,
    ),
    # The default person without the hand's way out and blind to drifts: what those rules are measured against;
    # and without each one alone.
    "unaided": OperatorConfig(escape=False, notice_drift=False),
    "blind-to-drift": OperatorConfig(notice_drift=False),
    "no-way-out": OperatorConfig(escape=False),
    "realistic": OperatorConfig(fit_from_arrows=True, choice_temperature=0.1, compound_corrections=True),
    # A person who keeps a finished correction until the cooldown is over: what popping when done is measured against.
    "pop-after-cooldown": OperatorConfig(pop_when_done=False),
}


def preset(name: str) -> OperatorConfig:
    if name not in PRESETS:
        raise ValueError(f"unknown operator preset {name!r}; expected one of {', '.join(PRESETS)}")
    return PRESETS[name]


def silent(config: OperatorConfig) -> OperatorConfig:
    """``config`` as an operator that never speaks is: its speaking fields at the default's."""
    default = OperatorConfig()
    return replace(config, **{name: getattr(default, name) for name in SPEAKING})


@dataclass
class Decision:
    """What the operator does this tick: the stick, the gripper button and anything it says."""

    z: np.ndarray
    gripper: int
    said: list[str]


def fit(want: np.ndarray, bases: np.ndarray) -> float:
    """cos(a, B B^T a): 1 when the space can produce ``want`` exactly, 0 when orthogonal to it."""
    projected = bases @ (bases.T @ want)
    return float(projected @ want / max(np.linalg.norm(projected) * np.linalg.norm(want), 1e-9))


# What the page draws (static/js/view/arrows.js): a straight arrow no shorter than 2 mm, a curved one
# of at least 0.03 rad, for at most 5 s of a full push.
SHORTEST_ARROW, SMALLEST_ARC, LONGEST_SHOWN = 0.002, 0.03, 5.0


def seen_lack(want: np.ndarray, stick: np.ndarray, scale: np.ndarray, hz: float) -> tuple[float, np.ndarray]:
    """What the page shows a person of how the space serves ``want`` (normalised units): the fit of
    the part it mostly wants (a move or a turn) to what the stick directions' arrows draw of that
    part, and what of that part is missing (normalised units).

    ``stick``: 6 x d, a full push's motion per tick on each stick direction (``stick_motion``), at
    ``hz`` ticks a second. Each direction is drawn at the hand as a straight arrow (its
    translation) and a curved one about its rotation axis, each only if big enough to draw; a
    person compares the move it wants with the straight arrows and the turn with the curved ones.
    """
    missing = np.zeros(6)
    turn = np.linalg.norm(want[:3]) < np.linalg.norm(want[3:])
    part, smallest = (slice(3, 6), SMALLEST_ARC) if turn else (slice(0, 3), SHORTEST_ARROW)
    wanted, arrows = want[part] * scale[part], stick[part] * hz * LONGEST_SHOWN
    arrows = arrows[:, np.linalg.norm(arrows, axis=0) >= smallest]
    reach = arrows @ np.linalg.lstsq(arrows, wanted, rcond=None)[0] if arrows.size else np.zeros(3)
    missing[part] = (wanted - reach) / scale[part]
    return float(reach @ wanted / max(np.linalg.norm(reach) * np.linalg.norm(wanted), 1e-12)), missing


class SimulatedOperator:
    def __init__(self, task: str, seed: int, config: OperatorConfig, speaks: bool, heard_as=None):
        """``heard_as(words, policy)``: the words the robot hears when the operator says ``words``
        (None: typed, heard as said; ``lilac.study.spoken``: through speech)."""
        self.config, self.speaks, self.heard_as, self.task = config, speaks, heard_as, task
        self.rng = np.random.default_rng(seed)
        # The operator's idea of the motion: the expert without its demonstration noise, content
        # with a grasp pose a person would accept.
        expert_config = ExpertConfig(
            noise=0.0,
            speed_range=(1.0, 1.0),
            position_tolerance=config.grasp_tolerance,
            angle_tolerance=max(ExpertConfig().angle_tolerance, 10 * config.grasp_tolerance),
            approach_cone=config.approach_cone,
            line_up_beside=config.line_up_beside,
        )
        self.expert = make_expert(task, seed=seed, config=expert_config)
        self._wanted: deque[np.ndarray] = deque(maxlen=config.lag_ticks + 1)
        self._button = (0, 0)  # (gripper command the expert keeps calling for, for how many ticks)
        self._overshoot = 0
        self._low_fit = self._done = self._cooldown = 0
        self._pending: tuple[int, Candidate] | None = None  # (tick the words arrive, what they mean)
        self._intent: Candidate | None = None  # the correction on the stack, as the operator meant it
        self._attempts: dict[str, int] = {}  # misunderstandings so far, per meaning
        self._stuck: dict[str, np.ndarray] = {}  # corrections that got the hand stuck, and where
        self.watch, self.way_out = Watch(config), WayOut(config)
        self._frozen = 0  # ticks in a row the stick has sat at zero while the operator wanted motion
        self.longest_frozen = 0
        self.fit = 1.0  # how well the current space served the last tick's a*
        self.want = np.zeros(6)  # the last tick's a*, normalised action units
        self.instruction: str | None = None  # the words that set the task, to say again if lost
        self.tick = 0
        self.spoken = 0
        self.misunderstood = 0

    # --- the hand --------------------------------------------------------------------------
    def stick(self, want: np.ndarray, bases: np.ndarray, z_scale: np.ndarray) -> np.ndarray:
        """z for the motion ``want`` (normalised action units) through ``bases``, as a hand gives it."""
        c = self.config
        self._wanted.append((bases.T @ want) / z_scale)
        z = self._wanted[0].copy()  # the oldest in the window: what was wanted lag ticks ago
        if self._overshoot == 0 and self.rng.random() < c.overshoot_probability:
            self._overshoot = c.overshoot_ticks
        if self._overshoot:
            z *= c.overshoot_gain
            self._overshoot -= 1
        if c.noise:
            z = z + self.rng.normal(0.0, c.noise * float(np.linalg.norm(z)), z.shape)
        norm = float(np.linalg.norm(z))
        if norm > 1.0:
            z /= norm
        if norm < c.deadband:
            z[:] = 0.0
        return z.astype(np.float32)

    def _gently(self, delta: np.ndarray) -> np.ndarray:
        """Near a goal a person who reacts ``lag`` ticks late moves gently, or it would overshoot.

        The expert asks for a full step, or for exactly what is left; the operator asks for at most
        what is left divided by (lag + 1), so with a late hand it arrives without a limit cycle.
        """
        lead = self.config.lag_ticks + 1
        delta = delta.copy()
        for part, left in zip((slice(0, 3), slice(3, 6)), self.expert.remaining, strict=True):
            size = float(np.linalg.norm(delta[part]))
            if size > 1e-9:
                delta[part] *= min(size, left / lead) / size
        return delta

    def button(self, gripper: int) -> int:
        """Press the gripper button once the expert has called for it ``gripper_delay_ticks`` in a row.

        A press is the end of a decision that took time: if the call changed meanwhile (the
        fingers found the object, the hand moved on), the old decision is dropped, not executed.
        """
        command, ticks = self._button
        self._button = (gripper, ticks + 1 if gripper == command else 1)
        return gripper if gripper and self._button[1] > self.config.gripper_delay_ticks else 0

    # --- one tick --------------------------------------------------------------------------
    def decide(self, sim: DeskSim, policy) -> Decision:
        """The operator's response to the current state, given the policy it is steering."""
        c = self.config
        self.tick += 1
        action = self.expert.act(sim)
        want = self._gently(action[:6]) / policy.action_scale
        state = sim.state()
        bases = policy.bases(state)
        self.fit, self.want = fit(want, bases), want
        seen, missing = (
            seen_lack(want, policy.stick_motion(state), policy.action_scale, sim.config.controller.control_hz)
            if c.fit_from_arrows
            else (self.fit, want - bases @ (bases.T @ want))
        )
        pose, phase, distance = sim.tcp_pose(), self.expert.phase, self.expert.remaining[0]
        self.watch.see(pose, phase, distance)
        moving = float(np.linalg.norm(want)) >= c.min_motion
        trouble = None if not moving else "stall" if self.watch.stalled else "drift" if self.watch.drifting else None
        said = self._speak(sim, policy, want, seen, missing, trouble) if self.speaks else []
        if said:
            bases = policy.bases(state)  # the words changed the space; new stick values follow it
        z, gripper = self.stick(want, bases, policy.z_scale), self.button(int(action[6]))
        if c.escape and trouble and not self.way_out.active:
            self.way_out.start(trouble, pose[0], phase, distance)
            self.watch.clear()
        z, gripper = self.way_out.hand(z, (bases.T @ want) / policy.z_scale, gripper)
        self._frozen = self._frozen + 1 if moving and not np.any(z) else 0
        self.longest_frozen = max(self.longest_frozen, self._frozen)
        return Decision(z, gripper, said)

    # --- speaking (LILAC) ------------------------------------------------------------------
    def _speak(
        self, sim: DeskSim, policy, want: np.ndarray, seen: float, missing: np.ndarray, trouble: str | None
    ) -> list[str]:
        """``seen``: the fit as the operator judges it; ``missing``: what it sees the space lack."""
        c = self.config
        if self._pending and self.tick >= self._pending[0]:
            intent, self._pending = self._pending[1], None
            return self._say(policy, intent)
        if self._pending:
            return []
        cooling = self._cooldown > 0
        if cooling:
            self._cooldown -= 1
            if not (policy.stack and c.pop_when_done):
                return []
        if float(np.linalg.norm(want)) < c.min_motion:
            self._low_fit = self._done = 0
            return []
        self._low_fit = self._low_fit + 1 if seen < c.fit_threshold else 0
        stalled = trouble == "stall"
        if policy.stack:
            # What a person sees of a correction: does the hand still need what it asked for, and
            # is the hand getting anywhere with it? Not how the instruction's space would do.
            along = direction(sim, self._intent, policy.action_scale, c.stance_degrees) if self._intent else None
            wanted = along is not None and float(along @ want) >= c.min_motion
            served = c.pop_when_done and seen >= c.fit_threshold  # the arrows still go where it wants
            self._done = 0 if wanted or served else self._done + 1
            stalled = stalled and not cooling  # the space has had no fair try yet
            if self._done >= c.patience_ticks or stalled:
                if stalled and self._intent is not None:
                    self._stuck[self._intent.meaning] = self.watch.path[-1][0]
                self.watch.clear()
                return self._pop(policy)
            return []
        if (self._low_fit >= c.patience_ticks or trouble) and self.spoken < c.max_corrections:
            # Stuck or drifting, the whole wanted motion is what the hand is not getting.
            residual = want if trouble else missing
            here = self.watch.path[-1][0]
            tried = frozenset(m for m, at in self._stuck.items() if np.linalg.norm(here - at) < c.stuck_radius)
            candidate = choose(
                sim,
                residual,
                want,
                policy.action_scale,
                c.stance_degrees,
                self.task,
                tried,
                compound=c.compound_corrections,
                temperature=c.choice_temperature,
                rng=self.rng,
            )
            self._low_fit = 0
            self.watch.clear()
            if candidate is not None:
                self._pending = (self.tick + c.speak_ticks, candidate)
        return []

    def _pop(self, policy) -> list[str]:
        """The pop button: back to the instruction's space (the operator keeps one correction at a time)."""
        policy.restart()
        self._intent, self._done, self._low_fit = None, 0, 0
        self._cooldown = self.config.cooldown_ticks
        return [POP]

    def _tell(self, policy, words: str):
        return policy.say(self.heard_as(words, policy) if self.heard_as else words)

    def _say(self, policy, intent: Candidate) -> list[str]:
        """Say the correction (replacing any on the stack) and, if it was taken wrongly, follow up."""
        said = self._pop(policy) if policy.stack else []
        self._cooldown = self.config.cooldown_ticks
        self.spoken += 1
        attempt = self._attempts.get(intent.meaning, 0)
        words = intent.phrasings[attempt % len(intent.phrasings)]
        match = self._tell(policy, words)
        said.append(words)
        heard = match.spoken_meaning or match.meaning  # in the operator's own frame
        if match.accepted and (heard == intent.meaning or heard in intent.parts):
            self._intent = intent
            return said
        self.misunderstood += 1
        self._attempts[intent.meaning] = attempt + 1  # next time, other words
        if match.accepted and match.act == "instruction" and self.instruction:
            self._tell(policy, self.instruction)  # taken for another task: say the task again
            return said + [self.instruction]
        if not match.accepted or match.act != "correction" or self.spoken >= self.config.max_corrections:
            return said
        self.spoken += 1
        if intent.opposite is not None and heard == intent.opposite and self._tell(policy, REVERSE).accepted:
            self._intent = intent
            return said + [REVERSE]
        self._tell(policy, UNDO)
        return said + [UNDO]
