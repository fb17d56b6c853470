"""Typos and spellings, before anything reads the words: "rigth" -> "right", "counter-clockwise".

A word the robot does not know is replaced by a known word one edit away (insert, delete,
substitute or swap two neighbours) when the known word is much more common in English (wordfreq's
Zipf scale, ``MIN_GAIN``): "teh" -> "the", "drawr" -> "drawer", but "pan" stays "pan" although
"pen" is known, because "pan" is itself a common word (``MAX_ZIPF``). Hyphenated or split words join when the joined
word is known ("anti-clockwise", "counter clockwise"). The known words are the exemplars', the
scene vocabulary's and the lexicons' (never the test split's).

Lookups use a deletion index (SymSpell's idea), so a sentence costs microseconds, not a scan.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from functools import lru_cache

MIN_GAIN = 1.5  # Zipf units: a correction must be at least ~30x more frequent than the word typed
MAX_ZIPF = 3.3  # a word this common is meant as typed ("pan", "hand"), whatever it is one edit from
MIN_LENGTH = 3  # shorter words are left alone ("ok", "up")
ABBREVIATIONS = {"pls": "please", "plz": "please", "thx": "thanks"}  # texting, not typos
_TOKEN = re.compile(r"[a-z]+(?:['-][a-z]+)*|[^a-z\s]+")


@lru_cache(maxsize=4096)
def zipf(word: str) -> float:
    from wordfreq import zipf_frequency

    return zipf_frequency(word, "en")


def _deletes(word: str) -> set[str]:
    return {word[:i] + word[i + 1 :] for i in range(len(word))}


def _one_edit(a: str, b: str) -> bool:
    """Damerau-Levenshtein distance of exactly one (a != b)."""
    if a == b or abs(len(a) - len(b)) > 1:
        return False
    if len(a) == len(b):
        diff = [i for i in range(len(a)) if a[i] != b[i]]
        if len(diff) == 1:
            return True
        i, j = diff if len(diff) == 2 else (0, 0)
        return j == i + 1 and a[i] == b[j] and a[j] == b[i]
    short, long_ = (a, b) if len(a) < len(b) else (b, a)
    return any(long_[:i] + long_[i + 1 :] == short for i in range(len(long_)))


def words(text: str) -> list[str]:
    return re.findall(r"[a-z]+", text.lower())


class Speller:
    def __init__(self, known: Iterable[str]):
        self.known = frozenset(w for w in known if w.isalpha())
        self._index: dict[str, set[str]] = {}
        for word in self.known:
            for key in _deletes(word) | {word}:
                self._index.setdefault(key, set()).add(word)

    def correct_word(self, word: str, trust_known: bool = True) -> str:
        """``trust_known=False``: as if the word were not known (is a known word a typo of another?)."""
        if (
            (trust_known and word in self.known)
            or len(word) < MIN_LENGTH
            or not word.isalpha()
            or zipf(word) > MAX_ZIPF
        ):
            return word
        found = set()
        for key in _deletes(word) | {word}:
            found |= self._index.get(key, set())
        candidates = [c for c in found if _one_edit(word, c)]
        if not candidates:
            return word
        best = max(candidates, key=lambda c: (zipf(c), c))
        return best if zipf(best) - zipf(word) >= MIN_GAIN else word

    def correct(self, text: str) -> str:
        """The text, lower-cased, with typos fixed and split or hyphenated known words joined."""
        tokens = _TOKEN.findall(text.lower())
        out: list[str] = []
        for token in tokens:
            if "-" in token:
                joined = token.replace("-", "")
                out += [joined] if joined in self.known else token.split("-")
            else:
                out.append(token)
        merged: list[str] = []
        for token in out:
            if merged and merged[-1] not in self.known and merged[-1] + token in self.known:
                merged[-1] += token  # "counter clockwise" -> "counterclockwise"
            else:
                merged.append(token)
        fixed = [ABBREVIATIONS.get(t) or self.correct_word(t) for t in merged]
        text = " ".join(fixed)
        return re.sub(r" ([,.!?;:])", r"\1", text)
