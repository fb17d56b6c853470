"""Which correction a simulated operator says: the one that best explains what the space is missing.

The candidates are the paper's two kinds: the twelve directional primitives (one end-effector
axis, one sign) and the referents (move towards a named object). Each is a direction in
normalised action space; the operator says the one most aligned with the residual, the part of
the motion it wants that the current control space cannot produce. The words are always from the
test split (``lilac.data.heldout``), which nothing in the language layer was tuned on; when one
is misunderstood the operator tries the next. A directional word means the operator's own frame:
standing at ``stance`` degrees around the desk (``lilac.language.viewpoint``), its "right" is the
robot-frame motion ``viewpoint.direction("right", stance)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lilac.data.heldout import phrasings_by_meaning
from lilac.data.utterances import PRIMITIVES, REFERENTS, opposite
from lilac.language.viewpoint import direction as viewer_direction
from lilac.world.sim import DeskSim

MIN_ALIGNMENT = 0.35  # below this cosine no candidate explains the residual: say nothing
HEADING = 0.8  # a referent is named only when the wanted motion points at it this closely (cosine)
NEAR_REFERENT = 0.03  # metres: already at a referent, "towards it" means nothing


@dataclass(frozen=True)
class Candidate:
    meaning: str  # a primitive's or referent's name
    kind: str  # directional | referential
    phrasings: tuple[str, ...]  # held-out ways to say it, tried in turn when one is misunderstood
    opposite: str | None = None  # the primitive with the other sign, for "the other way"


_DIRECTIONAL = phrasings_by_meaning("test", "directional")
_REFERENTIAL = phrasings_by_meaning("test", "referential")


def candidates(sim: DeskSim, scale: np.ndarray, stance: float = 0.0) -> list[tuple[Candidate, np.ndarray]]:
    """Every correction the operator could say here, with its unit direction in normalised units."""
    out = []
    for primitive in PRIMITIVES:
        if primitive.name in _DIRECTIONAL:
            direction = viewer_direction(primitive.name, stance)
            phrasing = _DIRECTIONAL[primitive.name]
            out.append((Candidate(primitive.name, "directional", phrasing, opposite(primitive.name)), direction))
    tcp = sim.tcp_pose()[0]
    for referent in REFERENTS:
        if referent.name not in _REFERENTIAL:
            continue
        offset = sim.position(referent.target) + np.asarray(referent.offset) - tcp
        if np.linalg.norm(offset) < NEAR_REFERENT:
            continue
        direction = np.concatenate([offset / scale[:3], np.zeros(3)])
        direction /= np.linalg.norm(direction)
        out.append((Candidate(referent.name, "referential", _REFERENTIAL[referent.name]), direction))
    return out


def choose(
    sim: DeskSim, residual: np.ndarray, want: np.ndarray, scale: np.ndarray, stance: float = 0.0
) -> Candidate | None:
    """The candidate most aligned with ``residual``, or None if none is close (normalised units).

    A referent is a candidate only when it is where the operator is going (``want`` points at
    it): a person says "towards the bin" about the bin they are heading for, not about whatever
    happens to lie in the direction of the missing motion.
    """
    norm, heading = float(np.linalg.norm(residual)), float(np.linalg.norm(want))
    if norm < 1e-9 or heading < 1e-9:
        return None
    scored = [
        (float(direction @ residual) / norm, c)
        for c, direction in candidates(sim, scale, stance)
        if c.kind == "directional" or float(direction @ want) / heading >= HEADING
    ]
    score, best = max(scored, key=lambda pair: pair[0])
    return best if score >= MIN_ALIGNMENT else None
