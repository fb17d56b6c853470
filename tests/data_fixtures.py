import shutil
from pathlib import Path

import pytest

from lilac.data.generate import GenerateConfig, generate


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory) -> Path:
    """One demo per task and one segment per correction: every kind of episode, in seconds."""
    root = tmp_path_factory.mktemp("data") / "tiny"
    generate(root, GenerateConfig(demos_per_task=1, segments_per_correction=1, seed=3, workers=2))
    return root


@pytest.fixture()
def broken_copy(tiny_dataset, tmp_path) -> Path:
    copy = tmp_path / "copy"
    shutil.copytree(tiny_dataset, copy)
    return copy
