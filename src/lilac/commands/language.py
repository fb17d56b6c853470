"""``lilac language label | match | eval``: gate, retrieve and measure utterances."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal

import tyro


@dataclass
class LabelArgs:
    """Label utterances with alpha (0: needs no scene, 1: must be grounded) and a dialogue act."""

    texts: Annotated[list[str], tyro.conf.Positional]
    """Utterances to label."""
    backend: Literal["offline", "llm", "manual"] = "offline"
    """offline: built-in few-shot classifier; llm: an OpenAI-compatible server; manual: a dataset's labels."""
    data: Path | None = None
    """Dataset whose labels the manual backend uses."""
    base_url: str | None = None
    """llm backend: server URL (default: $OPENAI_BASE_URL)."""
    model: str | None = None
    """llm backend: model name (default: $OPENAI_MODEL)."""
    json: bool = False
    """Print one JSON object."""


@dataclass
class MatchArgs:
    """Map utterances to their nearest training exemplar, or refuse them."""

    texts: Annotated[list[str], tyro.conf.Positional]
    """Utterances to match."""
    data: Path = Path("out/data")
    """Dataset whose utterances are the exemplars."""
    threshold: float | None = None
    """Refuse below this score (default: the calibrated one)."""
    json: bool = False
    """Print one JSON object."""


@dataclass
class EvalArgs:
    """Labeler accuracy (training and held-out), retrieval accuracy, false accepts, threshold sweep."""

    data: Path = Path("out/data")
    """Dataset whose utterances are the exemplars."""
    json: bool = False
    """Print one JSON object."""


def _encoder():
    from lilac.language.encoder import CachedEncoder, SentenceEncoder

    return CachedEncoder(SentenceEncoder())


def _index(data_dir: Path, encoder, threshold: float | None = None):
    from lilac.data.dataset import load
    from lilac.language.retrieval import DEFAULT_THRESHOLD, ExemplarIndex, exemplars_from_dataset

    if not data_dir.exists():
        raise FileNotFoundError(f"{data_dir}: no such dataset (make one with `lilac data generate`)")
    exemplars = exemplars_from_dataset(load(data_dir))
    if not exemplars:
        raise ValueError(f"{data_dir}: the dataset has no utterances")
    return ExemplarIndex.build(exemplars, encoder, DEFAULT_THRESHOLD if threshold is None else threshold)


def _labeler(args: LabelArgs, encoder):
    from lilac.language import gating

    if args.backend == "offline":
        return gating.OfflineLabeler(encoder)
    if args.backend == "llm":
        return gating.LLMLabeler(args.base_url, model=args.model)
    if args.data is None:
        raise ValueError("the manual backend needs --data DIR (its utterances carry their labels)")
    return gating.ManualLabeler({e.text: e.alpha for e in _index(args.data, encoder).exemplars})


def run_label(args: LabelArgs) -> int:
    from lilac.data.utterances import training_utterances, true_alpha
    from lilac.language import hygiene
    from lilac.language.gating import LabelerError
    from lilac.language.retrieval import Exemplar, ExemplarIndex, meaning_of

    encoder = _encoder()
    labeler = _labeler(args, encoder)
    # The act (instruction or correction) comes from the nearest of the built-in phrasings.
    known = [Exemplar(t, k, true_alpha(k), meaning_of(t, k)) for t, k in training_utterances()]
    acts = ExemplarIndex.build(known, encoder, threshold=-1.0)
    out = []
    for text in args.texts:
        cleaned, problem = hygiene.check(text)
        if cleaned is None:
            out.append({"text": text[:80], "alpha": None, "act": "none", "reason": problem})
            continue
        act = acts.match(cleaned).act
        if act not in ("instruction", "correction"):
            out.append({"text": cleaned, "alpha": None, "act": act})  # undo, reverse... move nothing themselves
            continue
        try:
            alpha = labeler.label([cleaned])[0]
        except LabelerError as exc:
            raise RuntimeError(str(exc)) from None
        out.append({"text": cleaned, "alpha": alpha, "act": act})
    if args.json:
        print(json.dumps({"labels": out}))
    else:
        for row in out:
            print(
                f"{row['alpha']!s:>5}  {row['act']:<11} {row['text']}"
                + (f"  ({row['reason']})" if row.get("reason") else "")
            )
    return 0


def run_match(args: MatchArgs) -> int:
    index = _index(args.data, _encoder(), args.threshold)
    rows = []
    for text in args.texts:
        m = index.match(text)
        rows.append(
            {
                k: getattr(m, k)
                for k in ("text", "act", "exemplar", "similarity", "accepted", "alpha", "suggestions", "reason")
            }
        )
    if args.json:
        print(json.dumps({"matches": rows}))
    else:
        for r in rows:
            verdict = f"-> {r['exemplar']!r} ({r['similarity']:.2f}, alpha {r['alpha']})" if r["exemplar"] else r["act"]
            if not r["accepted"]:
                verdict = f"{r['reason']}; try: {', '.join(repr(s) for s in r['suggestions'])}"
            print(f"{r['text']!r}: {verdict}")
    return 0


def run_eval(args: EvalArgs) -> int:
    from lilac.data.utterances import training_utterances
    from lilac.language.evaluate import calibrate, held_out, labeler_accuracy, retrieval
    from lilac.language.gating import OfflineLabeler

    encoder = _encoder()
    index = _index(args.data, encoder)
    labeler = OfflineLabeler(encoder)
    train_acc, train_wrong = labeler_accuracy(labeler, training_utterances())
    held_acc, held_wrong = labeler_accuracy(labeler, [(t, k) for t, k, _ in held_out()])
    report = {
        "exemplars": len(index.exemplars),
        "threshold": index.threshold,
        "alpha_accuracy_training": round(train_acc, 4),
        "alpha_accuracy_held_out": round(held_acc, 4),
        "alpha_mistakes": train_wrong + held_wrong,
        **retrieval(index),
        "calibration": calibrate(index),
    }
    if args.json:
        print(json.dumps(report))
    else:
        for key, value in report.items():
            print(f"{key}: {value}")
    return 0
