"""The few words that carry a directional correction's meaning, which sentence embeddings blur.

MiniLM puts "nudge it to the right" closer to "tilt to the left" than to "go right": direction and
rotation words decide these utterances but weigh little in a sentence embedding. The retrieval
score therefore adds to the cosine similarity a bonus for shared key words and a penalty for
contradicting ones (right vs left, translating vs rotating). Objects are not here: the scene
grounding (``grounding.py``) compares the objects an utterance names.

Each group maps words to one canonical key. Every word in it occurs in the training phrasings or
the tune split (``tests/data/test_heldout.py`` checks); other forms are reached by morphology
("rightwards", "upward" -> right, up) and by the spelling corrector, not by listing them.
"""

from __future__ import annotations

import re

_GROUPS: dict[str, tuple[str, ...]] = {
    "right": ("right",),
    "left": ("left",),
    "up": ("up", "high", "higher", "raise", "lift", "above"),
    "down": ("down", "low", "lower", "drop"),
    "forward": ("forward", "away", "ahead"),
    "back": ("back", "towards me", "to me"),
    "tilt": ("tilt", "tip", "angle", "lean", "roll", "pitch", "bank", "point"),
    "twist": ("twist", "rotate", "turn", "spin"),
    "clockwise": ("clockwise",),
    "counterclockwise": ("counterclockwise", "anticlockwise"),
}
OPPOSITES = {("right", "left"), ("up", "down"), ("forward", "back"), ("clockwise", "counterclockwise")}
TRANSLATIONS = frozenset({"right", "left", "up", "down", "forward", "back"})
_ROTATION = {"tilt", "twist", "clockwise", "counterclockwise"}
_DIRECTIONS = TRANSLATIONS | {"clockwise", "counterclockwise"}


def _forms(word: str) -> str:
    """A verb's inflections too ("tilted", "leaning", "tipped", "rotating"): a complaint describes
    what the hand did."""
    if " " in word or word in ("right", "left", "up", "down", "away", "ahead", "above", "clockwise"):
        return re.escape(word)
    stem = word[:-1] if word.endswith("e") else word
    return rf"(?:{word}s?|{stem}(?:ed|ing)|{word}{word[-1]}(?:ed|ing))"


def _compiled(groups: dict[str, tuple[str, ...]]) -> list[tuple[str, re.Pattern]]:
    return [(key, re.compile(r"\b(" + "|".join(_forms(w) for w in words) + r")\b")) for key, words in groups.items()]


# "further away" is forward, but "a bit further left" is more of left: alone, "further" means forward.
_ALONE_GROUPS: dict[str, tuple[str, ...]] = {"forward": ("further",)}
_PATTERNS = _compiled(_GROUPS)
_ALONE = _compiled(_ALONE_GROUPS)
_WARD = re.compile(r"\b(right|left|up|down|back|for)wards?\b")
_COUNTER = re.compile(r"\b(counter|anti)[\s-]?clockwise\b")
_INTENSIFIER = re.compile(r"\bright (?=there|here|now|away)")  # "stay right there" names no direction
_TOWARD = re.compile(r"\btoward\b")

# A complaint names where the hand went wrong, so it asks for the opposite: "too far left", "you're
# too low", "you've tilted it up too much" (but not "left too", "not too far").
_EXCESS = re.compile(r"(?<!not )\btoo (?=[a-z])")
_CLAUSES = re.compile(r"[,;.!?]| - |\b(?:and|but|so|then)\b")
# In a complaint naming no other direction or rotation: too far (away from the person), too close (to them).
_COMPLAINT_GROUPS: dict[str, tuple[str, ...]] = {"forward": ("far",), "back": ("close", "near")}
_COMPLAINED = _compiled(_COMPLAINT_GROUPS)
_FLIPPED = {a: b for x, y in OPPOSITES for a, b in ((x, y), (y, x))}

BONUS = 0.12  # per unit of key-word overlap (Jaccard)
PENALTY = 0.15  # per contradiction


def normalise(text: str) -> str:
    """English direction morphology: "rightwards", "upward", "backwards" -> "right", "up", "back";
    "counter clockwise", "anti-clockwise" -> "counterclockwise" (not clockwise); "toward" ->
    "towards"; "right" before "there", "here", "now", "away" is no direction."""
    low = _TOWARD.sub("towards", _INTENSIFIER.sub("", _COUNTER.sub("counterclockwise", text.lower())))
    return _WARD.sub(lambda m: "forward" if m.group(1) == "for" else m.group(1), low)


def keys(text: str) -> frozenset[str]:
    low = normalise(text)
    clauses = _CLAUSES.split(low)
    complaints = [c for c in clauses if _EXCESS.search(c)]
    found = _keys(" , ".join(c for c in clauses if not _EXCESS.search(c)))
    for clause in complaints:
        wrong = _keys(clause)
        if not wrong:
            wrong = frozenset(key for key, pattern in _COMPLAINED if pattern.search(clause))
        found |= {_FLIPPED.get(k, k) for k in wrong}
    return frozenset(found)


def _keys(low: str) -> frozenset[str]:
    found = frozenset(key for key, pattern in _PATTERNS if pattern.search(low))
    if not found & TRANSLATIONS:
        found |= {key for key, pattern in _ALONE if pattern.search(low)}
    return found


def agreement(a: frozenset[str], b: frozenset[str]) -> float:
    """Bonus for shared key words minus penalties for contradicting ones."""
    score = BONUS * len(a & b) / len(a | b) if a | b else 0.0
    if any((x in a and y in b) or (y in a and x in b) for x, y in OPPOSITES):
        score -= PENALTY
    elif a & _DIRECTIONS and b & _DIRECTIONS and not a & b & _DIRECTIONS:
        score -= PENALTY  # another direction ("tip the hand down" offered "tip to the right")
    if (a & _ROTATION) and (b - _ROTATION) and not (b & _ROTATION) and b & TRANSLATIONS:
        score -= PENALTY  # a rotation asked for, a translation offered
    if (b & _ROTATION) and not (a & _ROTATION) and a & TRANSLATIONS:
        score -= PENALTY  # a translation asked for, a rotation offered
    return score


def ward_forms() -> frozenset[str]:
    """The "-ward(s)" forms ``normalise`` reads ("downwards"), for the spelling corrector to know:
    English morphology, not a word list ("downwrds" is one letter from "downwards")."""
    return frozenset(f"{d}{end}" for d in ("right", "left", "up", "down", "back", "for") for end in ("ward", "wards"))


def lexicon() -> frozenset[str]:
    """Every word the groups hold (for the no-leak check)."""
    groups = [*_GROUPS.values(), *_ALONE_GROUPS.values(), *_COMPLAINT_GROUPS.values()]
    return frozenset(w for words in groups for phrase in words for w in phrase.split())
