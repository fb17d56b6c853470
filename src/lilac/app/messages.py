"""Every message a page may send, validated before anything acts on it.

A message is one JSON object of at most ``MAX_BYTES`` with a ``type`` and that type's fields, of
the right JSON types and ranges (``pong`` answers the server's ``ping``, echoing its id), or one
binary message of at most ``MAX_AUDIO_BYTES``: a push-to-talk clip (``speech``). Anything else
raises ``MessageError``; the server then closes that one connection. An over-long *utterance* is
not malformed: it reaches the language layer, which refuses it with a one-line reason, as the
page deserves; so does a clip that is too long, silent or not audio (``lilac.language.speech``).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable

MAX_TEXT = 12_000  # characters; the language layer refuses anything over 200 with a reason
MAX_BYTES = 6 * MAX_TEXT + 1024  # room for MAX_TEXT characters however JSON escapes them
SEED_LIMIT = 2**32
PING_LIMIT = 2**31  # ping ids the server draws
STICK_SIZES = range(1, 7)  # a latent space's axes (2 for the paper's stick); 6 in teleop (x, y, z, roll, pitch, yaw)
MAX_AUDIO_BYTES = 512 * 1024  # a 16 s WAV at 16 kHz; the page's Opus clips take about 4 KB a second
YAW_LIMIT = 360.0  # degrees either way: the page sends its camera's yaw in [0, 360)


class MessageError(ValueError):
    """A malformed message: the connection that sent it is closed."""


def _number(value, name: str, low: float, high: float) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise MessageError(f"{name} must be a finite number")
    try:
        finite = math.isfinite(value)
    except OverflowError:  # an integer too large for a float
        finite = False
    if not finite:
        raise MessageError(f"{name} must be a finite number")
    if not low <= value <= high:
        raise MessageError(f"{name} must be in [{low}, {high}]")
    return float(value)


def _fields(message: dict, allowed: set[str]) -> None:
    extra = set(message) - allowed - {"type"}
    if extra:
        raise MessageError(f"unexpected field {sorted(extra)[0]!r} in a {message['type']} message")


def parse(raw: str | bytes, extra: dict[str, Callable[[dict], dict]] | None = None) -> dict:
    """The validated message, with defaults filled in. A binary message is a push-to-talk clip.
    ``extra``: type -> validator of the message types a mode of the app adds (the human study's
    ``study``), held to the same rules."""
    if isinstance(raw, bytes | bytearray):
        if len(raw) > MAX_AUDIO_BYTES:
            raise MessageError(f"a speech clip over {MAX_AUDIO_BYTES} bytes")
        return {"type": "speech", "audio": bytes(raw)}
    try:
        size = len(raw.encode("utf-8"))
    except UnicodeEncodeError:
        raise MessageError("the message is not valid UTF-8 text") from None
    if size > MAX_BYTES:
        raise MessageError(f"message over {MAX_BYTES} bytes")
    try:
        message = json.loads(raw, parse_constant=lambda name: math.nan)
    except (ValueError, RecursionError) as exc:  # JSONDecodeError, and integers too long to parse
        raise MessageError(f"not JSON: {str(exc)[:80]}") from None
    if not isinstance(message, dict) or not isinstance(message.get("type"), str):
        raise MessageError("a message is a JSON object with a string 'type'")
    kind = message["type"]
    if extra and kind in extra:
        return extra[kind](message)
    if kind == "input":
        _fields(message, {"z", "seq"})
        z = message.get("z")
        if not isinstance(z, list) or len(z) not in STICK_SIZES:
            raise MessageError("z must be a list of one to six numbers, one per stick axis")
        seq = message.get("seq", 0)
        if isinstance(seq, bool) or not isinstance(seq, int) or not 0 <= seq < 2**53:
            raise MessageError("seq must be a non-negative integer")
        return {"type": kind, "z": [_number(v, "z", -1.0, 1.0) for v in z], "seq": seq}
    if kind == "say":
        _fields(message, {"text"})
        text = message.get("text")
        if not isinstance(text, str) or len(text) > MAX_TEXT:
            raise MessageError(f"text must be a string of at most {MAX_TEXT} characters")
        try:
            text.encode("utf-8")
        except UnicodeEncodeError:  # a lone surrogate, escaped in the JSON
            raise MessageError("text is not valid Unicode") from None
        return {"type": kind, "text": text}
    if kind == "gripper":
        _fields(message, {"command"})
        if message.get("command") not in ("close", "open", "toggle"):
            raise MessageError("gripper command must be close, open or toggle")
        return {"type": kind, "command": message["command"]}
    if kind == "reset":
        _fields(message, {"task", "seed", "condition"})
        out = {"type": kind, "task": message.get("task"), "condition": message.get("condition"), "seed": None}
        for name in ("task", "condition"):
            if out[name] is not None and (not isinstance(out[name], str) or len(out[name]) > 64):
                raise MessageError(f"{name} must be a short string")
        if message.get("seed") is not None:
            seed = message["seed"]
            if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < SEED_LIMIT:
                raise MessageError(f"seed must be an integer in [0, {SEED_LIMIT})")
            out["seed"] = seed
        return out
    if kind in ("record", "frames"):  # frames: a page without WebGL asks for the server-rendered view
        _fields(message, {"on"})
        if not isinstance(message.get("on"), bool):
            raise MessageError(f"{kind} needs on: true or false")
        return {"type": kind, "on": message["on"]}
    if kind == "view":  # the page's camera moved: where the person looks from
        _fields(message, {"yaw"})
        return {"type": kind, "yaw": _number(message.get("yaw"), "yaw", -YAW_LIMIT, YAW_LIMIT)}
    if kind == "pop":
        _fields(message, set())
        return {"type": kind}
    if kind == "pong":
        _fields(message, {"id"})
        ping = message.get("id")
        if isinstance(ping, bool) or not isinstance(ping, int) or not 0 <= ping < PING_LIMIT:
            raise MessageError(f"a pong's id must be an integer in [0, {PING_LIMIT})")
        return {"type": kind, "id": ping}
    raise MessageError(f"unknown message type {kind[:40]!r}")
