import numpy as np
import torch

from lilac.language.encoder import SentenceEncoder


def test_the_direct_bert_forward_gives_transformers_vectors():
    encoder = SentenceEncoder()
    assert encoder._forward is not None  # MiniLM is a BERT: the direct forward is the one in use
    texts = ["up", "no, to the right", "could you please pick up the crumpled paper and put it in the black bin"]
    batch = encoder._tokenizer(texts, padding=True, return_tensors="pt")
    with torch.inference_mode():
        theirs = encoder._model(**batch).last_hidden_state
        mine = encoder._forward(batch["input_ids"], batch["attention_mask"])
    real = batch["attention_mask"].bool()  # padded positions are masked out by pooling
    assert torch.allclose(mine[real], theirs[real], atol=1e-5)
    vectors = encoder.encode(texts)
    assert vectors.shape == (3, 384) and np.allclose(np.linalg.norm(vectors, axis=1), 1.0, atol=1e-5)
    one_at_a_time = np.stack([encoder.encode([t])[0] for t in texts])
    assert np.allclose(vectors, one_at_a_time, atol=1e-5)  # padding in a batch changes nothing


def test_a_known_text_comes_from_the_cache_and_a_new_one_is_not_added(encoder):
    known = "wipe the desk clean, carefully"
    cached = encoder.encode([known])[0]
    assert np.array_equal(encoder.encode_one(known), cached)  # the vector its entry holds
    new = "a sentence this test says exactly once"
    vectors = encoder.encode_new([new, known])
    assert np.array_equal(vectors[1], cached) and np.allclose(vectors[0], encoder.encoder.encode([new])[0], atol=1e-5)
    assert new not in encoder._cache
    said = "another sentence said once, in an evaluation"
    encoder.prepare([said])
    assert said not in encoder._cache and np.allclose(
        encoder.encode_one(said), encoder.encoder.encode([said])[0], atol=1e-5
    )
