"""Scripted experts, one per task: ``make_expert(task, seed)``."""

from __future__ import annotations

from lilac.world.experts.base import Expert, ExpertConfig
from lilac.world.experts.clean_trash import CleanTrashExpert
from lilac.world.experts.insert_book import InsertBookExpert
from lilac.world.experts.open_drawer import OpenDrawerExpert
from lilac.world.experts.transfer_pen import TransferPenExpert
from lilac.world.experts.water_plant import WaterPlantExpert
from lilac.world.tasks import get_task

EXPERTS: dict[str, type[Expert]] = {
    "clean-trash": CleanTrashExpert,
    "transfer-pen": TransferPenExpert,
    "open-drawer": OpenDrawerExpert,
    "insert-book": InsertBookExpert,
    "water-plant": WaterPlantExpert,
}


def make_expert(task: str, seed: int = 0, config: ExpertConfig | None = None) -> Expert:
    return EXPERTS[get_task(task).name](seed=seed, config=config)


__all__ = ["EXPERTS", "Expert", "ExpertConfig", "make_expert"]
