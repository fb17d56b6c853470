"""Building blocks shared by the models."""

from __future__ import annotations

import torch
from torch import nn

from lilac.models.config import OBJECTS_FROM


def mlp(inputs: int, hidden: int, outputs: int) -> nn.Sequential:
    """The paper's two-layer MLP: Linear -> GELU -> Linear."""
    return nn.Sequential(nn.Linear(inputs, hidden), nn.GELU(), nn.Linear(hidden, outputs))


HAND = slice(7, 10)  # the state's TCP position (ee_x, ee_y, ee_z)


def hand_relative(state: torch.Tensor, positions: int) -> torch.Tensor:
    """The state with each of its ``positions`` objects' position relative to the hand appended
    (base-frame axes)."""
    objects = state[:, OBJECTS_FROM : OBJECTS_FROM + 3 * positions].reshape(state.shape[0], positions, 3)
    return torch.cat([state, (objects - state[:, None, HAND]).flatten(1)], dim=1)


class StateEncoder(nn.Module):
    """BatchNorm on the raw state (the paper's one normalisation layer), then a two-layer MLP.

    With ``relative``, the object positions relative to the hand are appended first: where a thing
    is from the fingers is what a grasp depends on, and an MLP on absolute positions has to learn
    that difference itself from a few dozen demonstrations.
    """

    def __init__(self, state_dim: int, hidden: int, relative: bool = False, positions: int | None = None):
        super().__init__()
        if positions is None:  # every entry after the gripper is a position
            if relative and (state_dim - OBJECTS_FROM) % 3:
                raise ValueError(f"a {state_dim}-d state has no xyz triples after its first {OBJECTS_FROM} entries")
            positions = (state_dim - OBJECTS_FROM) // 3
        self.relative, self.positions = relative, positions
        inputs = state_dim + (3 * positions if relative else 0)
        self.norm = nn.BatchNorm1d(inputs)
        self.mlp = mlp(inputs, hidden, hidden)

    def forward(self, state: torch.Tensor) -> torch.Tensor:
        return self.mlp(self.norm(hand_relative(state, self.positions) if self.relative else state))


class FiLMGenerator(nn.Module):
    """Language embedding -> (gamma, beta), from separate two-layer MLPs as in the paper."""

    def __init__(self, language_dim: int, hidden: int):
        super().__init__()
        self.encode = mlp(language_dim, hidden, hidden)  # EncodeLanguage
        self.gamma = mlp(hidden, hidden, hidden)
        self.beta = mlp(hidden, hidden, hidden)

    def forward(self, language: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        h = self.encode(language)
        return self.gamma(h), self.beta(h)


def gram_schmidt(vectors: torch.Tensor, eps: float = 1e-6) -> torch.Tensor:
    """Orthonormalise the columns of (..., k, d) with modified Gram-Schmidt; differentiable.

    The original release returned its input unchanged. A column that is (nearly) dependent on the
    previous ones is replaced by the direction of the standard basis vector least covered so far,
    so the result always has d orthonormal columns.
    """
    columns = []
    for j in range(vectors.shape[-1]):
        v = vectors[..., j]
        for q in columns:
            v = v - (q * v).sum(-1, keepdim=True) * q
        norm = v.norm(dim=-1, keepdim=True)
        if columns and bool((norm < eps).any()):
            fallback = _least_covered(torch.stack(columns, -1))
            for q in columns:
                fallback = fallback - (q * fallback).sum(-1, keepdim=True) * q
            v = torch.where(norm < eps, fallback, v)
            norm = v.norm(dim=-1, keepdim=True)
        elif not columns and bool((norm < eps).any()):
            e0 = torch.zeros_like(v)
            e0[..., 0] = 1.0
            v = torch.where(norm < eps, e0, v)
            norm = v.norm(dim=-1, keepdim=True)
        columns.append(v / norm.clamp(min=eps))
    return torch.stack(columns, dim=-1)


def _least_covered(q: torch.Tensor) -> torch.Tensor:
    """The standard basis vector with the smallest projection onto the columns of q."""
    coverage = (q**2).sum(-1)  # (..., k)
    index = coverage.argmin(-1, keepdim=True)
    return torch.zeros_like(coverage).scatter_(-1, index, 1.0)
