"""What the study page shows: the light view sent with every state, and the current step's content."""

from __future__ import annotations

from pathlib import Path

from lilac.humanstudy.materials import Materials
from lilac.humanstudy.plan import Plan, id_range
from lilac.humanstudy.protocol import EPISODE_KINDS, Progress
from lilac.humanstudy.videos import video_path


def step_view(plan: Plan, progress: Progress | None, pid: str | None, manual: bool) -> dict:
    """Where the participant is: the step, its phase and attempt, and the last episode's result."""
    if progress is None:
        return {"participant": None, "ids": id_range(plan)}
    step = progress.step
    view = {
        "participant": pid,
        "step": progress.index,
        "steps": len(progress.steps),
        "kind": step.kind,
        "phase": progress.phase,
        "attempt": progress.attempt,
        "blocks": len(plan.config.conditions),
        "trials": plan.config.trials_per_task,
        "manual": manual and step.kind in EPISODE_KINDS,
        **step.as_dict(),
    }
    view.pop("index", None)
    if progress.ended is not None:
        view["result"] = {k: progress.ended.get(k) for k in ("outcome", "subtasks", "seconds", "seconds_to_complete")}
    return view


def step_content(view: dict, progress: Progress | None, materials: Materials, root: Path, blocks: int) -> dict:
    """The ``study`` message for the current step: ``view`` plus the words, video or questionnaire."""
    if progress is None:
        return {"type": "study", **view, "content": {"kind": "join"}}
    step = progress.step
    method = f"Method {step.block + 1} of {blocks}" if step.block is not None else None
    content: dict = {"kind": step.kind, "method": method}
    if step.kind == "instructions":
        content["blocks"] = materials.instructions
    elif step.kind == "done":
        content["blocks"] = materials.done
    elif step.kind == "description":
        content["blocks"] = materials.conditions[step.condition]
    elif step.kind in ("video", *EPISODE_KINDS):
        content["task_text"] = materials.tasks[step.task]
        if step.kind == "video":
            content["video"] = f"/study-media/{step.task}.mp4" if video_path(root, step.task).exists() else None
    elif step.kind == "survey":
        survey = materials.survey
        content |= {"points": survey.points, "low": survey.low, "high": survey.high}
        content["items"] = [{"id": i.id, "text": i.text} for i in survey.items]
        content["answers"], content["submitted"] = dict(progress.answers), progress.submitted
    return {"type": "study", **view, "content": content}
