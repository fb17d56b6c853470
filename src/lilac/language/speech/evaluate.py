"""``lilac language eval --speech``: spoken utterances against the same words typed.

For each clip: the words typed are matched (with the utterance in force, where there is one),
the clip is heard (``Transcriber.transcribe``, the decoder biased by ``prompt_for``), the words
chosen among its hypotheses (``choose``) and matched the same way. Reported:

- word error rate of the chosen words against the words said (after lower-casing, punctuation
  dropped and hyphens split), over the whole set and per group;
- the share of clips understood as their typed words: the same exemplar (so the same control
  space; two refusals are the same, whatever their reasons), and the same meaning (act and
  task, primitive or referent) - over all clips, over the commands (in-scene and acts), per
  group, voice, speed and noise level;
- latency from the clip to its understood match (decoding, trimming, the Whisper pass, the choice,
  matching), median and p90: the server's share of release-to-reply.
"""

from __future__ import annotations

import re
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from lilac.language.retrieval import ExemplarIndex, Match
from lilac.language.speech.audio import SpeechError
from lilac.language.speech.hearing import choose, prompt_for
from lilac.language.speech.testset import SpokenUtterance

COMMAND_GROUPS = ("in-scene", "act", "recorded")


def normal_words(text: str) -> list[str]:
    return re.findall(r"[a-z0-9']+", text.lower().replace("-", " "))


def word_edits(reference: list[str], hypothesis: list[str]) -> int:
    """Levenshtein distance in words (substitutions, insertions, deletions)."""
    previous = list(range(len(hypothesis) + 1))
    for i, ref in enumerate(reference, 1):
        current = [i]
        for j, hyp in enumerate(hypothesis, 1):
            current.append(min(previous[j] + 1, current[j - 1] + 1, previous[j - 1] + (ref != hyp)))
        previous = current
    return previous[-1]


def understood(index: ExemplarIndex, text: str, context: Match | None) -> Match:
    """What the words mean here, as the runtime resolves them ("the other cup" after its context)."""
    match = index.match(text, context)
    return index.resolve_other(match, context) if context is not None else match


def _same(a: Match, b: Match, by: str) -> bool:
    if not a.accepted or not b.accepted:
        return a.accepted == b.accepted
    return a.act == b.act and getattr(a, by) == getattr(b, by)


def evaluate_speech(
    index: ExemplarIndex, transcriber, clips: list[tuple[SpokenUtterance, Path]], progress: Callable | None = None
) -> dict:
    """Every clip heard and understood, compared with its typed words (see the module docstring)."""
    prompt = prompt_for(index)
    rows = []
    for item, path in clips:
        context = understood(index, item.context, None) if item.context else None
        typed = understood(index, item.text, context)
        start = time.perf_counter()
        try:
            heard = transcriber.transcribe(path, prompt)
            words, reason = choose(heard, index, context), heard.reason
        except SpeechError as exc:
            heard, words, reason = None, "", str(exc)
        spoken = understood(index, words, context)
        seconds = time.perf_counter() - start
        rows.append(
            {
                "item": item,
                "typed": typed,
                "spoken": spoken,
                "words": words,
                "reason": reason,
                "hypotheses": heard.hypotheses if heard else [],
                "edits": word_edits(normal_words(item.spoken), normal_words(words)),
                "reference_words": len(normal_words(item.spoken)),
                "seconds": seconds,
                "asr_ms": heard.milliseconds if heard else None,
            }
        )
        progress and progress()
    return summarise(rows, transcriber, prompt)


def _shares(rows: list[dict]) -> dict:
    edits = sum(r["edits"] for r in rows)
    words = sum(r["reference_words"] for r in rows)
    return {
        "clips": len(rows),
        "same_exemplar": round(float(np.mean([_same(r["typed"], r["spoken"], "exemplar") for r in rows])), 4),
        "same_meaning": round(float(np.mean([_same(r["typed"], r["spoken"], "meaning") for r in rows])), 4),
        "word_error_rate": round(edits / max(words, 1), 4),
    }


def _by(rows: list[dict], key: Callable[[dict], object]) -> dict:
    groups: dict[str, list[dict]] = {}
    for row in rows:
        groups.setdefault(str(key(row)), []).append(row)
    return {name: _shares(members) for name, members in sorted(groups.items())}


def summarise(rows: list[dict], transcriber, prompt: str) -> dict:
    if not rows:
        raise ValueError("no clips to evaluate")
    synthetic = [r for r in rows if r["item"].rendition is not None]
    latency = np.array([r["seconds"] for r in rows]) * 1000
    report = {
        "model": transcriber.name,
        "all": _shares(rows),
        "commands": _shares([r for r in rows if r["item"].group in COMMAND_GROUPS]),
        "by_group": _by(rows, lambda r: r["item"].group),
        "latency_ms_median": round(float(np.median(latency)), 1),
        "latency_ms_p90": round(float(np.percentile(latency, 90)), 1),
        "prompt": prompt,
        "misses": [
            {
                "text": r["item"].text,
                "spoken": r["item"].spoken,
                "heard": r["words"],
                "reason": r["reason"],
                "hypotheses": r["hypotheses"],
                "typed_as": _describe(r["typed"]),
                "heard_as": _describe(r["spoken"]),
                "rendition": r["item"].rendition.as_dict() if r["item"].rendition else "recorded",
            }
            for r in rows
            if not _same(r["typed"], r["spoken"], "exemplar")
        ],
    }
    if synthetic:
        report["by_voice"] = _by(synthetic, lambda r: r["item"].rendition.voice)
        report["by_speed"] = _by(synthetic, lambda r: r["item"].rendition.speed)
        report["by_noise"] = _by(synthetic, _noise)
    return report


def _noise(row: dict) -> str:
    snr = row["item"].rendition.snr_db
    return "clean" if snr is None else f"{snr:g} dB"


def _describe(match: Match) -> str:
    if not match.accepted:
        return "refused"
    return f"{match.act} {match.exemplar!r}" if match.exemplar else match.act
