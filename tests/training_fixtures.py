import pytest


@pytest.fixture(scope="session")
def tiny_run(tiny_dataset, encoder, tmp_path_factory):
    """A LILAC run trained on the tiny dataset (60 epochs of a few batches: seconds)."""
    from lilac.training.train import TrainConfig, train

    out = tmp_path_factory.mktemp("runs") / "lilac"
    train(tiny_dataset, out, TrainConfig(model="lilac", epochs=60, val_episodes=3), encoder=encoder, progress=False)
    return out


@pytest.fixture(scope="session")
def tiny_runs(tiny_run, tiny_dataset, encoder):
    """imitation/, lila/ and lilac/ side by side, each trained a few epochs on the tiny dataset."""
    from lilac.training.train import TrainConfig, train

    for model, epochs in (("lila", 60), ("imitation", 3)):
        config = TrainConfig(model=model, epochs=epochs, val_episodes=3)
        train(tiny_dataset, tiny_run.parent / model, config, encoder=encoder, progress=False)
    return tiny_run.parent
