"""The study's configuration, its conditions, and its held-out scenes.

Within-subjects, as the paper: every condition sees the same scenes, drawn from a seed stream
the data generator never uses and checked against every scene seed in the training data.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Literal

import numpy as np

from lilac.data import generate
from lilac.study.episode import Condition
from lilac.study.operator import PRESETS, PresetName, silent
from lilac.training import train
from lilac.training.train import TrainConfig, schedule_of
from lilac.world.tasks import TASKS

MAIN_CONDITIONS = ("imitation", "lila", "lilac")
ABLATIONS = ("no-retrieval", "no-gating", "demos", "presets", "spoken", "method")
STUDY_STREAM = 0x57D1  # mixed into every study seed, so study scenes never follow the data's stream
Ablation = Literal["no-retrieval", "no-gating", "demos", "presets", "spoken", "method"]


@dataclass(frozen=True)
class RunSpec:
    """How the study gets a run: which model, trained on the study's data or on a variant of it."""

    kind: str  # imitation | lila | lilac
    data: tuple[tuple[str, object], ...] = ()  # GenerateConfig fields that differ from the study data's
    train: tuple[tuple[str, object], ...] = ()  # TrainConfig fields that differ from the defaults


def method_variants() -> dict[str, RunSpec]:
    """LILAC with each of this project's method changes undone alone (the paper's value of that one
    setting), and with all of them undone: the paper-faithful preset. Only settings whose default
    differs from the paper's make a variant."""
    out: dict[str, RunSpec] = {}
    for module, default, part in ((generate, generate.GenerateConfig(), "data"), (train, train.TrainConfig(), "train")):
        for name in (f.name for f in fields(default)):
            if name in module.PAPER and module.PAPER[name] != getattr(default, name):
                key = f"lilac-paper-{name.replace('_', '-')}"
                out[key] = RunSpec("lilac", **{part: ((name, module.PAPER[name]),)})
    out["lilac-paper"] = RunSpec("lilac", tuple(generate.PAPER.items()), tuple(train.PAPER.items()))
    return out


@dataclass(frozen=True)
class StudyConfig:
    episodes: int = 20
    """Episodes per task and condition (the same scenes for every condition)."""
    tasks: tuple[str, ...] = TASKS
    """Tasks to run."""
    conditions: tuple[Literal["imitation", "lila", "lilac"], ...] = MAIN_CONDITIONS
    """The paper's three conditions (or a subset)."""
    ablations: tuple[Ablation, ...] = ()
    """Extra LILAC variants: no-retrieval (raw embedding), no-gating (the ungated model trained with LILAC's
    schedule, with corrections),
    demos (retrained on demos_per_task demos per task), presets (the other operator presets; with lila run,
    also LILA under each preset whose hand differs), spoken
    (corrections spoken by espeak-ng and heard by the ASR, not typed; needs lilac[speech]), method
    (each of this project's changes to the data and training undone alone, and all of them: lilac-paper)."""
    demos_per_task: tuple[int, ...] = (5, 10, 20)
    """Demo counts of the demos ablation (each one a generated dataset and a LILAC run)."""
    preset: PresetName = "default"
    """Operator preset of the study: perfect, default, sloppy, unaided (the default without the way
    out of a stall or drift), blind-to-drift, no-way-out (each of those alone), or realistic (fit judged
    from the page's arrows, a noisy choice of correction, compound corrections)."""
    max_seconds: float = 60.0
    """Time limit per episode, robot time."""
    seed: int = 0
    """Master seed of the held-out scenes (and of the operators, through them)."""
    train_epochs: int | None = None
    """Epochs when the study trains its own models; None: each model's own (``lilac train``'s default)."""
    workers: int = 0
    """Local worker processes (0: one per core)."""
    videos: int = 3
    """Rollout videos of open-drawer to render (one per main condition, up to this many)."""


def conditions(config: StudyConfig) -> list[Condition]:
    """The conditions the study runs, main ones first."""
    unknown = [t for t in config.tasks if t not in TASKS]
    if unknown:
        raise ValueError(f"unknown task {unknown[0]!r}; expected one of {', '.join(TASKS)}")
    if config.preset not in PRESETS:
        raise ValueError(f"unknown operator preset {config.preset!r}; expected one of {', '.join(PRESETS)}")
    main = {
        "imitation": Condition("imitation", "imitation"),
        "lila": Condition("lila", "lila"),
        "lilac": Condition("lilac", "lilac", corrections=True),
    }
    out = [main[name] for name in config.conditions]
    for ablation in config.ablations:
        if ablation == "no-retrieval":
            out.append(Condition("lilac-no-retrieval", "lilac", corrections=True, retrieval=False))
        elif ablation == "no-gating":
            out.append(Condition("lilac-no-gating", "lilac-no-gating", corrections=True))
        elif ablation == "demos":
            out += [Condition(f"lilac-{k}demos", f"lilac-{k}demos", corrections=True) for k in config.demos_per_task]
        elif ablation == "spoken":
            out.append(Condition("lilac-spoken", "lilac", corrections=True, spoken=True))
        elif ablation == "method":
            out += [Condition(name, name, corrections=True) for name in method_variants()]
        elif ablation == "presets":
            others = [name for name in PRESETS if name != config.preset]
            out += [Condition(f"lilac-{name}", "lilac", corrections=True, preset=name) for name in others]
            if "lila" in config.conditions:  # the same person steering LILA, where its hand differs
                hand = silent(PRESETS[config.preset])
                differ = [name for name in others if silent(PRESETS[name]) != hand]
                out += [Condition(f"lila-{name}", "lila", preset=name) for name in differ]
        else:
            raise ValueError(f"unknown ablation {ablation!r}; expected one of {', '.join(ABLATIONS)}")
    return out


def study_seeds(config: StudyConfig, used: set[int]) -> dict[str, list[int]]:
    """Per task, ``episodes`` scene seeds from the study's own stream, none of them in ``used``."""
    out: dict[str, list[int]] = {}
    for task in config.tasks:
        seeds: list[int] = []
        draw = 0
        while len(seeds) < config.episodes:
            entropy = [config.seed, STUDY_STREAM, TASKS.index(task), draw]
            seed = int(np.random.SeedSequence(entropy).generate_state(1)[0])
            draw += 1
            if seed not in used and seed not in seeds:
                seeds.append(seed)
        out[task] = seeds
    return out


def run_specs(config: StudyConfig) -> dict[str, RunSpec]:
    """Every run the conditions load, by key, and how it is made."""
    variants = method_variants()
    out: dict[str, RunSpec] = {}
    for condition in conditions(config):
        key = condition.model
        if key in MAIN_CONDITIONS:
            out[key] = RunSpec(key)
        elif key in variants:
            out[key] = variants[key]
        elif key == "lilac-no-gating":  # LILA's model on LILAC's schedule, so only the gating differs
            out[key] = RunSpec("lila", train=(("schedule", schedule_of(TrainConfig(model="lilac")).schedule),))
        else:  # lilac-<k>demos
            out[key] = RunSpec("lilac", (("demos_per_task", int(key.removeprefix("lilac-").removesuffix("demos"))),))
    return out
