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
    from lilac.data.summary import plot_path_panels

    panels = [
        (f"{task}: {title} ({len(paths)})", paths) for title, paths in [("training", training), *rollouts.items()]
    ]
    return plot_path_panels(panels, out, mark="end", same_view=True)
