"""``lilac improve``: the next LILAC, retrained on its training data and the use it has seen.

What a person (or the simulated operator) did under a correction is the motion the instruction's
own space lacked there. The use episodes (``lilac.data.use``) become demonstrations of the
episode's instruction: each kept frame's executed motion, paired with the instruction it was
matched to and others of its task, so the instruction's space (empty stack) learns it. The
corrections are trained from the training data alone, as before: each keeps its meaning.

Which frames teach (docs/models.md has the choices and their measured effect):
- a completed episode: all of its frames; one that did not complete: its frames up to the last
  subtask it reached (``failed="progress"``; after it the hand was lost), none (``"drop"``), or
  all (``"keep"``);
- frames under a correction later undone or reversed (it was taken wrongly): dropped;
- frames where the hand did not move (no translation, rotation or gripper event): dropped, they
  teach no direction;
- every other frame, under a correction (popped as done, or in force at the end) or not.

Each kept frame teaches the motion the robot executed there, or (``horizon`` H above 1) the mean
of it and the next H - 1 executed motions of its stretch: where the hand went.

The kept frames are written as a derived dataset (``NEW_RUN-use-data``, demonstrations one per
contiguous run of kept frames), and the parent run's training configuration trains a new run on
the training data plus it. The new run's ``config.json`` records its ``lineage``: the parent run,
every dataset it came from (with fingerprints), the rules, and how many frames each one kept.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Literal

import numpy as np

from lilac.data.dataset import Dataset, combine, load
from lilac.data.use import read_use
from lilac.files import atomic_write_bytes
from lilac.training.run import RunError, read_config

MIN_TRANSLATION = 1e-3  # metres per frame: a hand moving slower than 1 cm/s shows no direction
MIN_ROTATION = 5e-3  # radians per frame
WRONG = ("undo", "reverse")  # the acts that end a correction that was taken wrongly
CONTROL_STREAM = 0xC0E7  # the generator seed of a control's expert demonstrations
FINE_TUNE_EPOCHS = 10  # --fine-tune: passes over the training data and use, from the parent's weights...
FINE_TUNE_LR = 1 / 3  # ...at this share of its learning rate
MARKER = "improve.json"  # in a derived dataset: improve made it (and may replace it)


class NothingToLearn(ValueError):
    """No frame of the use is kept to learn from (every episode failed before its first subtask)."""


@dataclass(frozen=True)
class ImproveConfig:
    failed: Literal["progress", "drop", "keep"] = "progress"
    """Episodes that did not complete: keep their frames up to the last subtask reached, drop them, or keep all."""
    wrong: Literal["drop", "keep"] = "drop"
    """Frames under a correction then undone or reversed ("undo that", "no, the other way"): drop or keep."""
    corrected_only: bool = False
    """Teach the instruction only frames made under a correction (not those its own space already made)."""
    fine_tune: bool = False
    """From the parent's weights: 10 epochs (unless --epochs) at a third of its learning rate, not from scratch."""
    horizon: int = 1
    """Teach each kept frame its stretch's mean executed motion over this many frames from it (1: its own motion)."""
    epochs: int | None = None
    """Epochs of the retraining; None: the parent run's setting."""
    seed: int | None = None
    """Training seed; None: the parent run's."""


def _task_phrasings(data: Dataset) -> tuple[dict[str, str], dict[str, list[str]], int]:
    """instruction -> task, task -> its training instructions, and how many a demonstration pairs."""
    task_of: dict[str, str] = {}
    phrasings: dict[str, dict[str, None]] = {}
    pairs = []
    for row in data.episodes:
        if row["source"] != "demo":
            continue
        origin = json.loads(row["origin"]) if row.get("origin") else {}
        task = str((origin or {}).get("task") or row["task"])
        pairs.append(len(row["instructions"]))
        for text in row["instructions"]:
            task_of.setdefault(text, task)
            phrasings.setdefault(task, {})[text] = None
    return task_of, {t: list(p) for t, p in phrasings.items()}, int(np.median(pairs)) if pairs else 1


def moves(actions: np.ndarray) -> np.ndarray:
    """Per frame, whether the hand moved (translated or turned) enough to show a direction."""
    return (np.linalg.norm(actions[:, :3], axis=1) >= MIN_TRANSLATION) | (
        np.linalg.norm(actions[:, 3:6], axis=1) >= MIN_ROTATION
    )


def kept_frames(use, actions: np.ndarray, config: ImproveConfig) -> tuple[np.ndarray, dict[str, int]]:
    """Which frames of one use episode teach the instruction, and how many each rule dropped."""
    n = len(actions)
    keep = np.ones(n, bool)
    counts = {}
    if not use.complete and config.failed != "keep":
        lost = np.arange(n) >= (use.progress_end if config.failed == "progress" else 0)
        counts["after_failure"] = int(lost.sum())
        keep &= ~lost
    wrong = (use.depth > 0) & np.array([c in WRONG for c in use.closed_by], bool)
    if config.wrong == "drop":
        counts["wrong_correction"] = int((keep & wrong).sum())
        keep &= ~wrong
    moving = moves(actions) | (np.abs(actions[:, 6]) > 0.5)
    counts["still"] = int((keep & ~moving).sum())
    keep &= moving
    if config.corrected_only:
        counts["uncorrected"] = int((keep & (use.depth == 0)).sum())
        keep &= use.depth > 0
    return keep, counts


def achieved(actions: np.ndarray, horizon: int) -> np.ndarray:
    """Each frame's motion averaged with the ``horizon - 1`` after it (fewer at the end); the gripper as it was."""
    if horizon < 1:
        raise ValueError(f"horizon must be at least 1 frame, got {horizon}")
    out = actions.copy()
    totals = np.concatenate([np.zeros((1, 6)), np.cumsum(actions[:, :6], axis=0)])
    ends = np.minimum(np.arange(len(actions)) + horizon, len(actions))
    out[:, :6] = (totals[ends] - totals[: len(actions)]) / (ends - np.arange(len(actions)))[:, None]
    return out


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Contiguous [start, stop) runs of True."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True))


def derive(train: Dataset, use_roots: list[Path], out: Path, config: ImproveConfig, seed: int) -> dict:
    """Write the use's teaching frames as demonstrations into a new dataset ``out``; returns the counts."""
    from lilac.data.recorder import Recorder

    task_of, phrasings, pairs = _task_phrasings(train)
    rng = np.random.default_rng(seed)
    totals: dict = {"episodes": 0, "use_episodes": 0, "completed": 0, "frames": 0, "kept": 0, "kept_corrected": 0}
    dropped: dict[str, int] = {}
    per_task: dict[str, int] = {}
    sources = []
    with Recorder.open(out, train.state_names) as recorder:
        for root in use_roots:
            data = load(root)
            if data.state_names != train.state_names:
                raise ValueError(f"{root}: its state is not that of the training data; use from another robot or site")
            sources.append({"path": str(Path(root).resolve()), "fingerprint": data.fingerprint()})
            for row in data.episodes:
                totals["episodes"] += 1
                part = data.episode_slice(row)
                use = read_use(row, row["length"])
                if use is None:
                    continue
                totals["use_episodes"] += 1
                totals["completed"] += use.complete
                totals["frames"] += row["length"]
                actions = data.actions[part]
                keep, counts = kept_frames(use, actions, config)
                for rule, count in counts.items():
                    dropped[rule] = dropped.get(rule, 0) + count
                task = task_of.get(use.instruction)
                if task is None:
                    raise ValueError(
                        f"{root}: episode {row['episode_index']}'s instruction {use.instruction!r} is none of the "
                        "training data's; improve a run with use of the tasks it was trained on"
                    )
                others = [p for p in phrasings[task] if p != use.instruction]
                for start, stop in _runs(keep):
                    taught = achieved(actions[start:stop], config.horizon)
                    drawn = rng.permutation(len(others))[: pairs - 1]
                    instructions = [use.instruction, *(others[i] for i in sorted(drawn))]
                    origin = {"task": task, "use": str(root), "episode": row["episode_index"], "frames": [start, stop]}
                    recorder.begin_episode("demo", use.instruction, row["scene_seed"], instructions, origin=origin)
                    for i in range(start, stop):
                        recorder.add_frame(data.states[part][i], taught[i - start])
                    recorder.end_episode()
                    per_task[task] = per_task.get(task, 0) + stop - start
                totals["kept"] += int(keep.sum())
                totals["kept_corrected"] += int((keep & (use.depth > 0)).sum())
    counts = {**totals, "dropped": dropped, "kept_per_task": per_task, "sources": sources}
    atomic_write_bytes(out / "meta" / MARKER, json.dumps({"rules": asdict(config), **counts}, indent=2).encode())
    return counts


def is_use(root: Path) -> bool:
    """Whether every episode of a dataset is use (what record mode and the study keep), none training data."""
    rows = load(root).episodes
    return bool(rows) and all(read_use(row, row["length"]) is not None for row in rows)


def split_data(roots: list[Path]) -> tuple[list[Path], list[Path]]:
    """(training data, use) of the datasets given: a dataset of use episodes only is use."""
    for root in roots:
        if not (Path(root) / "meta" / "info.json").exists():
            raise FileNotFoundError(f"{root}: no dataset there")
    use = [Path(r) for r in roots if is_use(Path(r))]
    training = [Path(r) for r in roots if Path(r) not in use]
    if not training:
        raise ValueError("no training data given: --data needs the run's training data as well as the use")
    return training, use


def expert_control(train: Dataset, frames_per_task: dict[str, int], out: Path, seed: int) -> dict:
    """The control: as many frames of new expert demonstrations, per task, as the use kept, in ``out``.

    New scenes (the generator's stream under its own seed), the training data's generator settings
    otherwise; a task's demonstrations are taken in order until they reach its frame count."""
    import tempfile

    from lilac.data.generate import PAPER, GenerateConfig, generate
    from lilac.data.recorder import Recorder

    lengths: dict[str, list[int]] = {}
    for row in train.episodes:
        if row["source"] == "demo":
            task = str((json.loads(row["origin"]) if row.get("origin") else {}).get("task") or row["task"])
            lengths.setdefault(task, []).append(row["length"])
    wanted = {t: -(-n // int(np.mean(lengths[t]))) for t, n in frames_per_task.items() if n and t in lengths}
    settings = json.loads((train.root / "meta" / "generate_config.json").read_text())
    base = {**PAPER, **{k: tuple(v) if isinstance(v, list) else v for k, v in settings.items()}}
    config = replace(GenerateConfig(**base), demos_per_task=max(wanted.values()) + 1, seed=seed, cameras=())
    config = replace(config, segments_per_correction=0)
    taken = {t: 0 for t in wanted}
    with tempfile.TemporaryDirectory(dir=out.parent) as scratch:
        generate(Path(scratch) / "demos", config)
        demos = load(Path(scratch) / "demos")
        with Recorder.open(out, train.state_names) as recorder:
            for row in demos.episodes:
                task = json.loads(row["origin"])["task"]
                if row["source"] != "demo" or task not in taken or taken[task] >= frames_per_task[task]:
                    continue
                part = demos.episode_slice(row)
                recorder.begin_episode(
                    "demo", row["task"], row["scene_seed"], row["instructions"], json.loads(row["origin"])
                )
                for state, action in zip(demos.states[part], demos.actions[part], strict=True):
                    recorder.add_frame(state, action)
                recorder.end_episode()
                taken[task] += row["length"]
    counts = {"control": "expert demonstrations", "seed": seed, "frames_per_task": taken, "wanted": frames_per_task}
    atomic_write_bytes(out / "meta" / MARKER, json.dumps(counts, indent=2).encode())
    return counts


def _fresh(path: Path) -> Path:
    """``path``, emptied if improve made it before; anything else there is refused, never deleted."""
    if path.exists():
        if not (path / "meta" / MARKER).exists():
            raise RunError(f"{path} exists and was not made by lilac improve; move it away")
        shutil.rmtree(path)
    return path


def parent_config(run: Path, config: ImproveConfig):
    """The parent run's config and the training configuration of its successor."""
    from lilac.training.train import TrainConfig

    parent = read_config(run)
    if parent["model"]["kind"] == "imitation":
        raise RunError(f"{run}: an imitation run has no control space to improve; give a LILAC run")
    trained = {k: tuple(v) if isinstance(v, list) else v for k, v in parent["train"].items()}
    train_config = TrainConfig(**trained)
    changes = {k: v for k, v in (("epochs", config.epochs), ("seed", config.seed)) if v is not None}
    if config.fine_tune:
        changes = {"epochs": FINE_TUNE_EPOCHS, "lr": train_config.lr * FINE_TUNE_LR, **changes, "init": str(run)}
    return parent, replace(train_config, **changes)


def lineage_of(run: Path, parent: dict, training: list[Path], extra: dict) -> dict:
    """What a run came from: its parent (and the parent's own lineage), every dataset, and ``extra``."""
    data = [{"path": str(Path(root).resolve()), "fingerprint": load(root).fingerprint()} for root in training]
    before = parent.get("lineage") or {}
    return {
        "generation": int(before.get("generation", 0)) + 1,
        "parent": {"run": str(Path(run).resolve()), "model_sha256": parent["sha256"]["model.safetensors"]},
        "parent_lineage": before or None,
        "training_data": data,
        **extra,
    }


def improve(
    run: str | Path,
    training: list[str | Path],
    use: list[str | Path],
    out: str | Path,
    config: ImproveConfig = ImproveConfig(),
    encoder=None,
    progress: bool = True,
    overwrite: bool = False,
    control: bool = False,
) -> dict:
    """Train the successor of ``run`` on ``training`` plus what ``use`` teaches, into ``out``; with
    ``control``, on as many frames of new expert demonstrations per task as the use would have added."""
    from lilac.training.train import train

    run, out = Path(run), Path(out)
    training, use = [Path(p) for p in training], [Path(p) for p in use]
    for root in [*training, *use]:
        if not (root / "meta" / "info.json").exists():
            raise FileNotFoundError(f"{root}: no dataset there")
    if not use:
        raise ValueError("no use data given: improve learns from recorded use (record mode, or a study's round)")
    parent, train_config = parent_config(run, config)
    base = combine(training)
    derived = _fresh(out.parent / f"{out.name}-use-data")
    counts = derive(base, use, derived, config, train_config.seed)
    if counts["kept"] == 0:
        raise NothingToLearn(
            f"{', '.join(map(str, use))}: no frame to learn from ({counts['use_episodes']} use episodes of "
            f"{counts['episodes']}, {counts['completed']} completed, the others before any subtask; "
            "--failed keep would learn from failed episodes too)"
        )
    extra = {"use_data": counts.pop("sources"), "use_frames": counts, "rules": asdict(config)}
    if control:
        shutil.rmtree(derived)
        seed = int(np.random.SeedSequence([train_config.seed, CONTROL_STREAM, len(use)]).generate_state(1)[0])
        extra["control"] = expert_control(base, counts["kept_per_task"], derived, seed % 2**31)
    extra["derived_data"] = {"path": str(derived.resolve()), "fingerprint": load(derived).fingerprint()}
    lineage = lineage_of(run, parent, training, extra)
    summary = train([*training, derived], out, train_config, encoder, progress, overwrite, lineage=lineage)
    return {**summary, "lineage": lineage}
