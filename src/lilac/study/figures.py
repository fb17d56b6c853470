"""The study's figures: success by condition (the paper's results figure) and end-effector paths."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lilac.world.tasks import SUBTASKS


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def success_chart(result: dict, out: Path) -> Path:
    """Grouped bars: pooled success per subtask, one bar per condition, with 95% Wilson intervals."""
    plt = _pyplot()
    names = list(result["pooled"])
    width = 0.8 / len(names)
    fig, ax = plt.subplots(figsize=(2.2 + 1.6 * len(SUBTASKS), 3.8))
    x = np.arange(len(SUBTASKS))
    for i, name in enumerate(names):
        row = result["pooled"][name]
        rates = np.array([row[s] for s in SUBTASKS])
        ci = np.array([row["ci95"][s] for s in SUBTASKS])
        errors = np.stack([rates - ci[:, 0], ci[:, 1] - rates])
        ax.bar(x + (i - (len(names) - 1) / 2) * width, rates, width, yerr=errors, capsize=3, label=name)
    ax.set_xticks(x, SUBTASKS)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("success rate (all tasks)")
    episodes = result["pooled"][names[0]]["episodes"]
    ax.set_title(f"Simulated study: {episodes} episodes per condition, 95% Wilson intervals", fontsize=10)
    ax.legend(fontsize=8, ncol=min(len(names), 3))
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def path_chart(training: list[np.ndarray], rollouts: dict[str, list[np.ndarray]], task: str, out: Path) -> Path:
    """3D end-effector paths: the training demonstrations, then each condition's study rollouts."""
    plt = _pyplot()
    panels = [("training", training), *rollouts.items()]
    fig = plt.figure(figsize=(4.2 * len(panels), 4.2))
    first = None
    for i, (title, paths) in enumerate(panels):
        ax = fig.add_subplot(1, len(panels), i + 1, projection="3d")
        for path in paths:
            path = np.asarray(path)
            ax.plot(path[:, 0], path[:, 1], path[:, 2], linewidth=0.8, alpha=0.8)
            ax.scatter(*path[-1], color="k", s=4)
        if first is None:
            first = ax
        else:  # one shared view, so the panels compare
            ax.set_xlim(first.get_xlim())
            ax.set_ylim(first.get_ylim())
            ax.set_zlim(first.get_zlim())
        ax.set_title(f"{task}: {title} ({len(paths)})", fontsize=10)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_zlabel("z (m)")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
