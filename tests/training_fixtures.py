import pytest


@pytest.fixture(scope="session")
def tiny_run(tiny_dataset, encoder, tmp_path_factory):
    """A LILAC run trained for a few epochs on the tiny dataset."""
    from lilac.training.train import TrainConfig, train

    out = tmp_path_factory.mktemp("runs") / "lilac"
    train(tiny_dataset, out, TrainConfig(model="lilac", epochs=8, val_episodes=3), encoder=encoder, progress=False)
    return out
