"""From a clip's hypotheses to the words the person said, in the terms of one exemplar index.

The decoder is biased towards this scene by its prompt (``prompt_for``: the scene's objects, one
exemplar phrasing of every meaning, one phrasing of every dialogue act); what it hears is then
chosen among its n best hypotheses: the best one, unless the language layer does not understand
it and a hypothesis nearly as likely (within ``margin`` of log-probability per token) is
understood. The words chosen go to the robot by the same path as typed text (``Session.say``).
"""

from __future__ import annotations

from lilac.language.retrieval import ExemplarIndex, Match
from lilac.language.speech.transcriber import Heard, bias_prompt

MARGIN = 0.2  # log-prob per token; on 85 tune-split clips, 0.1-0.5 and the best alone were within 3 clips


def prompt_for(index: ExemplarIndex) -> str:
    """The decoder prompt for an index: its scene's objects, its shortest phrasing of each meaning,
    and the first example of each dialogue act."""
    shortest: dict[tuple[str, str | None], str] = {}
    for e in index.exemplars:
        key = (e.kind, e.meaning or e.text)
        if key not in shortest or len(e.text) < len(shortest[key]):
            shortest[key] = e.text
    acts: dict[str, str] = {}
    for text, act in index.acts.examples:
        acts.setdefault(act, text)
    objects = index.grounder.objects if index.grounder else ()
    return bias_prompt(sorted(shortest.values(), key=len), objects, acts.values())


def choose(heard: Heard, index: ExemplarIndex, context: Match | None = None, margin: float = MARGIN) -> str:
    """The words to act on: the best hypothesis, or the first nearly-as-likely one that is understood."""
    if not heard.hypotheses:
        return ""
    best = heard.hypotheses[0]
    if index.match(best, context).accepted:
        return best
    for text, score in zip(heard.hypotheses[1:], heard.scores[1:], strict=True):
        if score < heard.scores[0] - margin:
            break
        if index.match(text, context).accepted:
            return text
    return best
