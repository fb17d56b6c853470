"""``lilac language eval``: labeler accuracy, retrieval accuracy, false accepts, threshold calibration."""

from __future__ import annotations

import numpy as np

from lilac.data.utterances import HELD_OUT, true_alpha
from lilac.language.retrieval import ExemplarIndex

# Sentences that mean nothing to this robot, for the false-accept rate and the threshold: chatter,
# requests it cannot do, other languages written in Latin letters, keyboard noise.
UNRELATED: tuple[str, ...] = (
    "what's the weather like tomorrow",
    "I had pasta for lunch",
    "play some jazz music",
    "how old are you",
    "tell me a joke",
    "the meeting is at three",
    "call my mother",
    "what time is it",
    "I love this song",
    "book a table for two",
    "my cat is sleeping",
    "send an email to the team",
    "turn on the television",
    "how tall is mount everest",
    "let's go to the beach",
    "the stock market fell today",
    "sing happy birthday",
    "translate this into german",
    "recommend a good movie",
    "I need a haircut",
    "where is the train station",
    "bake a chocolate cake",
    "feed the dog",
    "vacuum the living room",
    "drive me to the airport",
    "what is the capital of peru",
    "buy milk and eggs",
    "my phone battery is dead",
    "good morning",
    "thanks a lot",
    "ouvre la fenêtre s'il te plaît",
    "dónde está el baño",
    "ich habe hunger",
    "asdf qwer zxcv",
    "lorem ipsum dolor sit amet",
    "blah blah blah",
    "hmm",
    "the quick brown fox",
    "solve this equation for x",
    "paint the fence white",
)


def held_out() -> list[tuple[str, str, str]]:
    """(text, kind, meaning) of every held-out paraphrase."""
    return [(text, kind, meaning) for kind, items in HELD_OUT.items() for text, meaning in items]


def labeler_accuracy(labeler, items: list[tuple[str, str]]) -> tuple[float, list[dict]]:
    """Accuracy against the true alphas of (text, kind) items, and the mistakes."""
    labels = labeler.label([t for t, _ in items])
    wrong = [{"text": t, "kind": k, "alpha": a} for (t, k), a in zip(items, labels, strict=True) if a != true_alpha(k)]
    return 1.0 - len(wrong) / max(len(items), 1), wrong


def retrieval(index: ExemplarIndex) -> dict:
    """Held-out paraphrases to an exemplar of the same meaning; unrelated sentences refused."""
    paraphrases = held_out()
    matches = [index.match(text) for text, _, _ in paraphrases]
    right = [m.accepted and m.meaning == meaning for m, (_, _, meaning) in zip(matches, paraphrases, strict=True)]
    misses = [
        {"text": t, "expected": meaning, "got": m.meaning if m.accepted else None, "similarity": round(m.similarity, 3)}
        for (t, _, meaning), m, ok in zip(paraphrases, matches, right, strict=True)
        if not ok
    ]
    false = [index.match(text) for text in UNRELATED]
    accepted = [m.text for m in false if m.accepted]
    return {
        "retrieval_accuracy": float(np.mean(right)),
        "retrieval_misses": misses,
        "false_accept_rate": len(accepted) / len(UNRELATED),
        "false_accepts": accepted,
    }


def calibrate(index: ExemplarIndex) -> dict:
    """Nearest-exemplar similarities of paraphrases and of unrelated sentences, and a threshold.

    The threshold is the midpoint between the highest unrelated score and the lowest score of a
    correctly retrieved paraphrase when they separate, else the lowest value with at most 2%
    false accepts.
    """

    def best(text: str) -> tuple[float, str | None]:
        top, scores, _ = index.nearest(text, k=1)
        return float(scores[0]), index.exemplars[int(top[0])].meaning

    pos = [(best(t), m) for t, _, m in held_out()]
    pos_ok = sorted(s for (s, got), m in pos if got == m)
    neg = sorted(best(t)[0] for t in UNRELATED)
    allowed = neg[int(np.floor(0.98 * len(neg)))] + 1e-3 if neg else 0.0
    threshold = (neg[-1] + pos_ok[0]) / 2 if pos_ok and pos_ok[0] > neg[-1] else allowed
    return {
        "paraphrase_similarity": [round(pos_ok[0], 3), round(pos_ok[-1], 3)] if pos_ok else None,
        "unrelated_similarity": [round(neg[0], 3), round(neg[-1], 3)],
        "suggested_threshold": round(float(threshold), 3),
    }
