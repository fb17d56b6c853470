"""Language-conditioned imitation: a history-aware policy that drives the robot on its own.

The last ``history`` states (1 s at 10 Hz, the first state repeated at an episode's start) go
through the same state encoder, get sinusoidal positions, pass a 2-layer pre-norm Transformer,
are mean-pooled, fused with language by FiLM, and a 2-layer MLP predicts the
6-DoF action and the gripper command (none / close / open).
"""

from __future__ import annotations

import math

import torch
from torch import nn

from lilac.models.config import ModelConfig
from lilac.models.layers import FiLMGenerator, StateEncoder, mlp


def sinusoidal_positions(length: int, width: int) -> torch.Tensor:
    position = torch.arange(length).unsqueeze(1)
    scale = torch.exp(torch.arange(0, width, 2) * (-math.log(10000.0) / width))
    table = torch.zeros(length, width)
    table[:, 0::2] = torch.sin(position * scale)
    table[:, 1::2] = torch.cos(position * scale)
    return table


class ImitationPolicy(nn.Module):
    def __init__(self, config: ModelConfig):
        super().__init__()
        self.config = config
        m = config.hidden
        self.state_encoder = StateEncoder(config.state_dim, m, config.hand_relative, config.positions)
        self.register_buffer("positions", sinusoidal_positions(config.history, m), persistent=False)
        layer = nn.TransformerEncoderLayer(
            m, config.heads, 4 * m, dropout=0.0, activation="gelu", batch_first=True, norm_first=True
        )
        self.transformer = nn.TransformerEncoder(layer, num_layers=2, enable_nested_tensor=False)
        self.film = FiLMGenerator(config.language_dim, m)
        self.head = mlp(m, m, config.action_dim + config.gripper_classes)

    def forward(self, history: torch.Tensor, language: torch.Tensor):
        """history (B, T, S), language (B, L) -> (action (B, 6), gripper logits (B, 3))."""
        return self.decode(self.pool(history), *self.film(language))

    def pool(self, history: torch.Tensor) -> torch.Tensor:
        """The language-free part: history (B, T, S) -> the pooled history (B, m).

        Every step is a real state (an episode's first is repeated, never padded), so attention
        takes no mask and runs its fast kernel, and the pool is a plain mean.
        """
        b, t, s = history.shape
        h = self.state_encoder(history.reshape(b * t, s)).reshape(b, t, -1) + self.positions[:t]
        return self.transformer(h).mean(1)

    def decode(self, pooled: torch.Tensor, gamma: torch.Tensor, beta: torch.Tensor):
        """FiLM the pooled history with language (gamma, beta), then the head: (action, gripper logits)."""
        out = self.head(gamma * pooled + beta)
        return out[:, : self.config.action_dim], out[:, self.config.action_dim :]
