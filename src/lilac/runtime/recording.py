"""Record mode's episodes: buffered in memory by the session, written to a dataset outside its lock.

Writing an episode means several files, each fsynced (a median of 7 ms here, but 400 ms spikes
on a shared disk), so the session only detaches a finished episode under its lock and commits it
after releasing it: the control tick never waits for the disk.
"""

from __future__ import annotations

import shutil
import threading
from dataclasses import dataclass
from pathlib import Path

import numpy as np


def free_space_shortfall(root: Path, min_free_mb: float) -> str | None:
    """Why the disk holding ``root`` is too full to record on, or None if it is not."""
    probe = root
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    free_mb = shutil.disk_usage(probe).free / 2**20
    if free_mb >= min_free_mb:
        return None
    return f"{free_mb:,.0f} MB free on the record disk, under the {min_free_mb:,.0f} MB guard"


@dataclass
class Finished:
    """One episode of record mode, complete and detached from the session: ready to commit."""

    recording: Recording
    instruction: str
    seed: int
    states: list[np.ndarray]
    actions: list[np.ndarray]
    utterances: list[str]
    events: list[tuple[str, str, int, int]]
    origin: dict

    @property
    def frames(self) -> int:
        return len(self.states)


class Recording:
    """Record mode: one dataset episode per session episode, corrections as events, z and stack in origin.

    Frames are kept in memory (a few hundred bytes each) and written as one episode by
    ``commit``, outside the session lock; ``finish`` (under the lock) only detaches them.
    """

    def __init__(self, recorder):
        self.recorder = recorder
        self._commit_lock = threading.Lock()  # one episode written at a time, in order

    def begin(self) -> None:
        self.z: list[list[float]] = []
        self.stack_log: list[dict] = []
        self.open_corrections: list[tuple[str, str, int]] = []  # (utterance, kind, start frame)
        self.states: list[np.ndarray] = []
        self.actions: list[np.ndarray] = []
        self.utterances: list[str] = []
        self.events: list[tuple[str, str, int, int]] = []
        self.instruction: str | None = None
        self.seed = 0

    @property
    def frames(self) -> int:
        return len(self.states)

    def frame(self, session, state, action) -> None:
        policy = session.policy
        if policy.current is None:
            return  # nothing has been asked for yet: not part of a demonstration
        if self.instruction is None:
            self.instruction, self.seed = policy.instruction.text, session.seed
        self.states.append(np.array(state, dtype=np.float32))
        self.actions.append(np.array(action, dtype=np.float32))
        self.utterances.append(policy.current.text)
        self.z.append([round(float(v), 4) for v in session._applied_z])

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
            if self.frames > start:
                self.events.append((text, kind, start, self.frames - 1))

    def finish(self, session) -> Finished | None:
        """The episode so far, with its corrections closed (None if it has no frames)."""
        if not self.states:
            return None
        self._close_corrections(len(self.open_corrections))
        origin = {"task": session.task, "condition": session.condition, "z": self.z, "stack": self.stack_log}
        return Finished(
            self,
            self.instruction,
            self.seed,
            self.states,
            self.actions,
            self.utterances,
            self.events,
            {**origin, "subtasks": session.subtasks},
        )

    def commit(self, episode: Finished) -> int:
        """Write the episode to the dataset; returns its index."""
        with self._commit_lock:
            recorder = self.recorder
            recorder.begin_episode("recorded", episode.instruction, episode.seed)
            try:
                for state, action, utterance in zip(episode.states, episode.actions, episode.utterances, strict=True):
                    recorder.add_frame(state, action, utterance=utterance)
                for text, kind, start, end in episode.events:
                    recorder.add_event(text, kind, start, end)
                recorder.set_origin(episode.origin)
                return recorder.end_episode()
            except BaseException:
                recorder.abort_episode()
                raise
