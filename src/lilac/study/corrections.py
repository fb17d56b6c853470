"""Which correction a simulated operator says: the one that best explains what the space is missing.

The candidates are the paper's two kinds: the twelve directional primitives (one end-effector
axis, one sign) and the referents (move towards a named object). Each is a direction in
normalised action space; the operator says the one most aligned with the residual, the part of
the motion it wants that the current control space cannot produce. The words are always from the
test split (``lilac.phrases.heldout``), which nothing in the language layer was tuned on; when one
is misunderstood the operator tries the next. A directional word means the operator's own frame:
standing at ``stance`` degrees around the desk (``lilac.language.viewpoint``), its "right" is the
robot-frame motion ``viewpoint.direction("right", stance)``.

A person names only the things its task is about (``TASK_REFERENTS``), never the drawer knob
while throwing paper away because the knob happens to lie ahead. A referent's direction is what a
person means by "towards the bin" on a desk: the horizontal
direction from the hand to the object itself. It is not the point the data generator steered its
correction demonstrations to (``Referent.offset``, e.g. 22 cm above the bin's origin): the person
does not know how the corrections were demonstrated.

Two habits make the choice less than ideal, as a person's is (the realistic operator preset): it
may be noisy (``temperature``: the better a candidate explains the residual, the likelier it is
said, not certainly), and it may reach beyond the training vocabulary for a compound correction,
two directions at once ("down and to the left", ``compound.toml``), which no demonstration showed.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

from lilac.language.viewpoint import direction as viewer_direction
from lilac.phrases.heldout import phrasings_by_meaning
from lilac.phrases.training import PRIMITIVES, REFERENTS, opposite
from lilac.world.sim import DeskSim

MIN_ALIGNMENT = 0.35  # below this cosine no candidate explains the residual: say nothing
HEADING = 0.8  # a referent is named only when the wanted motion points at it this closely (cosine)
NEAR_REFERENT = 0.03  # metres: already over a referent, "towards it" means nothing


# What each task is about: the referents a person doing it may name (its object and its target).
TASK_REFERENTS = {
    "clean-trash": ("paper", "bin"),
    "transfer-pen": ("blue marker", "tin"),
    "open-drawer": ("knob",),
    "insert-book": ("book", "bookshelf"),
    "water-plant": ("yellow cup", "bowl"),
}


@dataclass(frozen=True)
class Candidate:
    meaning: str  # a primitive's or referent's name
    kind: str  # directional | referential | compound
    phrasings: tuple[str, ...]  # held-out ways to say it, tried in turn when one is misunderstood
    opposite: str | None = None  # the primitive with the other sign, for "the other way"
    parts: tuple[str, ...] = ()  # a compound's primitives: heard as either, the hand goes part of the way


_DIRECTIONAL = phrasings_by_meaning("test", "directional")
_REFERENTIAL = phrasings_by_meaning("test", "referential")


@cache
def compounds() -> tuple[Candidate, ...]:
    """The compound corrections of ``compound.toml``, each a pair of directional primitives."""
    path = Path(__file__).with_name("compound.toml")
    out = []
    for item in tomllib.loads(path.read_text())["compound"]:
        parts, phrasings = tuple(item["parts"]), tuple(item["phrasings"])
        if len(parts) != 2 or not set(parts) <= {p.name for p in PRIMITIVES} or not phrasings:
            raise ValueError(f"{path}: a compound needs two directional primitives and a phrasing, got {item}")
        out.append(Candidate(" and ".join(parts), "compound", phrasings, parts=parts))
    return tuple(out)


def referent_direction(sim: DeskSim, target: str, scale: np.ndarray) -> np.ndarray | None:
    """Unit direction (normalised units) from the hand towards ``target`` over the desk; None when above it."""
    offset = sim.position(target)[:2] - sim.tcp_pose()[0][:2]
    if np.linalg.norm(offset) < NEAR_REFERENT:
        return None
    direction = np.concatenate([offset / scale[:2], np.zeros(4)])
    return direction / np.linalg.norm(direction)


def direction(sim: DeskSim, candidate: Candidate, scale: np.ndarray, stance: float = 0.0) -> np.ndarray | None:
    """Where ``candidate`` moves the hand now, as the operator understands it (None: nowhere left to go)."""
    if candidate.kind == "directional":
        return viewer_direction(candidate.meaning, stance)
    if candidate.kind == "compound":
        both = sum(viewer_direction(part, stance) for part in candidate.parts)
        return both / np.linalg.norm(both)
    return referent_direction(sim, next(r.target for r in REFERENTS if r.name == candidate.meaning), scale)


def candidates(
    sim: DeskSim, scale: np.ndarray, stance: float = 0.0, task: str | None = None, compound: bool = False
) -> list[tuple[Candidate, np.ndarray]]:
    """Every correction the operator could say here (doing ``task``: only its referents; with
    ``compound``, the compound ones too), with its unit direction in normalised units."""
    out = [(c, direction(sim, c, scale, stance)) for c in compounds()] if compound else []
    for primitive in PRIMITIVES:
        if primitive.name in _DIRECTIONAL:
            phrasing = _DIRECTIONAL[primitive.name]
            candidate = Candidate(primitive.name, "directional", phrasing, opposite(primitive.name))
            out.append((candidate, viewer_direction(primitive.name, stance)))
    for referent in REFERENTS:
        if referent.name not in _REFERENTIAL or (task and referent.name not in TASK_REFERENTS[task]):
            continue
        heading = referent_direction(sim, referent.target, scale)
        if heading is not None:
            out.append((Candidate(referent.name, "referential", _REFERENTIAL[referent.name]), heading))
    return out


def choose(
    sim: DeskSim,
    residual: np.ndarray,
    want: np.ndarray,
    scale: np.ndarray,
    stance: float = 0.0,
    task: str | None = None,
    exclude: frozenset[str] = frozenset(),
    compound: bool = False,
    temperature: float = 0.0,
    rng: np.random.Generator | None = None,
) -> Candidate | None:
    """The candidate most aligned with ``residual``, or None if none is close (normalised units).

    A referent is a candidate only when it is where the operator is going over the desk (the
    horizontal part of ``want`` points at it): a person says "towards the bin" about the bin they
    are heading for, not about whatever happens to lie in the direction of the missing motion.
    Meanings in ``exclude`` (what just got the hand stuck here) are not said again. With a
    ``temperature`` above 0, one of the candidates that explain the residual at all is drawn from
    ``rng`` with odds exp(alignment / temperature).
    """
    norm, heading = float(np.linalg.norm(residual)), float(np.linalg.norm(want[:2]))
    if norm < 1e-9:
        return None
    scored = [
        (float(direction @ residual) / norm, c)
        for c, direction in candidates(sim, scale, stance, task, compound)
        if c.meaning not in exclude
        and (c.kind != "referential" or (heading > 1e-9 and float(direction @ want) / heading >= HEADING))
    ]
    scored = [(score, c) for score, c in scored if score >= MIN_ALIGNMENT]
    if not scored:
        return None
    if temperature <= 0 or rng is None:
        return max(scored, key=lambda pair: pair[0])[1]
    scores = np.array([score for score, _ in scored])
    odds = np.exp((scores - scores.max()) / temperature)
    return scored[int(rng.choice(len(scored), p=odds / odds.sum()))][1]
