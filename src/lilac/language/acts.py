"""Dialogue acts: what an utterance does to the stack of corrections, decided before retrieval.

The paper treats every utterance on its own, so "no, the other way" or "undo that" cannot work
(section 8). Each utterance is first classified into one small, fixed set of acts:

| act         | effect on the stack (the runtime executes it)                  | examples                         |
|-------------|-----------------------------------------------------------------|----------------------------------|
| instruction | replace the whole stack with a new task                         | "open the drawer"                |
| correction  | push onto the stack                                             | "a bit to the left"              |
| undo        | pop the latest correction                                       | "undo that", "never mind"        |
| reverse     | replace the latest directional correction by its opposite       | "no, the other way"              |
| restart     | pop every correction, back to the instruction                   | "start over"                     |
| stop        | hold the robot still (z = 0) until the next utterance           | "stop", "freeze"                 |

Undo, reverse, restart and stop are recognised by phrase patterns (a closed, documented list:
they are the runtime's own vocabulary); everything else is an instruction or a correction,
decided by the kind of the exemplar it is matched to.
"""

from __future__ import annotations

import re

ACTS = ("instruction", "correction", "undo", "reverse", "restart", "stop")

_PATTERNS = {
    "undo": "|".join([
        r"undo( that| it| this| the last one)?", r"never ?mind", r"cancel( that)?", r"scratch that",
        r"forget (that|it)", r"take (that|it) back", r"not that one", r"go back to before",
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
    """undo / reverse / restart / stop when the utterance is one of those, else None."""
    for act, pattern in _COMPILED.items():
        if pattern.match(text.strip()):
            return act
    return None


def act_of(text: str, exemplar_kind: str | None) -> str:
    """The act of an utterance, given the kind of the exemplar retrieval matched it to (if any)."""
    act = control_act(text)
    if act:
        return act
    return "instruction" if exemplar_kind == "instruction" else "correction"
