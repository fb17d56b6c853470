"""Every utterance the generator uses, with its ground-truth kind, and the held-out paraphrases.

Kinds: ``instruction`` (a whole task), ``directional`` (a motion in the user's frame that needs no
knowledge of the scene) and ``referential`` (a motion towards a named object). The ground-truth
alpha of the paper's gating follows from the kind: 0 for directional, 1 otherwise. It is stored
apart from any alpha a labeler assigns, so labelers can be scored against it.

Directions are in the robot's base frame as a person standing behind the robot sees them: right is
-y, forward is +x (away from the robot), up is +z. Tilt and twist are rotations of the hand about
the base axes: tilt up/down about y, tilt left/right about x, twist about z (clockwise seen from
above is negative yaw).

Paraphrases that never appear in generated data are in ``lilac.data.heldout`` (a tune and a test
split) and ``lilac.data.out_of_scene``.
"""

from __future__ import annotations

from dataclasses import dataclass

KINDS = ("instruction", "directional", "referential")


def true_alpha(kind: str) -> float:
    """The paper's gating value for a kind of utterance: 0 needs no scene, 1 must be grounded."""
    if kind not in KINDS:
        raise ValueError(f"unknown utterance kind {kind!r}; expected one of {KINDS}")
    return 0.0 if kind == "directional" else 1.0


INSTRUCTIONS: dict[str, tuple[str, ...]] = {
    "clean-trash": (
        "throw the crumpled paper into the black trash bin",
        "throw away the piece of paper",
        "put the paper ball in the trash",
        "clean up the crumpled paper",
        "pick up the paper and drop it in the bin",
        "get rid of the paper ball",
        "toss the paper into the black bin",
        "put the trash in the garbage can",
        "throw the paper in the bin",
        "clear the paper off the desk into the trash",
        "dispose of the crumpled paper",
        "drop the wad of paper into the trash bin",
    ),
    "transfer-pen": (
        "put the blue marker in the metal tin holder",
        "move the blue marker into the tin",
        "take the blue pen off the shelf and put it in the holder",
        "transfer the blue marker to the pen holder",
        "place the blue marker in the metal cup",
        "pick up the blue marker and drop it in the tin",
        "put the blue pen away in the tin holder",
        "move the blue marker from the shelf to the tin",
        "store the blue marker in the metal holder",
        "grab the blue marker and put it in the tin can",
        "put away the blue marker",
        "the blue marker goes in the tin holder",
    ),
    "open-drawer": (
        "open the bottom drawer of the shelf",
        "open the drawer",
        "pull out the bottom drawer",
        "grab the knob and slide the drawer out",
        "open the lower drawer",
        "pull the drawer open by its knob",
        "slide open the bottom drawer",
        "open up the drawer on the shelf",
        "pull the bottom drawer out",
        "get the drawer open",
        "open the drawer under the shelf",
        "pull on the drawer knob to open it",
    ),
    "insert-book": (
        "pick up the book and insert it into the bookshelf",
        "put the book on the shelf",
        "put the book back in the bookshelf",
        "shelve the red book",
        "slide the book into the empty slot on the bookshelf",
        "grab the book by its spine and put it in the shelf",
        "place the book upright in the bookshelf",
        "put the red book away on the bookshelf",
        "insert the book into the gap on the shelf",
        "return the book to the bookshelf",
        "stand the book up in the bookshelf",
        "put the book next to the green book on the shelf",
    ),
    "water-plant": (
        "water the plant with the marbles in the yellow cup",
        "water the succulent",
        "pour the yellow cup into the white bowl",
        "use the yellow cup to water the plant",
        "pour the marbles into the bowl with the plant",
        "give the plant some water",
        "tip the yellow cup over the succulent",
        "empty the yellow cup into the plant bowl",
        "pick up the yellow cup and pour it on the plant",
        "water the plant in the white bowl",
        "pour the water from the yellow cup onto the succulent",
        "pour out the yellow cup over the plant",
    ),
}


@dataclass(frozen=True)
class Primitive:
    """A directional correction: a unit motion in one of the six end-effector axes."""

    name: str
    axis: int  # index into (dx, dy, dz, droll, dpitch, dyaw)
    sign: float
    phrasings: tuple[str, ...]


PRIMITIVES: tuple[Primitive, ...] = (
    Primitive(
        "right", 1, -1.0, ("no, to the right", "a bit to the right", "move right", "go right", "more to the right")
    ),
    Primitive("left", 1, 1.0, ("no, to the left", "a bit to the left", "move left", "go left", "more to the left")),
    Primitive(
        "forward", 0, 1.0, ("move forward", "go forward a bit", "further away", "push forward", "forward please")
    ),
    Primitive("backward", 0, -1.0, ("move back", "go backward a bit", "come back towards me", "back up", "pull back")),
    Primitive("up", 2, 1.0, ("move up", "go up a bit", "higher", "lift up", "raise the gripper")),
    Primitive("down", 2, -1.0, ("move down", "go down a bit", "lower", "down a little", "lower the gripper")),
    Primitive(
        "tilt up", 4, 1.0, ("tilt up", "tilt up a little bit", "angle the gripper up", "tip up", "point it up more")
    ),
    Primitive(
        "tilt down",
        4,
        -1.0,
        ("tilt down", "tilt down a little bit", "angle the gripper down", "tip down", "point it down more"),
    ),
    Primitive(
        "tilt left", 3, 1.0, ("tilt left", "tilt to the left a bit", "lean left", "roll left", "tip to the left")
    ),
    Primitive(
        "tilt right", 3, -1.0, ("tilt right", "tilt to the right a bit", "lean right", "roll right", "tip to the right")
    ),
    Primitive(
        "twist clockwise",
        5,
        -1.0,
        ("rotate clockwise", "twist clockwise", "turn it clockwise", "twist right", "rotate to the right"),
    ),
    Primitive(
        "twist counterclockwise",
        5,
        1.0,
        (
            "rotate counterclockwise",
            "twist counterclockwise",
            "turn it counterclockwise",
            "twist left",
            "rotate to the left",
        ),
    ),
)


def opposite(name: str) -> str | None:
    """The primitive along the same axis with the other sign ("right" -> "left"); None if unknown."""
    mine = next((p for p in PRIMITIVES if p.name == name), None)
    if mine is None:
        return None
    return next(p.name for p in PRIMITIVES if p.axis == mine.axis and p.sign == -mine.sign)


@dataclass(frozen=True)
class Referent:
    """A referential correction: move towards an object (a point of it, ``offset`` above)."""

    name: str
    target: str  # a name in ``lilac.world.sim.STATE_OBJECTS``
    offset: tuple[float, float, float]  # metres from the object's position
    phrasings: tuple[str, ...]


REFERENTS: tuple[Referent, ...] = (
    Referent(
        "blue marker",
        "blue_marker",
        (0.0, 0.0, 0.12),
        ("towards the blue marker", "go to the blue marker", "no, the blue one", "over to the blue pen"),
    ),
    Referent(
        "red marker",
        "red_marker",
        (0.0, 0.0, 0.12),
        ("towards the red marker", "go to the red marker", "no, the red one", "over to the red pen"),
    ),
    Referent(
        "knob",
        "drawer_knob",
        (-0.04, 0.0, 0.03),
        (
            "no, move down towards the knob on the drawer",
            "towards the knob",
            "go to the drawer knob",
            "over to the handle of the drawer",
        ),
    ),
    Referent(
        "bin",
        "trash_bin",
        (0.0, 0.0, 0.22),
        ("towards the bin", "over the trash bin", "go to the black bin", "move over the garbage"),
    ),
    Referent(
        "bowl",
        "bowl",
        (0.0, 0.0, 0.22),
        ("over the bowl", "towards the plant", "go to the white bowl", "move over the succulent"),
    ),
    Referent(
        "tin",
        "tin_holder",
        (0.0, 0.0, 0.20),
        ("towards the tin", "over the metal holder", "go to the tin can", "move over the pen holder"),
    ),
    Referent(
        "yellow cup",
        "yellow_cup",
        (0.0, 0.0, 0.16),
        ("towards the yellow cup", "go to the yellow cup", "no, the yellow one", "over to the yellow mug"),
    ),
    Referent(
        "green cup",
        "green_cup",
        (0.0, 0.0, 0.16),
        ("towards the green cup", "go to the green cup", "no, the green one", "over to the green mug"),
    ),
    Referent(
        "paper",
        "paper_ball",
        (0.0, 0.0, 0.10),
        ("towards the paper", "go to the crumpled paper", "over the paper ball", "to the trash on the desk"),
    ),
    Referent(
        "book",
        "book",
        (0.0, 0.08, 0.0),
        ("towards the book", "go to the red book", "over to the book's spine", "no, the book"),
    ),
    Referent(
        "bookshelf",
        "bookshelf_slot",
        (0.0, 0.12, 0.0),
        ("towards the bookshelf", "go to the shelf slot", "over to the empty slot", "move towards the bookcase"),
    ),
)


def training_utterances() -> list[tuple[str, str]]:
    """Every (text, kind) the generator may use, in a fixed order."""
    out = [(u, "instruction") for phrasings in INSTRUCTIONS.values() for u in phrasings]
    out += [(u, "directional") for p in PRIMITIVES for u in p.phrasings]
    out += [(u, "referential") for r in REFERENTS for u in r.phrasings]
    return out
