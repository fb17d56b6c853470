import pytest

from lilac.app.messages import MAX_AUDIO_BYTES, MAX_BYTES, MessageError, parse


def test_valid_messages_are_normalised():
    assert parse('{"type": "input", "z": [0.5, -1]}') == {"type": "input", "z": [0.5, -1.0], "seq": 0}
    assert parse('{"type": "input", "z": [0.5, -1, 0]}')["z"] == [0.5, -1.0, 0.0]  # a 3-axis space
    assert parse('{"type": "reset", "task": "open-drawer"}')["seed"] is None
    assert parse('{"type": "record", "on": true}')["on"] is True
    assert parse('{"type": "frames", "on": false}') == {"type": "frames", "on": False}
    assert parse('{"type": "view", "yaw": 14.6}') == {"type": "view", "yaw": 14.6}
    assert parse('{"type": "say", "text": "' + "x" * 10_000 + '"}')["text"] == "x" * 10_000
    assert len(parse('{"type": "say", "text": "' + "\\u00e9" * 10_000 + '"}')["text"]) == 10_000
    assert parse(b"RIFF....WAVE") == {"type": "speech", "audio": b"RIFF....WAVE"}  # heard (or refused) later


@pytest.mark.parametrize(
    "raw, problem",
    [
        ('{"type": "input", "z": [NaN, 0]}', "finite"),
        ('{"type": "input", "z": [1.5, 0]}', "in \\[-1"),
        ('{"type": "input", "z": []}', "one to six numbers"),
        ('{"type": "input", "z": [0, 0, 0, 0, 0, 0, 0]}', "one to six numbers"),
        ('{"type": "reset", "seed": 4294967296}', "seed"),
        ('{"type": "view", "yaw": NaN}', "finite"),
        ('{"type": "view", "yaw": 1e9}', "yaw"),
        ('{"type": "frames", "on": "yes"}', "frames needs on"),
        ('{"type": "pop", "please": 1}', "unexpected field"),
        ("x" * (MAX_BYTES + 1), "over"),
        (bytes(MAX_AUDIO_BYTES + 1), "speech clip over"),
        ('{"type": "input", "z": [' + "9" * 400 + ", 0]}", "finite"),
        ('{"type": "input", "z": [' + "9" * 5000 + ", 0]}", "not JSON"),
        ('{"type": "say", "text": "\\ud800"}', "not valid Unicode"),
    ],
)
def test_malformed_messages_name_their_problem(raw, problem):
    with pytest.raises(MessageError, match=problem):
        parse(raw)
