"""Train LILAC, LILA or language-conditioned imitation on a dataset, into a self-contained run.

Section 5 of the paper: AdamW (lr 1e-3, weight decay 0.01), batch 512, 50 epochs (imitation: the
same number of steps in 13 epochs of 128, cosine decay), model selection by validation loss on held-out
(language, trajectory) pairs (5 whole episodes by default, never seen in training).
Deterministic by seed on CPU (same thread count).
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Literal, NamedTuple

import numpy as np
import torch
from torch import nn

from lilac.data.dataset import combine
from lilac.models.config import OBJECTS_FROM, ModelConfig
from lilac.training import run as run_dir
from lilac.training.samples import build_samples, normalise, normaliser, split_episodes, validation_count


@dataclass(frozen=True)
class TrainConfig:
    model: Literal["lilac", "lila", "imitation"] = "lilac"
    """Which model."""
    epochs: int | None = None
    """Passes over the training data; None: the model's own (50 for LILAC and LILA as the paper, 13 for
    imitation), or more on a small dataset, so training takes at least 500 optimiser steps."""
    batch_size: int | None = None
    """Samples per optimiser step; None: the model's own (512 as the paper, 128 for imitation)."""
    lr: float = 1e-3
    weight_decay: float = 0.01
    schedule: Literal["constant", "cosine"] | None = None
    """Learning rate over training: constant, or cosine decay after a 5% linear warm-up; None: the
    model's own (cosine for LILAC and imitation; constant for LILA, as the paper)."""
    val_episodes: int = 5
    """Episodes held out for validation and model selection (at most a fifth of the dataset's: a few
    recordings keep most of theirs to train on, with a warning)."""
    seed: int = 21
    action_normalisation: Literal["std", "unit"] = "std"
    """std: divide each action dimension by its std; unit: scale each action to unit length (original)."""
    latent_dim: int = 2
    """Joystick axes (latent models)."""
    hidden: int = 128
    """Width of every MLP (m in the paper: 128)."""
    labeler: Literal["offline", "manual", "llm"] = "offline"
    """Who labels alpha for each exemplar: offline, manual (the dataset's true kinds) or llm."""
    correction_axes: int | None = None
    """Latent models: stick axes of a correction's space (its demonstrations move one way); None: all, as
    the paper (1 steers worse in the study: docs/results/2026-12-13-study-honest.md)."""
    hand_relative: bool = True
    """Append each object's position relative to the hand to the state features (the paper: absolute
    only; better in the study, docs/results/2026-12-13-study-fresh-data.md)."""
    object_axes: bool = False
    """Give the model the free objects' orientation axes that the state holds, not only positions (as
    the paper); no better in the study (docs/results/2026-12-14-study-held-object-orientation.md)."""
    axis_sparsity: float = 0.0
    """Latent models: weight of a penalty on a demonstrated motion needing more than one stick axis
    (the L1/L2 ratio of its z, less 1). The reconstruction is the same for any rotation of the latent
    space, so this only chooses the rotation: the one in which each state's demonstrated motion lies
    along one axis, which a person holding one key can make."""
    init: str | None = None
    """A run to start from, its weights and action scale (the same model and state): fine-tuning, as
    `lilac improve --fine-tune` does; None: from scratch."""
    threads: int = 1
    """Torch threads. The models are small: a second thread mostly waits (on shared cores, 20x slower)."""


# The paper's training (section 5): a correction's space keeps both free columns, absolute state
# features only, a constant learning rate. ``lilac train --preset paper``.
PAPER: dict[str, object] = {
    "correction_axes": None,
    "hand_relative": False,
    "object_axes": False,
    "schedule": "constant",
}
PRESETS: dict[str, TrainConfig] = {"lilac": TrainConfig(), "paper": replace(TrainConfig(), **PAPER)}


class Schedule(NamedTuple):
    epochs: int
    batch_size: int
    schedule: str  # of the learning rate: constant | cosine


# Each model's own schedule. The latent models take the paper's 50 epochs of 512; LILAC's learning
# rate decays (cosine), because the checkpoint kept by validation loss then steers better in the
# study than with the constant rate (docs/results/2026-12-14-study-cosine-learning-rate.md). An
# imitation epoch is a Transformer pass over 10 states per sample (4.4 s on one idle core, several
# times a latent model's): it takes the paper's number of optimiser steps (50 epochs of 512) in a quarter of the
# passes, batches of 128 (per sample no dearer than 512 on CPU), and the cosine decay smooths its
# last epochs. Against the paper's schedule (docs/models.md): a lower validation loss, no worse in
# the study, 3.6x faster.
# A model's own epochs are passes over the data: on a few recorded episodes (a lab's first ones,
# 3-10 of them, one batch an epoch) 50 passes are 50 optimiser steps and the validation loss is
# still falling at the last; the epochs then grow to this many steps. Measured on 3 and 10 teleop
# recordings (docs/results/2026-12-24-robot-first-hour.md): validation cosine 0.86 -> 0.93 and
# 0.85 -> 0.94, the best epoch 51 and 110 of 500, two seconds of training.
MIN_STEPS = 500

MODEL_SCHEDULES: dict[str, Schedule] = {
    "lilac": Schedule(50, 512, "cosine"),
    "lila": Schedule(50, 512, "constant"),
    "imitation": Schedule(13, 128, "cosine"),
}


def schedule_of(config: TrainConfig) -> Schedule:
    """The schedule the config trains with: its own settings, its model's where it leaves them None."""
    own = MODEL_SCHEDULES[config.model]
    return Schedule(config.epochs or own.epochs, config.batch_size or own.batch_size, config.schedule or own.schedule)


def _latent_loss(model, batch, axis_sparsity: float = 0.0) -> tuple[torch.Tensor, torch.Tensor]:
    state, (table, utt), alpha, action, correction = batch
    gamma, beta = model.film(table)  # once per distinct utterance, then gathered
    recon, basis, z = model.reconstruct_filmed(state, gamma[utt], beta[utt], alpha, action, correction)
    loss = ((recon - action) ** 2).sum(-1).mean()
    if axis_sparsity:  # 0 when one stick axis alone makes the demonstrated motion (L1/L2 is 1)
        size = z.norm(dim=-1)
        moving = size > 1e-3
        loss = loss + axis_sparsity * (z.abs().sum(-1)[moving] / size[moving] - 1.0).sum() / len(z)
    # How well the demonstrated action fits in the space at all: cos(a, B B^T a).
    projected = (basis @ (basis.transpose(1, 2) @ action.unsqueeze(-1))).squeeze(-1)
    cosine = nn.functional.cosine_similarity(projected, action, dim=-1, eps=1e-8)
    return loss, cosine


def _imitation_loss(model, batch) -> tuple[torch.Tensor, torch.Tensor]:
    # The history is pooled once per distinct frame (a demo frame is paired with several
    # instructions), and FiLM once per distinct utterance; both are then gathered per sample.
    (history, frame), (table, utt), action, gripper = batch
    gamma, beta = model.film(table)
    pooled = model.pool(history)
    pred, logits = model.decode(pooled[frame], gamma[utt], beta[utt])
    loss = ((pred - action) ** 2).sum(-1).mean() + nn.functional.cross_entropy(logits, gripper)
    return loss, nn.functional.cosine_similarity(pred, action, dim=-1, eps=1e-8)


def train(
    data_dir: str | Path | Sequence[str | Path],
    out: str | Path,
    config: TrainConfig,
    encoder=None,
    progress: bool = True,
    overwrite: bool = False,
    lineage: dict | None = None,
) -> dict:
    """Train on one dataset, or several of one robot together, into the run directory ``out``
    (written whole or not at all; an existing run replaced only with ``overwrite``); ``lineage``:
    what the run came from, when it improves another (``lilac.training.improve``)."""
    check_config(config)
    with run_dir.staged(Path(out), overwrite) as staging:
        return _train(data_dir, staging, config, encoder, progress, lineage)


def _parent(config: TrainConfig, model_config: ModelConfig, state_names) -> dict:
    """The run fine-tuning starts from: its config, weights and action scale, refused unless it is this model."""
    from safetensors.torch import load_file

    parent = run_dir.read_config(config.init)
    if ModelConfig(**parent["model"]) != model_config or tuple(parent["state_names"]) != tuple(state_names):
        raise run_dir.RunError(f"{config.init}: another model or state than this training's; start from one of these")
    if parent["action_normalisation"]["mode"] != config.action_normalisation:
        raise run_dir.RunError(f"{config.init}: its actions are normalised by {parent['action_normalisation']['mode']}")
    return {**parent, "weights": load_file(str(Path(config.init) / "model.safetensors"))}


def check_config(config: TrainConfig) -> None:
    """Refuse settings that cannot train, before any data is read."""
    wrong = [
        problem
        for problem, bad in (
            ("--epochs must be at least 1", config.epochs is not None and config.epochs < 1),
            ("--val-episodes must be at least 1 (model selection needs held-out episodes)", config.val_episodes < 1),
            ("--batch-size must be at least 1", config.batch_size is not None and config.batch_size < 1),
            ("--lr must be a positive number", not config.lr > 0),
            ("--weight-decay must be a number at least 0", not config.weight_decay >= 0),
            ("--latent-dim must be at least 1", config.latent_dim < 1),
            ("--hidden must be at least 1", config.hidden < 1),
        )
        if bad
    ]
    if wrong:
        raise ValueError("; ".join(wrong))


def _train(data_dir, out: Path, config: TrainConfig, encoder, progress: bool, lineage: dict | None) -> dict:
    from tqdm import tqdm

    from lilac.language.retrieval import exemplars_from_dataset

    torch.manual_seed(config.seed)
    torch.use_deterministic_algorithms(True)
    torch.set_num_threads(config.threads)
    start = time.perf_counter()
    roots = [Path(data_dir)] if isinstance(data_dir, str | Path) else [Path(d) for d in data_dir]
    data = combine(roots)
    if not data.episodes:
        raise ValueError(f"{', '.join(map(str, roots))}: no episodes to train on")
    from lilac.world.sim import is_orientation

    fingerprint = data.fingerprint()
    names = [n for n in data.state_names if config.object_axes or not is_orientation(n)]
    data = data.with_state(names)
    if encoder is None:
        from lilac.language.encoder import CachedEncoder, SentenceEncoder

        encoder = CachedEncoder(SentenceEncoder())
    exemplars = exemplars_from_dataset(data)
    alphas = _label(exemplars, config.labeler, encoder)
    exemplars = [type(e)(e.text, e.kind, a, e.meaning) for e, a in zip(exemplars, alphas, strict=True)]
    embeddings = encoder.encode([e.text for e in exemplars])
    index = {e.text: i for i, e in enumerate(exemplars)}

    model_config = ModelConfig(
        kind=config.model,
        state_dim=len(data.state_names),
        language_dim=embeddings.shape[1],
        latent_dim=config.latent_dim,
        hidden=config.hidden,
        correction_axes=config.correction_axes if config.model != "imitation" else None,
        hand_relative=config.hand_relative,
        positions=(len(names) - OBJECTS_FROM - sum(map(is_orientation, names))) // 3,
    )
    samples = build_samples(data, index, model_config.history)
    notes = []
    n_val = validation_count(len(data.episodes), config.val_episodes)
    if n_val < config.val_episodes:
        notes.append(
            f"{len(data.episodes)} episodes: {n_val} held out for validation, not --val-episodes "
            f"{config.val_episodes} (at most a fifth are)"
        )
        if progress:
            print(f"warning: {notes[-1]}", file=sys.stderr, flush=True)
    train_eps, val_eps = split_episodes(data, n_val, config.seed)
    is_train = np.isin(samples.episodes, list(train_eps))
    parent = _parent(config, model_config, data.state_names) if config.init else None
    if parent is not None:  # its weights expect its action scale
        scale = np.asarray(parent["action_normalisation"]["scale"], dtype=samples.actions.dtype)
    else:
        scale = normaliser(samples.actions[is_train], config.action_normalisation)
    actions = normalise(samples.actions, config.action_normalisation, scale)

    lang = torch.from_numpy(embeddings)
    alpha_table = torch.tensor([e.alpha for e in exemplars], dtype=torch.float32)
    correction_table = torch.tensor([e.kind != "instruction" for e in exemplars])
    frames = torch.from_numpy(data.states)
    tensors = {
        "state": torch.from_numpy(samples.states),
        "utt": torch.from_numpy(samples.utterances),
        "action": torch.from_numpy(actions),
        "gripper": torch.from_numpy(samples.gripper),
        "history": torch.from_numpy(samples.history),
    }

    def batch_of(idx: torch.Tensor):
        utt = tensors["utt"][idx]
        if config.model == "imitation":
            hist, frame = torch.unique(tensors["history"][idx], dim=0, return_inverse=True)
            return (frames[hist], frame), (lang, utt), tensors["action"][idx], tensors["gripper"][idx]
        return tensors["state"][idx], (lang, utt), alpha_table[utt], tensors["action"][idx], correction_table[utt]

    from lilac.models.imitation import ImitationPolicy
    from lilac.models.lilac import LatentActionModel

    model = ImitationPolicy(model_config) if config.model == "imitation" else LatentActionModel(model_config)
    if parent is not None:
        model.load_state_dict(parent["weights"])
    loss_fn = _imitation_loss if config.model == "imitation" else _latent_loss
    if config.model != "imitation" and config.axis_sparsity:  # in training only: validation scores the motion
        train_loss = lambda model, batch: _latent_loss(model, batch, config.axis_sparsity)  # noqa: E731
    else:
        train_loss = loss_fn
    # fused: one kernel over all parameters per step instead of a loop of small ops (3x faster on CPU)
    optimiser = torch.optim.AdamW(model.parameters(), lr=config.lr, weight_decay=config.weight_decay, fused=True)
    epochs, batch_size, schedule = schedule_of(config)
    per_epoch = -(-int(is_train.sum()) // batch_size)
    if config.epochs is None and epochs * per_epoch < MIN_STEPS:  # a few recordings: more passes, as many steps
        epochs = -(-MIN_STEPS // per_epoch)
    steps = epochs * per_epoch
    scheduler = torch.optim.lr_scheduler.LambdaLR(optimiser, lambda step: _lr_factor(schedule, step, steps))
    train_idx = torch.from_numpy(np.flatnonzero(is_train))
    val_idx = torch.from_numpy(np.flatnonzero(~is_train))
    generator = torch.Generator().manual_seed(config.seed)
    metrics_path = out / "metrics.jsonl"
    metrics_path.write_text("")
    best = {"val_loss": float("inf"), "epoch": -1, "state": None}
    for epoch in tqdm(range(epochs), desc=f"train {config.model}", unit="epoch", disable=not progress):
        model.train()
        order = train_idx[torch.randperm(len(train_idx), generator=generator)]
        if config.model == "imitation":  # a frame's pairs side by side, so a batch pools each frame once
            key = torch.rand(len(frames), generator=generator)[tensors["history"][order, -1]]
            order = order[torch.sort(key, stable=True).indices]
        losses = []
        for i in range(0, len(order), batch_size):
            loss, _ = train_loss(model, batch_of(order[i : i + batch_size]))
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
            scheduler.step()
            losses.append(loss.item())
        model.eval()
        with torch.no_grad():
            val_loss, val_cos = loss_fn(model, batch_of(val_idx))
        row = {
            "epoch": epoch,
            "train_loss": float(np.mean(losses)),
            "val_loss": float(val_loss),
            "val_cosine": float(val_cos.mean()),
        }
        with metrics_path.open("a") as handle:
            handle.write(json.dumps(row) + "\n")
        if row["val_loss"] < best["val_loss"]:
            best = {
                "val_loss": row["val_loss"],
                "epoch": epoch,
                "state": {k: v.clone() for k, v in model.state_dict().items()},
                "val_cosine": row["val_cosine"],
            }
    model.load_state_dict(best["state"])
    z_scale = _z_scale(model, batch_of, train_idx) if config.model != "imitation" else None
    seconds = time.perf_counter() - start
    summary = {
        "model": config.model,
        "parameters": int(sum(p.numel() for p in model.parameters())),
        "epochs": epochs,
        "batch_size": batch_size,
        "schedule": schedule,
        "best_epoch": best["epoch"],
        "val_loss": best["val_loss"],
        "val_cosine": best["val_cosine"],
        "train_seconds": round(seconds, 2),
        "state_dim": model_config.state_dim,
        "action_dim": model_config.action_dim,
        "latent_dim": model_config.latent_dim if config.model != "imitation" else None,
        "train_samples": int(len(train_idx)),
        "val_samples": int(len(val_idx)),
        "val_episodes": len(val_eps),
        "val_episode_indices": sorted(val_eps),
        "dataset": {
            "path": str(roots[0].resolve()) if len(roots) == 1 else [str(r.resolve()) for r in roots],
            "fingerprint": fingerprint,
        },
        "warnings": notes,
    }
    run_dir.save(
        out,
        model_config,
        best["state"],
        exemplars,
        embeddings,
        data.state_names,
        {"mode": config.action_normalisation, "scale": scale.tolist(), "z_scale": z_scale},
        encoder.name,
        asdict(config),
        summary,
        lineage,
    )
    run_dir.plot_losses(out)
    return summary


def _lr_factor(schedule: str, step: int, steps: int) -> float:
    """The learning rate's multiplier at ``step`` of ``steps``."""
    if schedule == "constant":
        return 1.0
    warmup = max(1, int(0.05 * steps))
    if step < warmup:
        return (step + 1) / warmup
    return 0.5 * (1 + math.cos(math.pi * min(1.0, (step - warmup) / max(1, steps - warmup))))


def _z_scale(model, batch_of, train_idx: torch.Tensor) -> list[float]:
    """Per-axis 95th percentile of |z| on the training data: a full joystick deflection."""
    model.eval()
    with torch.no_grad():
        state, (table, utt), alpha, action, correction = batch_of(train_idx)
        gamma, beta = model.film(table)
        _, z, mask = model.encode(state, gamma[utt], beta[utt], alpha, action, correction)
    live = torch.ones_like(z, dtype=torch.bool) if mask is None else mask.bool()
    return [float(torch.quantile(z[live[:, i], i].abs(), 0.95).clamp(min=1e-3)) for i in range(z.shape[1])]


def _label(exemplars, labeler: str, encoder) -> list[float]:
    from lilac.language import gating

    if labeler == "manual":
        return [e.alpha for e in exemplars]  # the dataset's ground-truth kinds
    if labeler == "offline":
        from lilac.world.vocabulary import desk_objects

        return gating.OfflineLabeler(encoder, desk_objects()).label([e.text for e in exemplars])
    if labeler == "llm":
        return gating.LLMLabeler().label([e.text for e in exemplars])
    raise ValueError(f"labeler must be offline, manual or llm, got {labeler!r}")
