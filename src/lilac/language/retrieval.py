"""Exemplar retrieval ("unnatural language processing"), with the right to say "not understood".

As in the paper, an incoming utterance is mapped to its nearest training exemplar and the model
sees the exemplar, so small variations of wording cannot make the robot behave erratically.
Unlike the original, a match below ``threshold`` cosine similarity is refused: the control space
does not change and the person is told so, with the closest known phrasings as suggestions.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from lilac.data.utterances import INSTRUCTIONS, PRIMITIVES, REFERENTS
from lilac.language import hygiene
from lilac.language.acts import act_of, control_act
from lilac.language.keywords import agreement, keys

# Calibrated with `lilac language eval` on the default dataset (seed 0): held-out paraphrases score
# 0.54-1.07 against their best exemplar, the 40 unrelated sentences 0.09-0.56. At 0.52, 97% of
# paraphrases retrieve an exemplar of their meaning and 1 of 40 unrelated sentences is accepted
# ("book a table for two", for the book); docs/language.md has the sweep.
DEFAULT_THRESHOLD = 0.52
SUGGESTIONS = 3


def meaning_of(text: str, kind: str) -> str | None:
    """What a known phrasing means: its task, primitive or referent name; None if unknown."""
    if kind == "instruction":
        return next((task for task, phrasings in INSTRUCTIONS.items() if text in phrasings), None)
    table = PRIMITIVES if kind == "directional" else REFERENTS
    return next((item.name for item in table if text in item.phrasings), None)


@dataclass(frozen=True)
class Exemplar:
    text: str
    kind: str  # instruction | directional | referential
    alpha: float  # from the run's label table
    meaning: str | None = None


@dataclass
class Match:
    text: str
    act: str
    exemplar: str | None
    similarity: float
    accepted: bool
    alpha: float | None
    kind: str | None = None
    meaning: str | None = None
    suggestions: list[str] = field(default_factory=list)
    reason: str = ""

    def as_dict(self) -> dict:
        return asdict(self)


class ExemplarIndex:
    def __init__(
        self, exemplars: list[Exemplar], embeddings: np.ndarray, encoder, threshold: float = DEFAULT_THRESHOLD
    ):
        if len(exemplars) != len(embeddings) or not exemplars:
            raise ValueError("an exemplar index needs one embedding per exemplar, and at least one exemplar")
        self.exemplars, self.encoder, self.threshold = list(exemplars), encoder, float(threshold)
        self.embeddings = np.ascontiguousarray(embeddings, dtype=np.float32)
        self._keys = [keys(e.text) for e in self.exemplars]

    @classmethod
    def build(cls, exemplars: list[Exemplar], encoder, threshold: float = DEFAULT_THRESHOLD) -> ExemplarIndex:
        return cls(exemplars, encoder.encode([e.text for e in exemplars]), encoder, threshold)

    def nearest(self, text: str, k: int = SUGGESTIONS) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Indices, scores and cosine similarities of the k best exemplars (exact search).

        The score is the cosine similarity plus the key-word agreement (``keywords``).
        """
        cosine = self.embeddings @ self.encoder.encode_one(text)
        mine = keys(text)
        scores = cosine + np.array([agreement(mine, other) for other in self._keys], dtype=np.float32)
        k = min(k, len(scores))
        top = np.argpartition(-scores, k - 1)[:k]
        top = top[np.argsort(-scores[top])]
        return top, scores[top], cosine[top]

    def match(self, text: object) -> Match:
        cleaned, problem = hygiene.check(text)
        if cleaned is None:
            return Match(str(text)[:80], "none", None, 0.0, False, None, reason=problem)
        act = control_act(cleaned)
        if act:
            return Match(cleaned, act, None, 1.0, True, None, reason="")
        top, scores, cosines = self.nearest(cleaned)
        best = self.exemplars[int(top[0])]
        similarity, score = float(cosines[0]), float(scores[0])
        suggestions = [self.exemplars[int(i)].text for i in top]
        if score < self.threshold:
            return Match(
                cleaned,
                "none",
                None,
                similarity,
                False,
                None,
                suggestions=suggestions,
                reason=f"not understood (closest known phrasing scores {score:.2f} < {self.threshold:.2f})",
            )
        return Match(
            text=cleaned,
            act=act_of(cleaned, best.kind),
            exemplar=best.text,
            similarity=similarity,
            accepted=True,
            alpha=best.alpha,
            kind=best.kind,
            meaning=best.meaning,
            suggestions=suggestions,
        )


def exemplars_from_dataset(data, alphas: dict[str, float] | None = None) -> list[Exemplar]:
    """Every utterance a dataset uses, with its kind; alpha from ``alphas`` (default: the true one)."""
    from lilac.data.utterances import true_alpha

    kinds: dict[str, str] = {}
    for row in data.episodes:
        for text in row["instructions"]:
            kinds.setdefault(text, "instruction")
        for event in data.events(row):
            kinds[event["utterance"]] = event["kind"]
    out = []
    for text, kind in kinds.items():
        alpha = (alphas or {}).get(text, true_alpha(kind))
        out.append(Exemplar(text, kind, float(alpha), meaning_of(text, kind)))
    return out
