"""One study episode: a condition's policy and a simulated operator on one held-out scene.

The robot is the desk backend, driven through the robot interface as the app drives it; the
simulated person watches the simulated scene itself (``robot.sim``), as a person watches a real
desk. Success is judged from simulator state by the backend's subtask tracker, never by the
operator or the expert it consults. The episode ends when the task is complete or the time limit
is up.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

from lilac.phrases.heldout import phrasings_by_meaning
from lilac.phrases.training import INSTRUCTIONS
from lilac.robot.desk import DeskRobot
from lilac.study.operator import OperatorConfig, SimulatedOperator
from lilac.study.trace import observe, rounded
from lilac.world.tasks import get_task


@dataclass(frozen=True)
class Condition:
    """A way of working with the robot: which trained model, and whether the operator may correct."""

    name: str
    model: str  # key of the run to load (imitation | lila | lilac | an ablation's run)
    corrections: bool = False
    retrieval: bool = True  # False: the model sees the raw embedding of the words said
    preset: str | None = None  # operator preset for this condition (None: the study's)
    spoken: bool = False  # corrections reach the robot through espeak-ng and the ASR (lilac.study.spoken)


@dataclass
class EpisodeRecord:
    condition: str
    task: str
    scene_seed: int
    subtasks: dict[str, bool]
    steps: int
    seconds_to_complete: float | None
    instruction: str
    utterances: list[tuple[int, str]] = field(default_factory=list)  # (tick, words); "<pop>" is the button
    corrections: int = 0
    misunderstood: int = 0
    misheard: int = 0  # spoken conditions: utterances the ASR heard as other words than said
    correction_ticks: int = 0  # ticks spent with a correction on the stack
    safety_clips: int = 0  # ticks on which the safety envelope changed the action
    safety_by_kind: dict[str, int] = field(default_factory=dict)  # which limit, ticks each
    unsafe_actions: int = 0
    frozen_ticks: int = 0  # the longest run of ticks with the stick at zero while the operator wanted motion
    ee_path: list[list[float]] = field(default_factory=list)
    object_end: list[float] | None = None  # where the task's object was when the episode ended

    def as_dict(self) -> dict:
        return dict(self.__dict__)


def instruction_phrasings(task: str, seed: int) -> list[str]:
    """What the operator says to start, in order of trying: test-split paraphrases, then a training one."""
    held_out = list(phrasings_by_meaning("test", "instruction")[task])
    order = np.random.default_rng(seed).permutation(len(held_out))
    return [held_out[i] for i in order] + [INSTRUCTIONS[task][0]]


def instruct(policy, task: str, seed: int) -> str:
    """Say the task until it is understood as this task; returns the words that worked."""
    for words in instruction_phrasings(task, seed):
        match = policy.say(words)
        if match.accepted and match.act == "instruction" and match.meaning == task:
            return words
    raise RuntimeError(f"{task}: no phrasing of the instruction was understood as this task")


def run_episode(
    robot: DeskRobot,
    policy,
    condition: Condition,
    task: str,
    seed: int,
    operator: OperatorConfig,
    max_seconds: float,
    on_tick=None,
    transcriber=None,
    trace=None,
    use=None,
) -> EpisodeRecord:
    """One episode; ``transcriber`` (a ``lilac.language.speech.Transcriber``) hears a spoken condition.

    ``on_tick(sim)`` runs after every tick; ``trace(row)`` gets each tick's ``lilac.study.trace`` row;
    ``use`` (a latent model's ``lilac.study.use.UseLog``) logs every tick as use data.
    """
    robot.reset(seed)
    sim = robot.sim  # what the simulated person sees
    policy.instruction, policy.stack = None, []
    words = instruct(policy, task, seed)
    channel = None
    if condition.spoken:
        from lilac.study.spoken import SpokenChannel

        channel = SpokenChannel(transcriber, seed)
    person = SimulatedOperator(task, seed, operator, speaks=condition.corrections, heard_as=channel)
    policy.view_yaw = operator.stance_degrees  # the policy reads directions in the operator's frame
    person.instruction = words
    track = robot.track(task)
    record = EpisodeRecord(condition.name, task, seed, track(), 0, None, words)
    history: deque[np.ndarray] = deque(maxlen=policy.config["model"].get("history") or 1)
    max_steps = int(round(max_seconds * robot.control_hz))
    for tick in range(max_steps):
        state = robot.state()
        record.ee_path.append(rounded(robot.tcp_pose()[0]))
        decision = None
        if policy.kind == "imitation":
            history.append(state)
            action = policy.act(np.stack(history))
        else:
            decision = person.decide(sim, policy)
            record.utterances += [(tick, said) for said in decision.said]
            action = policy.act(state, decision.z)
            action[6] = decision.gripper
            if use:
                use.frame(state, robot.tcp_pose(), robot.gripper_closed, policy, decision.said, decision.z)
        record.correction_ticks += bool(policy.stack)
        row = trace and observe(tick, sim, task, person, decision, policy, action)
        try:
            info = robot.step(action)
        except ValueError:
            record.unsafe_actions += 1
            if use:
                use.dropped()
            if trace:
                trace(row | {"unsafe_action": True})
            continue
        record.safety_clips += bool(info["safety"]["clipped"])
        limits = [kind for kind, hit in info["safety"].items() if hit is True and kind != "clipped"]
        for kind in limits:
            record.safety_by_kind[kind] = record.safety_by_kind.get(kind, 0) + 1
        record.steps = tick + 1
        record.subtasks = track()
        if use:
            use.stepped(robot.tcp_pose(), robot.gripper_closed, record.subtasks)
        if trace:
            trace(row | {"subtasks": [name for name, done in record.subtasks.items() if done], "safety": limits})
        if on_tick:
            on_tick(sim)
        if record.subtasks["complete"]:
            record.seconds_to_complete = round(record.steps / robot.control_hz, 2)
            break
    record.ee_path.append(rounded(robot.tcp_pose()[0]))
    record.object_end = rounded(sim.position(get_task(task).object_body))
    record.corrections, record.misunderstood = person.spoken, person.misunderstood
    record.frozen_ticks = person.longest_frozen
    record.misheard = channel.misheard if channel else 0
    return record
