"""What an utterance must be before it is understood at all: each failure gets its own answer."""

from __future__ import annotations

import unicodedata

MAX_CHARACTERS = 200  # a spoken or typed command; the 10,000-character paste is refused, not truncated


def check(text: object) -> tuple[str | None, str]:
    """(cleaned text, "") when usable, else (None, the reason in words a person understands)."""
    if not isinstance(text, str):
        return None, f"expected text, got {type(text).__name__}"
    if any(unicodedata.category(ch) in ("Cc", "Cf", "Co", "Cs") and ch not in "\t\n\r " for ch in text):
        return None, "the utterance contains control characters; type it again as plain text"
    cleaned = " ".join(text.split())
    if not cleaned:
        return None, "the utterance is empty; say what the robot should do"
    if len(cleaned) > MAX_CHARACTERS:
        return None, f"the utterance is {len(cleaned)} characters long; keep it under {MAX_CHARACTERS}"
    letters = [ch for ch in cleaned if ch.isalpha()]
    if not letters:
        return None, "the utterance has no words in it"
    foreign = [ch for ch in letters if not _latin(ch)]
    if len(foreign) > len(letters) / 3:
        script = unicodedata.name(foreign[0], "UNKNOWN").split(" ")[0].title()
        return None, f"only English is understood (this looks like {script} script)"
    return cleaned, ""


def _latin(ch: str) -> bool:
    return ch.isascii() or unicodedata.name(ch, "").startswith("LATIN")
