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
    """Retrieval, alpha, dialogue acts and false accepts (chatter, out-of-scene) on the tune and test
    splits, with the threshold sweep."""

    data: Path = Path("out/data")
    """Dataset whose utterances are the exemplars."""
    split: Literal["tune", "test", "both"] = "both"
    """Which held-out split to report (the test split is never tuned on)."""
    threshold: float | None = None
    """Refuse below this score (default: the calibrated one)."""
    json: bool = False
    """Print one JSON object instead of text."""


def _encoder():
    from lilac.language.encoder import CachedEncoder, SentenceEncoder

    return CachedEncoder(SentenceEncoder())


def _require(data_dir: Path) -> None:
    """Checked before the encoder loads, so a mistyped path fails at once."""
    if not data_dir.exists():
        raise FileNotFoundError(f"{data_dir}: no such dataset (make one with `lilac data generate`)")


def _index(data_dir: Path, encoder, threshold: float | None = None):
    from lilac.data.dataset import load
    from lilac.language.retrieval import DEFAULT_THRESHOLD, ExemplarIndex, exemplars_from_dataset
    from lilac.world.vocabulary import desk_objects

    _require(data_dir)
    exemplars = exemplars_from_dataset(load(data_dir))
    if not exemplars:
        raise ValueError(f"{data_dir}: the dataset has no utterances")
    chosen = DEFAULT_THRESHOLD if threshold is None else threshold
    return ExemplarIndex.build(exemplars, encoder, chosen, objects=desk_objects())


def _labeler(args: LabelArgs, encoder):
    from lilac.language import gating

    if args.backend == "offline":
        from lilac.world.vocabulary import desk_objects

        return gating.OfflineLabeler(encoder, desk_objects())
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
    _require(args.data)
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
    from lilac.language.evaluate import evaluate
    from lilac.language.gating import OfflineLabeler
    from lilac.world.vocabulary import desk_objects

    _require(args.data)
    encoder = _encoder()
    index = _index(args.data, encoder, args.threshold)
    labeler = OfflineLabeler(encoder, desk_objects())
    splits = ("tune", "test") if args.split == "both" else (args.split,)
    report = {"exemplars": len(index.exemplars), "threshold": index.threshold}
    report.update({split: evaluate(index, labeler, split) for split in splits})
    if args.json:
        print(json.dumps(report))
    else:
        print(_eval_text(report, splits))
    return 0


_HEADLINES = (
    ("retrieval_accuracy", "in-scene retrieval"),
    ("alpha_accuracy", "alpha"),
    ("act_accuracy", "dialogue acts"),
    ("out_of_scene_false_accepts", "out-of-scene false accepts"),
    ("unrelated_false_accepts", "chatter false accepts"),
)


def _eval_text(report: dict, splits: tuple[str, ...]) -> str:
    lines = [f"{report['exemplars']} exemplars, threshold {report['threshold']:.2f}", ""]
    lines.append(f"{'':30}" + "".join(f"{s:>10}" for s in splits))
    for key, label in _HEADLINES:
        lines.append(f"{label:30}" + "".join(f"{100 * report[s][key]:9.1f}%" for s in splits))
    sizes = ", ".join(
        f"{s}: {report[s]['in_scene']} in-scene, {report[s]['acts']} acts, "
        f"{report[s]['out_of_scene']} out-of-scene, {report[s]['unrelated']} chatter"
        for s in splits
    )
    lines += [f"({sizes})", ""]
    for s in splits:
        r = report[s]
        lines.append(f"threshold sweep ({s}): threshold, retrieval, acts, out-of-scene / chatter accepted")
        for row in r["sweep"]:
            rates = [row[k] for k in ("retrieval_accuracy", "act_accuracy", "out_of_scene_false_accepts")]
            lines.append(
                f"  {row['threshold']:.2f}  "
                + "  ".join(f"{100 * v:5.1f}%" for v in rates)
                + f" / {100 * row['unrelated_false_accepts']:4.1f}%"
            )
        lines.append(f"misses ({s}):")
        lines += [
            f"  {m['text']!r}: expected {m['expected']}, got {m['got'] or m['act']} {m['why']}"
            for m in r["retrieval_misses"]
        ]
        lines += [f"  act {m['text']!r}: expected {m['expected']}, got {m['got']}" for m in r["act_misses"]]
        lines += [f"  out-of-scene accepted {m['text']!r} as {m['as']!r}" for m in r["out_of_scene_accepted"]]
        lines += [f"  chatter accepted {t!r}" for t in r["false_accepts"]]
        lines.append("")
    return "\n".join(lines)
