"""Paraphrases kept out of every generated dataset, in two splits: ``tune`` and ``test``.

- ``tune`` (``lilac.data.splits.tune_*``, one module per writer): everything the language layer is
  allowed to look at while it is built: the synonyms and lexicons, the acceptance threshold, the
  dialogue-act examples and the object-word examples are chosen on it (and on the training
  phrasings), and its paraphrases are retrieval's few-shot support (``lilac.language.support``).
  Each item knows its writer (``source``), so tune can be scored writer by writer with the other
  writers' items as support: a new writer's words, as the test split's are.
  ``tests/data/test_heldout.py`` checks that every tuned word list only holds words that occur in
  the training phrasings or in this split.
- ``test`` (``lilac.data.splits.test``): never tuned on, written by someone who had not seen the
  language layer. ``lilac language eval`` reports it beside ``tune``; the simulated study's
  operator speaks only these words. A test split whose numbers have been read while building is
  retired into ``tune`` (``test.py`` becomes the next ``tune_N.py``) and a fresh one written.

Each split has in-scene paraphrases (instructions, directional and referential corrections, some
with typos, some that need the utterance in force before them: "no, the other cup"), dialogue-act
paraphrases and unrelated chatter. The out-of-scene set (objects that are not on the desk) is in
``lilac.data.out_of_scene``.
"""

from __future__ import annotations

from dataclasses import dataclass

from lilac.data.splits import (
    test,
    tune_0,
    tune_1,
    tune_2,
    tune_3,
    tune_4,
    tune_5,
    tune_6,
    tune_7,
    tune_8,
    tune_9,
    tune_10,
    tune_11,
    tune_12,
    tune_13,
)

SPLITS = ("tune", "test")
ACT_NAMES = ("undo", "reverse", "restart", "stop")  # "pop" phrasings are undo: both pop the latest correction


@dataclass(frozen=True)
class Paraphrase:
    text: str
    kind: str  # instruction | directional | referential
    meaning: str  # a task, primitive or referent name (``lilac.data.utterances``)
    context: str | None = None  # the correction in force when it is said ("no, the other cup")
    source: str = "test"  # the module (writer) it comes from: tune_0, tune_1, ... or test


def _table(kind: str, rows: dict[str, tuple], source: str) -> tuple[Paraphrase, ...]:
    """{meaning: (text or (text, context), ...)} as Paraphrases."""
    out = []
    for meaning, items in rows.items():
        for item in items:
            text, context = (item, None) if isinstance(item, str) else item
            out.append(Paraphrase(text, kind, meaning, context, source))
    return tuple(out)


_MODULES = {
    "tune": (
        tune_0,
        tune_1,
        tune_2,
        tune_3,
        tune_4,
        tune_5,
        tune_6,
        tune_7,
        tune_8,
        tune_9,
        tune_10,
        tune_11,
        tune_12,
        tune_13,
    ),
    "test": (test,),
}


def source_name(module) -> str:
    return module.__name__.rsplit(".", 1)[-1]


def _paraphrases(module) -> tuple[Paraphrase, ...]:
    name = source_name(module)
    return (
        _table("instruction", module.INSTRUCTIONS, name)
        + _table("directional", module.DIRECTIONAL, name)
        + _table("referential", module.REFERENTIAL, name)
    )


_PARAPHRASES = {split: sum((_paraphrases(m) for m in modules), ()) for split, modules in _MODULES.items()}


def _check(split: str) -> str:
    if split not in SPLITS:
        raise ValueError(f"unknown split {split!r}; expected one of {SPLITS}")
    return split


def tables(split: str) -> tuple:
    """The split's table modules, one per writer."""
    return _MODULES[_check(split)]


def paraphrases(split: str, kind: str | None = None) -> tuple[Paraphrase, ...]:
    """In-scene paraphrases of a split (optionally of one kind)."""
    return tuple(p for p in _PARAPHRASES[_check(split)] if kind is None or p.kind == kind)


def act_phrasings(split: str) -> tuple[tuple[str, str], ...]:
    """(text, act) of a split's dialogue-act paraphrases."""
    return tuple((text, act) for m in tables(split) for act, texts in m.ACTS.items() for text in texts)


def unrelated(split: str) -> tuple[str, ...]:
    """Sentences that mean nothing to this robot."""
    return tuple(text for m in tables(split) for text in m.UNRELATED)


def source_of(text: str) -> str | None:
    """The tune writer an act phrasing or chatter sentence comes from (None: not in tune)."""
    return _SOURCES.get(text)


_SOURCES = {
    text: source_name(m)
    for m in _MODULES["tune"]
    for text in (*(t for texts in m.ACTS.values() for t in texts), *m.UNRELATED)
}


def phrasings_by_meaning(split: str, kind: str) -> dict[str, tuple[str, ...]]:
    """{meaning: its phrasings} of one kind, without the ones that need a context."""
    out: dict[str, tuple[str, ...]] = {}
    for p in paraphrases(split, kind):
        if p.context is None:
            out[p.meaning] = out.get(p.meaning, ()) + (p.text,)
    return out
