import pytest

from lilac.world.sim import DeskSim


@pytest.fixture(scope="module")
def sim() -> DeskSim:
    """One compiled desk per test module (compiling takes about a second)."""
    return DeskSim()
