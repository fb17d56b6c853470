"""Dialogue acts: what an utterance does to the stack of corrections, decided before retrieval.

The paper treats every utterance on its own, so "no, the other way" or "undo that" cannot work
(section 8). Each utterance is first classified into one small, fixed set of acts:

| act         | effect on the stack (the runtime executes it)                  | examples                         |
|-------------|-----------------------------------------------------------------|----------------------------------|
| instruction | replace the whole stack with a new task                         | "open the drawer"                |
| correction  | push onto the stack                                             | "a bit to the left"              |
| undo        | pop the latest correction (the pop button, said)                | "undo that", "pop it"            |
| reverse     | replace the latest directional correction by its opposite       | "no, the other way"              |
| restart     | pop every correction, back to the instruction                   | "start over"                     |
| stop        | hold the robot still (z = 0) until the next utterance           | "stop", "freeze"                 |

Two ways in, however the act is phrased: a short list of phrase patterns (exact, instant), then
a vote of the nearest examples over sentence embeddings of the tune split's act phrasings
(``lilac.data.heldout``): the utterance is an act when its nearest act example is at least
``MIN_SIMILARITY`` close and not farther than the best instruction or correction exemplar by more
than ``-MARGIN``,
and it names no direction and no scene object ("go back a bit" is a correction). Everything else is
an instruction or a correction, decided by the kind of the exemplar it is matched to.
"""

from __future__ import annotations

import re

import numpy as np

from lilac.data.heldout import ACT_NAMES, act_phrasings

ACTS = ("instruction", "correction", *ACT_NAMES)
MIN_SIMILARITY = 0.45  # chosen on the tune split, leave-one-out (docs/language.md)
MARGIN = -0.05
VOTES = 3  # the act is a similarity-weighted vote of the 3 nearest act examples

_PATTERNS = {
    "undo": "|".join([
        r"undo( that| it| this| the last one)?", r"never ?mind", r"cancel( that)?", r"scratch that",
        r"forget (that|it)", r"take (that|it) back", r"not that one", r"go back to before", r"pop( it| that)?",
    ]),
    "reverse": "|".join([
        r"(the )?other way( round| around)?", r"(the )?opposite( way| direction)?", r"reverse( it| that)?",
        r"wrong way", r"backwards? from that",
    ]),
    "restart": "|".join([
        r"start (over|again)", r"from the (beginning|start)", r"reset( everything)?",
        r"back to the (start|beginning|instruction)", r"clear (all|the) corrections",
    ]),
    "stop": r"stop( moving| it| now| there)?|halt|freeze|hold (it|still|on)|don'?t move|wait",
}  # fmt: skip
_FILLER = r"(no|nope|oh|oops|ok(ay)?|please|sorry|actually|just|hey|robot|,|\.|!|\s)*"
_COMPILED = {act: re.compile(rf"^{_FILLER}({body}){_FILLER}$", re.IGNORECASE) for act, body in _PATTERNS.items()}


def control_act(text: str) -> str | None:
    """undo / reverse / restart / stop when the utterance is one of the patterns, else None."""
    for act, pattern in _COMPILED.items():
        if pattern.match(text.strip()):
            return act
    return None


class ActClassifier:
    """The embedding path: the nearest of the tune split's act phrasings, when it is near enough."""

    def __init__(self, encoder, examples: tuple[tuple[str, str], ...] | None = None):
        self.examples = tuple(examples if examples is not None else act_phrasings("tune"))
        self.acts = np.array([act for _, act in self.examples])
        self.vectors = encoder.encode([text for text, _ in self.examples])

    def without(self, text: str) -> ActClassifier:
        """The same classifier without one example (leave-one-out scoring of the tune split)."""
        keep = [i for i, (t, _) in enumerate(self.examples) if t != text]
        other = object.__new__(ActClassifier)
        other.examples = tuple(self.examples[i] for i in keep)
        other.acts, other.vectors = self.acts[keep], self.vectors[keep]
        return other

    def classify(self, vector: np.ndarray, best_exemplar: float, grounded: bool) -> tuple[str | None, float]:
        """(act or None, similarity of the nearest act example)."""
        sims = self.vectors @ vector
        top = np.argsort(-sims)[:VOTES]
        similarity = float(sims[top[0]])
        if grounded or similarity < MIN_SIMILARITY or similarity < best_exemplar + MARGIN:
            return None, similarity
        votes: dict[str, float] = {}
        for i in top:
            votes[str(self.acts[i])] = votes.get(str(self.acts[i]), 0.0) + float(sims[i])
        return max(votes, key=votes.__getitem__), similarity


def act_of(text: str, exemplar_kind: str | None) -> str:
    """The act of an utterance by pattern, else from the kind of the exemplar it matched (if any)."""
    act = control_act(text)
    if act:
        return act
    return "instruction" if exemplar_kind == "instruction" else "correction"
