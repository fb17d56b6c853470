import pytest

from lilac.data.generate import GenerateConfig, generate

SIZE = (48, 64)  # height, width of the camera dataset's frames: small, so rendering is quick


@pytest.fixture(scope="session")
def camera_dataset(tmp_path_factory):
    """Five demos with a wrist camera (rendering is the slow part: ~30 ms a frame on llvmpipe)."""
    root = tmp_path_factory.mktemp("cams") / "ds"
    generate(
        root, GenerateConfig(1, 0, seed=5, workers=2, cameras=("wrist",), camera_height=SIZE[0], camera_width=SIZE[1])
    )
    return root
