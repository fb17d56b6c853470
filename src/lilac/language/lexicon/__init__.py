"""Which English nouns name physical things: WordNet 3.0's verdict, distilled.

``things.txt.gz`` lists the nouns whose senses mostly name something one could put on a desk
(built by ``scripts/wordnet-things.py``, which says how; WordNet's licence is beside it). The
grounder asks it about nouns it does not know, beside the encoder's vote: a vote of nearest
example words places "nails", "gloves" or "telly" among the robot's own words (finger, hand,
turn), while WordNet knows them as things.
"""

from __future__ import annotations

import gzip
from functools import cache
from importlib import resources

# WordNet's own detachment rules for noun inflections (its "morphy"), and the -ves plurals its
# exception list holds ("knives", "leaves").
_SUFFIXES = (("ses", "s"), ("xes", "x"), ("zes", "z"), ("ches", "ch"), ("shes", "sh"), ("men", "man"),
             ("ies", "y"), ("ves", "f"), ("ves", "fe"), ("s", ""))  # fmt: skip


@cache
def _things() -> frozenset[str]:
    data = resources.files(__package__).joinpath("things.txt.gz").read_bytes()
    return frozenset(gzip.decompress(data).decode().split())


def singulars(word: str) -> list[str]:
    """The word and every singular its inflection may detach to ("boxes": boxes, boxe, box)."""
    return [word] + [
        word[: -len(suffix)] + base
        for suffix, base in _SUFFIXES
        if word.endswith(suffix) and len(word) > len(suffix) + 1
    ]


def names_a_thing(word: str) -> bool:
    """True when WordNet knows ``word`` (or the singular it inflects) as mostly a physical thing."""
    things = _things()
    return any(form in things for form in singulars(word.lower()))
