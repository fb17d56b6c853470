"""A BERT encoder's forward pass in plain PyTorch: the same arithmetic with less Python around it.

A new utterance is encoded while the person waits for the control space to change. For a ten-word
sentence on one thread, transformers' ``BertModel`` spends about a third of its time outside the
arithmetic (output capturing, attention dispatch, per-layer wrappers: `benchmarks/language_bench.py`
measures both). This forward runs the same post-norm layers on the loaded model's own weights and
gives the same vectors (``tests/language/test_encoder.py``: largest difference below 1e-5).

It covers the BERT family with absolute positions and GELU (MiniLM, the default); any other
checkpoint runs through transformers.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F


def supports(config) -> bool:
    return (
        getattr(config, "model_type", None) == "bert"
        and getattr(config, "position_embedding_type", "absolute") == "absolute"
        and getattr(config, "hidden_act", None) == "gelu"
    )


class BertForward:
    """``last_hidden_state`` of a loaded transformers ``BertModel``, computed directly."""

    def __init__(self, model):
        config = model.config
        self.heads, self.eps = config.num_attention_heads, config.layer_norm_eps
        self.width = config.hidden_size
        w = {name: p.detach() for name, p in model.state_dict().items()}
        self.words = w["embeddings.word_embeddings.weight"]
        self.positions = w["embeddings.position_embeddings.weight"]
        self.segment = w["embeddings.token_type_embeddings.weight"][0]
        self.embed_norm = (w["embeddings.LayerNorm.weight"], w["embeddings.LayerNorm.bias"])
        self.layers = []
        for i in range(config.num_hidden_layers):
            p = f"encoder.layer.{i}."
            # Query, key and value as one matrix: one matmul instead of three.
            qkv = torch.cat([w[p + f"attention.self.{n}.weight"] for n in ("query", "key", "value")])
            qkv_bias = torch.cat([w[p + f"attention.self.{n}.bias"] for n in ("query", "key", "value")])
            self.layers.append((
                qkv, qkv_bias,
                w[p + "attention.output.dense.weight"], w[p + "attention.output.dense.bias"],
                w[p + "attention.output.LayerNorm.weight"], w[p + "attention.output.LayerNorm.bias"],
                w[p + "intermediate.dense.weight"], w[p + "intermediate.dense.bias"],
                w[p + "output.dense.weight"], w[p + "output.dense.bias"],
                w[p + "output.LayerNorm.weight"], w[p + "output.LayerNorm.bias"],
            ))  # fmt: skip

    def __call__(self, input_ids: torch.Tensor, attention_mask: torch.Tensor) -> torch.Tensor:
        batch, length = input_ids.shape
        width, heads = self.width, self.heads
        x = self.words[input_ids] + self.positions[:length] + self.segment
        x = F.layer_norm(x, (width,), *self.embed_norm, self.eps)
        # Padding is masked out of every attention row, as transformers does it.
        mask = (1.0 - attention_mask[:, None, None, :].to(x.dtype)) * torch.finfo(x.dtype).min
        for qkv, qkv_b, out_w, out_b, n1_w, n1_b, up_w, up_b, down_w, down_b, n2_w, n2_b in self.layers:
            q, k, v = F.linear(x, qkv, qkv_b).view(batch, length, 3, heads, width // heads).permute(2, 0, 3, 1, 4)
            context = F.scaled_dot_product_attention(q, k, v, attn_mask=mask)
            context = context.transpose(1, 2).reshape(batch, length, width)
            x = F.layer_norm(F.linear(context, out_w, out_b) + x, (width,), n1_w, n1_b, self.eps)
            hidden = F.gelu(F.linear(x, up_w, up_b))
            x = F.layer_norm(F.linear(hidden, down_w, down_b) + x, (width,), n2_w, n2_b, self.eps)
        return x
