"""Instructions and corrections that name things which are not on the desk, in two splits.

People write them for other rooms (a kitchen, a workshop, an office, a playroom, a bathroom, a
garden, a lab): short and long, compound, with typos, sometimes beside an object that is on the desk
("put the banana in the bin"). The robot must refuse every one and say what it does not see; a
refusal counts as right only when it names one of the item's ``absent`` words.

``tune`` may be looked at while building the grounding (it also holds the issue's own example);
``test`` never is (``lilac.data.heldout`` explains the splits).
"""

from __future__ import annotations

from dataclasses import dataclass

from lilac.data.heldout import tables


@dataclass(frozen=True)
class OutOfScene:
    text: str
    kind: str  # instruction | correction
    setting: str  # kitchen | workshop | office | toys | home | lab | garden
    absent: tuple[str, ...]  # words naming what is not on the desk (any one, in a refusal, is right)


def _rows(setting: str, rows: tuple[tuple[str, str, str], ...]) -> tuple[OutOfScene, ...]:
    kinds = {"i": "instruction", "c": "correction"}
    return tuple(OutOfScene(text, kinds[k], setting, tuple(absent.split("|"))) for k, text, absent in rows)


def out_of_scene(split: str) -> tuple[OutOfScene, ...]:
    """Every out-of-scene item of a split."""
    return tuple(
        item
        for module in tables(split)
        for setting, rows in module.OUT_OF_SCENE.items()  # (i|c, text, absent words separated by |)
        for item in _rows(setting, rows)
    )
