import pytest

from lilac.language.acts import act_of, control_act
from lilac.language.hygiene import MAX_CHARACTERS, check


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        ("", "empty"),
        ("   \t  ", "empty"),
        ("x" * 10_000, "10000 characters long"),
        ("move\x00 left", "control characters"),
        ("go\u200b left", "control characters"),
        ("двигайся влево", "Cyrillic"),
        ("向左移动", "Cjk"),
        ("1234 !!", "no words"),
        (None, "expected text"),
    ],
)
def test_each_bad_input_gets_its_own_answer(text, reason):
    cleaned, problem = check(text)
    assert cleaned is None and reason in problem


def test_good_input_is_normalised():
    assert check("  no,   to the\tright ") == ("no, to the right", "")
    assert check("déplace à gauche")[0] == "déplace à gauche"  # Latin letters: left to retrieval to refuse
    assert check("a" * MAX_CHARACTERS)[0]


@pytest.mark.parametrize(
    ("text", "act"),
    [
        ("undo that", "undo"),
        ("never mind", "undo"),
        ("no, cancel that", "undo"),
        ("scratch that", "undo"),
        ("no, the other way", "reverse"),
        ("opposite direction", "reverse"),
        ("wrong way!", "reverse"),
        ("start over", "restart"),
        ("ok, from the beginning", "restart"),
        ("reset", "restart"),
        ("stop", "stop"),
        ("stop!", "stop"),
        ("freeze", "stop"),
        ("hold still please", "stop"),
    ],
)
def test_control_acts(text, act):
    assert control_act(text) == act


def test_other_utterances_are_instructions_or_corrections():
    assert control_act("stop at the bowl and pour") is None  # "stop" inside a sentence is no stop
    assert control_act("go to the other side of the table") is None
    assert act_of("open the drawer", "instruction") == "instruction"
    assert act_of("a bit to the left", "directional") == "correction"
    assert act_of("towards the knob", "referential") == "correction"
