"""Paraphrases kept out of every generated dataset, in two splits: ``tune`` and ``test``.

- ``tune``: everything the language layer is allowed to look at while it is built: the synonyms and
  lexicons, the acceptance threshold, the dialogue-act examples and the object-word examples are
  chosen on it (and on the training phrasings). ``tests/data/test_heldout.py`` checks that every
  tuned word list only holds words that occur in the training phrasings or in this split.
- ``test``: never tuned on. ``lilac language eval`` reports it beside ``tune``; the simulated
  study's operator speaks only these words.

Each split has in-scene paraphrases (instructions, directional and referential corrections, some
with typos, some that need the utterance in force before them: "no, the other cup"), dialogue-act
paraphrases and unrelated chatter. The out-of-scene set (objects that are not on the desk) is in
``lilac.data.out_of_scene``.
"""

from __future__ import annotations

from dataclasses import dataclass

SPLITS = ("tune", "test")
ACT_NAMES = ("undo", "reverse", "restart", "stop")  # "pop" phrasings are undo: both pop the latest correction


@dataclass(frozen=True)
class Paraphrase:
    text: str
    kind: str  # instruction | directional | referential
    meaning: str  # a task, primitive or referent name (``lilac.data.utterances``)
    context: str | None = None  # the correction in force when it is said ("no, the other cup")


def _table(kind: str, rows: dict[str, tuple]) -> tuple[Paraphrase, ...]:
    """{meaning: (text or (text, context), ...)} as Paraphrases."""
    out = []
    for meaning, items in rows.items():
        for item in items:
            text, context = (item, None) if isinstance(item, str) else item
            out.append(Paraphrase(text, kind, meaning, context))
    return tuple(out)


# --- test: written before anything was tuned, never looked at while tuning -------------------------
_TEST_INSTRUCTIONS = {
    "clean-trash": (
        "please throw that crumpled ball of paper in the bin",
        "toss the paper wad into the black garbage bin",
        "can you put the scrunched up paper in the trash can",
        "get the paper ball off the table and into the bin",
        "bin the paper",
        "throw teh paper ball away",
    ),
    "transfer-pen": (
        "put the blue marker into the metal cup please",
        "move the blue pen from its stand into the tin",
        "pick up the blue marker pen and drop it into the tin can",
        "blue marker in the tin",
        "could you place the blue marker in the pen pot",
        "put the bleu marker in the tin",
    ),
    "open-drawer": (
        "pull the bottom drawer open",
        "open the drawer of the cabinet",
        "can you open that lower drawer for me",
        "slide the drawer out by the knob",
        "open the drawr",
        "grab the drawer handle and pull it open",
    ),
    "insert-book": (
        "put the red book into the bookcase",
        "shelve the book next to the green one",
        "pick the book up and slot it into the bookshelf",
        "place the red book in the empty space on the shelf",
        "put the book away",
        "put the book in the bookshefl",
    ),
    "water-plant": (
        "pour the marbles from the yellow cup into the plant's bowl",
        "water the little plant",
        "use the yellow cup to pour over the succulent",
        "tip the marbles out of the yellow cup onto the plant",
        "water the plnat with the yellow cup",
        "empty the yellow cup into the white bowl",
    ),
}
_TEST_DIRECTIONAL = {
    "right": ("scoot right a bit", "more right", "slide it over to the right", "to the rihgt please"),
    "left": ("slide left", "a touch more to the left", "go a bit further left", "move it lefft"),
    "forward": ("forwards a bit", "go further forward", "move ahead a little", "foward"),
    "backward": ("pull it back toward me", "move backwards", "a bit closer to me please", "bakc up a bit"),
    "up": ("up a bit", "move it upward", "go higher please", "raise up a little"),
    "down": ("down a bit more", "lower it down", "move downwards", "go lower a tiny bit"),
    "tilt up": ("tilt it upward", "tip the gripper up a little", "angle up", "tilt the hand up"),
    "tilt down": ("tilt it downward a bit", "angle down slightly", "tip the hand down", "tilt downwards"),
    "tilt left": ("tilt it to the left", "roll a bit to the left", "lean over left", "tilt leftwards"),
    "tilt right": ("tilt it to the right", "roll a little to the right", "lean over right", "tilt rightward"),
    "twist clockwise": (
        "rotate it clockwise a little",
        "twist the gripper clockwise",
        "turn clockwise",
        "a clockwise twist please",
    ),
    "twist counterclockwise": (
        "rotate counter-clockwise",
        "twist it anti-clockwise",
        "turn the hand counter clockwise",
        "spin counterclockwise a bit",
    ),
}
_TEST_REFERENTIAL = {
    "blue marker": (
        "go towards the blue pen",
        "the blue marker, please",
        ("no, the other marker", "towards the red marker"),
    ),
    "red marker": (
        "move toward the red pen",
        "over to the red marker instead",
        ("no, the other marker", "towards the blue marker"),
    ),
    "knob": ("go for the knob", "move to the drawer's knob", "towards the handle on the drawer"),
    "bin": ("move over to the bin", "go above the trash can", "towards the garbage bin"),
    "bowl": ("go over the white bowl", "towards the plant bowl", "over the plant please"),
    "tin": ("go over the tin", "towards the metal tin", "move above the tin can"),
    "yellow cup": (
        "go to the yellow one",
        "over to the yellow cup please",
        ("no, the other cup", "towards the green cup"),
    ),
    "green cup": ("go to the green one", "move towards the green cup", ("no, the other cup", "towards the yellow cup")),
    "paper": ("go to the paper ball", "towards the crumpled paper ball", "over to the piece of paper"),
    "book": ("the red book please", "move toward the book", "over the book"),
    "bookshelf": ("go to the bookshelf", "move to the empty slot in the bookshelf", "towards the gap on the shelf"),
}
_TEST_ACTS = {
    "undo": (
        "undo",
        "undo the last correction",
        "revert that",
        "take that back please",
        "no, undo it",
        "cancel the last one",
        "remove that correction",
        "ignore that last one",
        "pop that",
        "pop the last correction",
        "get rid of that correction",
    ),
    "reverse": (
        "the other direction",
        "no, opposite",
        "wrong direction",
        "reverse direction",
        "go the opposite way",
        "other way please",
        "no the other way round",
        "flip the direction",
        "switch direction",
        "no, invert that",
    ),
    "restart": (
        "start from scratch",
        "reset",
        "let's start again",
        "begin again",
        "clear everything",
        "back to the original plan",
        "remove all the corrections",
        "go back to the start",
        "restart",
        "from the top",
    ),
    "stop": (
        "stop!",
        "halt now",
        "freeze!",
        "hold it there",
        "stay still",
        "don't move",
        "wait a second",
        "pause",
        "stop right there",
        "hang on",
    ),
}
_TEST_UNRELATED = (
    "what's on tv tonight",
    "remind me to call the dentist",
    "how much does a house cost",
    "i think it will rain",
    "who won the football game",
    "order a pizza",
    "set an alarm for seven",
    "what's your favourite colour",
    "the bus is late again",
    "spell necessary",
    "read me the news",
    "are you a real person",
    "my back hurts",
    "how do you say thank you in french",
    "open a new browser tab",
    "turn the music down",
    "it is cold in here",
    "where did I park my car",
    "zzzz",
    "qwertyuiop",
    "je ne sais pas",
    "wo ist der bahnhof",
    "happy new year",
    "can you dance",
    "what is two plus two",
    "schedule a meeting for monday",
    "I'm bored",
    "show me pictures of cats",
    "good night",
    "nice weather today",
)

# --- tune: the previous held-out set (already looked at while building retrieval) and additions ----
_TUNE_INSTRUCTIONS = {
    "clean-trash": (
        "chuck the paper ball in the rubbish bin",
        "could you bin that scrap of paper",
        "throw the paper balll in the trash",
        "pick up the crumpled paper and put it in the black bin please",
    ),
    "transfer-pen": (
        "drop the blue felt tip into the metal pot",
        "stick the blue pen in the tin please",
        "put the blue markr in the tin holder",
        "take the blue marker and put it into the metal holder",
    ),
    "open-drawer": (
        "yank the lowest drawer open",
        "open that drawer at the bottom for me",
        "open the drawer plaese",
        "grab the knob of the bottom drawer and pull it out",
    ),
    "insert-book": (
        "file the book back onto the bookcase",
        "put that book in its place on the shelf",
        "put the red book on the bookshelff",
        "pick up the red book and stand it in the gap on the shelf",
    ),
    "water-plant": (
        "sprinkle the marbles over the succulent",
        "tip the yellow mug out over the plant",
        "water the plant using the yelow cup",
        "grab the yellow cup and pour the marbles into the white bowl",
    ),
}
_TUNE_DIRECTIONAL = {
    "right": ("nudge it a touch to the right", "shift it rightwards", "over to the right side", "go rigth"),
    "left": ("slide over to your left", "shift it leftwards", "over to the left side", "a bit to the lefft"),
    "forward": ("scoot forward", "away from me a bit", "a little further forward", "move forwrd"),
    "backward": ("bring it back a little", "closer to me", "come back a bit", "move bakc"),
    "up": ("a little higher please", "raise it a bit", "bring it up", "go upp"),
    "down": ("drop down a bit", "lower it a touch", "bring it down", "move donw"),
    "tilt up": ("angle it upwards", "point the fingers up a bit", "pitch it up"),
    "tilt down": ("angle it downwards a tad", "point the fingers down a bit", "pitch it down"),
    "tilt left": ("lean it over to the left", "roll it to the left a bit", "bank it left"),
    "tilt right": ("lean it to the right side", "roll it over to the right", "bank it right"),
    "twist clockwise": ("spin it clockwise a bit", "turn the wrist clockwise", "give it a clockwise turn"),
    "twist counterclockwise": (
        "spin it anticlockwise",
        "turn the wrist anticlockwise",
        "give it a counterclockwise turn",
    ),
}
_TUNE_REFERENTIAL = {
    "blue marker": (
        "head for the blue felt tip",
        "reach for the blue pen",
        ("the other marker", "towards the red marker"),
    ),
    "red marker": (
        "aim for the red pen instead",
        "reach for the red felt tip",
        ("the other pen", "towards the blue marker"),
    ),
    "knob": ("get closer to the drawer handle", "aim for the drawer handle"),
    "bin": ("over the rubbish bin", "head for the wastebasket"),
    "bowl": ("move above the plant pot", "over to the succulent"),
    "tin": ("head over to the metal pot", "aim for the tin pot"),
    "yellow cup": ("the yellow mug, not that", "reach for the yellow mug", ("the other mug", "towards the green cup")),
    "green cup": ("go near the green mug", "aim for the green mug", ("no, the other one", "towards the yellow cup")),
    "paper": ("go for the paper scrap", "reach for the scrap of paper"),
    "book": ("closer to the book", "head for the hardback"),
    "bookshelf": ("head to the bookcase gap", "aim for the gap in the bookcase"),
}
_TUNE_ACTS = {
    "undo": (
        "undo that",
        "never mind",
        "cancel that",
        "scratch that",
        "forget that",
        "take it back",
        "not that one",
        "go back to before",
        "undo the last one",
        "pop it",
        "drop that correction",
        "that's wrong, undo",
    ),
    "reverse": (
        "the other way",
        "no, the opposite direction",
        "reverse it",
        "wrong way",
        "backwards from that",
        "the other way around",
        "no, other direction",
        "opposite way please",
        "turn that around",
        "the reverse of that",
    ),
    "restart": (
        "start over",
        "start again",
        "from the beginning",
        "reset everything",
        "back to the instruction",
        "clear all corrections",
        "let's begin from the start",
        "forget all the corrections",
        "go back to the beginning",
        "wipe the corrections",
    ),
    "stop": (
        "stop",
        "stop moving",
        "halt",
        "freeze",
        "hold still",
        "keep still",
        "wait",
        "hold on",
        "stop now",
        "stay there",
        "pause for a moment",
        "no, stop",
    ),
}
# Chatter, requests it cannot do, other languages in Latin letters, keyboard noise.
_TUNE_UNRELATED = (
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

_PARAPHRASES = {
    "tune": (
        _table("instruction", _TUNE_INSTRUCTIONS)
        + _table("directional", _TUNE_DIRECTIONAL)
        + _table("referential", _TUNE_REFERENTIAL)
    ),
    "test": (
        _table("instruction", _TEST_INSTRUCTIONS)
        + _table("directional", _TEST_DIRECTIONAL)
        + _table("referential", _TEST_REFERENTIAL)
    ),
}
_ACTS = {"tune": _TUNE_ACTS, "test": _TEST_ACTS}
_UNRELATED = {"tune": _TUNE_UNRELATED, "test": _TEST_UNRELATED}


def _check(split: str) -> str:
    if split not in SPLITS:
        raise ValueError(f"unknown split {split!r}; expected one of {SPLITS}")
    return split


def paraphrases(split: str, kind: str | None = None) -> tuple[Paraphrase, ...]:
    """In-scene paraphrases of a split (optionally of one kind)."""
    return tuple(p for p in _PARAPHRASES[_check(split)] if kind is None or p.kind == kind)


def act_phrasings(split: str) -> tuple[tuple[str, str], ...]:
    """(text, act) of a split's dialogue-act paraphrases."""
    return tuple((text, act) for act, texts in _ACTS[_check(split)].items() for text in texts)


def unrelated(split: str) -> tuple[str, ...]:
    """Sentences that mean nothing to this robot."""
    return _UNRELATED[_check(split)]


def phrasings_by_meaning(split: str, kind: str) -> dict[str, tuple[str, ...]]:
    """{meaning: its phrasings} of one kind, without the ones that need a context."""
    out: dict[str, tuple[str, ...]] = {}
    for p in paraphrases(split, kind):
        if p.context is None:
            out[p.meaning] = out.get(p.meaning, ()) + (p.text,)
    return out
