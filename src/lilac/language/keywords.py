"""The few words that carry a correction's meaning, which sentence embeddings blur.

MiniLM puts "nudge it to the right" closer to "tilt to the left" than to "go right": direction,
rotation and object words decide these utterances but weigh little in a sentence embedding. The
retrieval score therefore adds to the cosine similarity a bonus for shared key words and a penalty
for contradicting ones (right vs left, translating vs rotating). Each group maps synonyms to one
canonical key.
"""

from __future__ import annotations

import re

_GROUPS: dict[str, tuple[str, ...]] = {
    "right": ("right", "rightward", "rightwards"),
    "left": ("left", "leftward", "leftwards"),
    "up": ("up", "upward", "upwards", "higher", "raise", "lift", "above"),
    "down": ("down", "downward", "downwards", "lower", "drop"),
    "forward": ("forward", "forwards", "ahead", "away", "further", "farther"),
    "back": ("back", "backward", "backwards", "toward me", "towards me", "to me", "nearer"),
    "tilt": ("tilt", "angle", "lean", "roll", "pitch", "bank"),
    "twist": ("twist", "rotate", "turn", "spin"),
    "clockwise": ("clockwise",),
    "counterclockwise": ("counterclockwise", "anticlockwise", "counter clockwise"),
    "blue": ("blue",),
    "red": ("red",),
    "yellow": ("yellow",),
    "green": ("green",),
    "marker": ("marker", "pen", "felt tip"),
    "knob": ("knob", "handle"),
    "drawer": ("drawer",),
    "bin": ("bin", "trash", "rubbish", "garbage", "wastebasket"),
    "bowl": ("bowl", "plant", "succulent", "plant pot"),
    "tin": ("tin", "holder", "metal pot", "can"),
    "cup": ("cup", "mug"),
    "paper": ("paper", "scrap"),
    "book": ("book", "hardback", "paperback", "novel"),
    "bookshelf": ("bookshelf", "bookcase", "shelf slot", "empty slot", "gap"),
}
OPPOSITES = {("right", "left"), ("up", "down"), ("forward", "back"), ("clockwise", "counterclockwise")}
_ROTATION = {"tilt", "twist", "clockwise", "counterclockwise"}
_PATTERNS = [
    (key, re.compile(r"\b(" + "|".join(re.escape(w) for w in words) + r")\b")) for key, words in _GROUPS.items()
]

BONUS = 0.12  # per unit of key-word overlap (Jaccard)
PENALTY = 0.15  # per contradiction


def keys(text: str) -> frozenset[str]:
    low = text.lower()
    return frozenset(key for key, pattern in _PATTERNS if pattern.search(low))


def agreement(a: frozenset[str], b: frozenset[str]) -> float:
    """Bonus for shared key words minus penalties for contradicting ones."""
    score = BONUS * len(a & b) / len(a | b) if a | b else 0.0
    for x, y in OPPOSITES:
        if (x in a and y in b) or (y in a and x in b):
            score -= PENALTY
    if (
        (a & _ROTATION)
        and (b - _ROTATION)
        and not (b & _ROTATION)
        and b & {"right", "left", "up", "down", "forward", "back"}
    ):
        score -= PENALTY  # a rotation asked for, a translation offered
    if (b & _ROTATION) and not (a & _ROTATION) and a & {"right", "left", "up", "down", "forward", "back"}:
        score -= PENALTY  # a translation asked for, a rotation offered
    return score
