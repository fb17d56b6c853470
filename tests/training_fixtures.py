import pytest


@pytest.fixture(scope="session")
def tiny_run(tiny_dataset, encoder, tmp_path_factory):
    """A LILAC run trained for a few epochs on the tiny dataset."""
    from lilac.training.train import TrainConfig, train

    out = tmp_path_factory.mktemp("runs") / "lilac"
    train(tiny_dataset, out, TrainConfig(model="lilac", epochs=8, val_episodes=3), encoder=encoder, progress=False)
    return out


@pytest.fixture(scope="session")
def tiny_runs(tiny_run, tiny_dataset, encoder):
    """imitation/, lila/ and lilac/ side by side, each trained a few epochs on the tiny dataset."""
    from lilac.training.train import TrainConfig, train

    for model in ("lila", "imitation"):
        config = TrainConfig(model=model, epochs=3, val_episodes=3)
        train(tiny_dataset, tiny_run.parent / model, config, encoder=encoder, progress=False)
    return tiny_run.parent
