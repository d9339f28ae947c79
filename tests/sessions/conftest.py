"""Fixtures of the session tests: a small recogniser trained once, a rendered teacher clip."""
from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def gesture_model(synthetic_clips):
    """A recogniser trained on the shared rendered clips (small grid: seconds)."""
    from handcoach.gestures import TrainConfig, train_model

    config = TrainConfig(C_grid=(0.1,), threshold_grid=(-0.25,), n_splits=2, frame_step=2)
    return train_model(synthetic_clips, config, progress=False, log=lambda *a: None)


@pytest.fixture(scope="session")
def gesture_model_path(gesture_model, tmp_path_factory) -> Path:
    from handcoach.gestures import save_model

    return save_model(gesture_model, tmp_path_factory.mktemp("model") / "model")


@pytest.fixture(scope="session")
def teacher_clip(synthetic_clips_dir) -> Path:
    """A rendered clip (two gestures, ~3-4 s, 320x240 at 30 fps) standing in for a teacher video."""
    return synthetic_clips_dir / "clip-000.mkv"
