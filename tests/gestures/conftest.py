import sys
from pathlib import Path

# synth.py (hand-like drawings for the stage tests) sits beside the tests.
sys.path.insert(0, str(Path(__file__).parent))

import pytest  # noqa: E402

import synth  # noqa: E402

_COLOURS = [(80, 130, 200), (60, 100, 160), (120, 170, 230)]


@pytest.fixture(scope="session")
def synth_clips(tmp_path_factory):
    """A small folder of drawn clips: 4 clips with all five gestures (in different orders,
    skin colours and sizes) and one clip without a hand. 160x120 at 30 fps."""
    folder = tmp_path_factory.mktemp("synth_clips")
    g = synth.GESTURES
    for i in range(4):
        order = [g[(i + 2 * k) % 5] for k in range(5)]
        synth.write_clip(folder / f"c{i}.mkv", order, seed=i, colour=_COLOURS[i % 3],
                         scale=0.9 + 0.1 * (i % 3), n_hold=16,
                         meta={"seed": i, "skin": ["light", "dark", "pale"][i % 3]})
    synth.write_clip(folder / "empty.mkv", (), seed=9, meta={"seed": 9, "skin": "none"})
    return folder


@pytest.fixture(scope="session")
def synth_model(synth_clips):
    """A recogniser trained on `synth_clips` (small grid: seconds)."""
    from handcoach.datasets import list_clips
    from handcoach.gestures import TrainConfig, train_model

    config = TrainConfig(C_grid=(0.1, 1.0), threshold_grid=(-0.25, 0.0), n_splits=2)
    return train_model(list_clips(synth_clips), config, progress=False, log=lambda *a: None)


@pytest.fixture(scope="session")
def synth_box_model(synth_clips):
    """`synth_model`'s settings (one C, one threshold, no cross-validation) with a box scorer
    (`TrainConfig.box_choice`)."""
    from handcoach.datasets import list_clips
    from handcoach.gestures import TrainConfig, train_model

    config = TrainConfig(C_grid=(0.1,), threshold_grid=(0.0,), n_splits=0, box_choice=True)
    return train_model(list_clips(synth_clips), config, progress=False, log=lambda *a: None)


class _NoTorch:
    """A meta-path finder under which `import torch` fails as it does where PyTorch is not installed."""

    def find_spec(self, name, path=None, target=None):
        if name == "torch" or name.startswith("torch."):
            raise ImportError(f"No module named {name!r} (hidden by the test)")
        return None


@pytest.fixture
def no_torch(monkeypatch):
    """PyTorch as if it were not installed (whether or not it is)."""
    for name in [m for m in sys.modules if m == "torch" or m.startswith("torch.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setattr(sys, "meta_path", [_NoTorch(), *sys.meta_path])
