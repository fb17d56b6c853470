"""The study page's one message type, ``study``, validated as strictly as the app's own (``lilac.app.messages``).

    {"type": "study", "action": "answer", "step": 12, "item": "ease", "value": 6}

Every action but ``join``, ``show`` and ``leave`` names the step it is meant for, so a double
click or a message from a page that was showing an older step cannot act twice or on the wrong
step. Fields of the wrong JSON type, out of their generous bounds, or not allowed for the action
make the message malformed (the connection is closed, as for any malformed message). What is
well formed but not acceptable (an id that is not in the plan, an answer outside the scale, an
unknown item) is refused by the runner with a reason, and the page stays connected.
"""

from __future__ import annotations

from lilac.app.messages import MessageError

MAX_ID = 64  # characters; the plan's ids are a few
MAX_REASON = 200
MAX_STEP = 10_000
ACTIONS = {
    "join": {"participant"},  # the experimenter starts (or resumes) a participant
    "show": set(),  # send the current step's content again
    "leave": set(),  # the experimenter ends this participant's session (the log stays)
    "next": {"step"},
    "video": {"step"},  # the task video played to its end
    "start": {"step"},  # start the practice or trial episode
    "answer": {"step", "item", "value"},
    "submit": {"step"},
    "abort": {"step", "reason"},  # the experimenter ends the running episode; it counts as it stands
    "redo": {"step", "reason"},  # the experimenter runs the episode again (the earlier one is kept, marked)
    "score": {"step", "subtask", "done"},  # the experimenter scores a subtask (a robot without predicates)
}
REQUIRED = {"join": {"participant"}, "answer": {"item", "value"}, "score": {"subtask", "done"}}


def _string(message: dict, name: str, limit: int) -> str:
    value = message[name]
    if not isinstance(value, str) or len(value) > limit:
        raise MessageError(f"{name} must be a string of at most {limit} characters")
    try:
        value.encode("utf-8")
    except UnicodeEncodeError:
        raise MessageError(f"{name} is not valid Unicode") from None
    return value


def _integer(message: dict, name: str, low: int, high: int) -> int:
    value = message[name]
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise MessageError(f"{name} must be a whole number in [{low}, {high}]")
    return value


def parse_study(message: dict) -> dict:
    """The validated ``study`` message (``message`` is a JSON object with ``type`` "study")."""
    action = message.get("action")
    if not isinstance(action, str) or action not in ACTIONS:
        raise MessageError(f"a study message's action must be one of {', '.join(ACTIONS)}")
    allowed = ACTIONS[action]
    extra = set(message) - allowed - {"type", "action"}
    if extra:
        raise MessageError(f"unexpected field {sorted(extra)[0]!r} in a study {action} message")
    needed = (REQUIRED.get(action, set()) | ({"step"} & allowed)) - set(message)
    if needed:
        raise MessageError(f"a study {action} message needs {sorted(needed)[0]!r}")
    out: dict = {"type": "study", "action": action}
    if "step" in allowed:
        out["step"] = _integer(message, "step", 0, MAX_STEP)
    if action == "join":
        out["participant"] = _string(message, "participant", MAX_ID)
    if action == "answer":
        out["item"] = _string(message, "item", MAX_ID)
        out["value"] = _integer(message, "value", -1000, 1000)  # the scale's own bounds are the runner's
    if action in ("abort", "redo"):
        out["reason"] = _string(message, "reason", MAX_REASON) if "reason" in message else ""
    if action == "score":
        out["subtask"] = _string(message, "subtask", MAX_ID)
        if not isinstance(message["done"], bool):
            raise MessageError("done must be true or false")
        out["done"] = message["done"]
    return out
