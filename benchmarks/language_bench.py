"""Language speed: encoder load time, and a new utterance from text to (act, exemplar, alpha).

Prints one JSON object. The exemplars are every built-in training phrasing (about 150).

    .venv/bin/python benchmarks/language_bench.py
"""

from __future__ import annotations

import json
import tempfile
import time

import numpy as np

from lilac.data.utterances import HELD_OUT, training_utterances, true_alpha
from lilac.language.encoder import CachedEncoder, SentenceEncoder
from lilac.language.evaluate import UNRELATED
from lilac.language.retrieval import Exemplar, ExemplarIndex, meaning_of


def main() -> None:
    start = time.perf_counter()
    encoder = SentenceEncoder()
    load_s = time.perf_counter() - start
    with tempfile.TemporaryDirectory() as tmp:
        cached = CachedEncoder(encoder, tmp)
        exemplars = [Exemplar(t, k, true_alpha(k), meaning_of(t, k)) for t, k in training_utterances()]
        start = time.perf_counter()
        index = ExemplarIndex.build(exemplars, cached)
        build_s = time.perf_counter() - start
        start = time.perf_counter()
        ExemplarIndex.build(exemplars, cached)
        cached_build_s = time.perf_counter() - start
        texts = [t for items in HELD_OUT.values() for t, _ in items] + list(UNRELATED)
        index.match(texts[0])
        times = []
        for text in texts * 3:
            start = time.perf_counter()
            index.match(text)
            times.append(time.perf_counter() - start)
    print(
        json.dumps(
            {
                "encoder_load_seconds": round(load_s, 2),
                "exemplars": len(exemplars),
                "index_build_seconds": round(build_s, 2),
                "index_build_cached_seconds": round(cached_build_s, 3),
                "match_ms_median": round(1000 * float(np.median(times)), 2),
                "match_ms_p90": round(1000 * float(np.percentile(times, 90)), 2),
            }
        )
    )


if __name__ == "__main__":
    main()
