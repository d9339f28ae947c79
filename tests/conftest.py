"""Shared pytest configuration and the vision fixtures: small rendered clip folders.

Fixtures (session-scoped, built once and cached on disk under pytest's cache directory,
keyed by the renderer's source, so repeated runs reuse them and a renderer change rebuilds):

``synthetic_clips_dir``
    A folder of 6 annotated clips, 320x240 at 30 fps, FFV1 .mkv: ``clip-000`` .. ``clip-004``
    each show two gestures (clip i: GESTURES[i] then GESTURES[(i + 1) % 5], each held
    0.5-1.0 s, so every gesture is held twice over the set), about 3-4 s each, with boxes on
    every frame the hand is visible; ``clip-005`` shows the room only (no segments, no boxes).
``synthetic_clips``
    ``list_clips(synthetic_clips_dir)``: the six `Clip` objects, by name.
``synthetic_clips_small_dir``
    The same six clips at 160x120 (a different seed), for tests that only need pixels.
"""
import hashlib
import os
import shutil
from pathlib import Path

import pytest

# Offscreen MuJoCo rendering for every test (the parts set it too; this makes it explicit).
if not os.environ.get("DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "egl")

_FIXTURE_SEED = 20150
_REPO = Path(__file__).resolve().parents[1]


def _renderer_key() -> str:
    """Digest of the renderer's source: a change there rebuilds the cached clips."""
    h = hashlib.sha256()
    for f in sorted((_REPO / "datasets").glob("*.py")) + sorted(
            (_REPO / "datasets").glob("*.xml")):
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:12]


def _build_set(folder: Path, seed: int, size: tuple[int, int]) -> None:
    from handcoach.datasets import GESTURES, render_clip

    for i in range(5):
        render_clip(folder / f"clip-{i:03d}.mkv", seed * 100 + i, size=size, fps=30.0,
                    gestures=[GESTURES[i], GESTURES[(i + 1) % 5]], hold=(0.5, 1.0))
    render_clip(folder / "clip-005.mkv", seed * 100 + 5, size=size, fps=30.0, no_hand=True,
                duration=3.0)


def _cached_set(request, tmp_path_factory, seed: int, size: tuple[int, int]) -> Path:
    name = f"handcoach-clips-{size[0]}x{size[1]}-s{seed}-{_renderer_key()}"
    try:
        root = Path(request.config.cache.mkdir("handcoach"))
    except Exception:  # no cache provider (-p no:cacheprovider): a per-run folder
        root = tmp_path_factory.mktemp("handcoach-cache")
    folder = root / name
    if (folder / ".complete").exists():
        return folder
    build = root / f".{name}.building-{os.getpid()}"
    shutil.rmtree(build, ignore_errors=True)
    build.mkdir(parents=True)
    _build_set(build, seed, size)
    (build / ".complete").write_text("ok\n")
    shutil.rmtree(folder, ignore_errors=True)
    try:
        build.rename(folder)
    except OSError:  # another process finished first
        shutil.rmtree(build, ignore_errors=True)
    for old in root.glob("handcoach-clips-*"):  # drop sets of older renderers
        if old.name != name and old.name.startswith(f"handcoach-clips-{size[0]}x{size[1]}-s{seed}-"):
            shutil.rmtree(old, ignore_errors=True)
    return folder


@pytest.fixture(scope="session")
def synthetic_clips_dir(request, tmp_path_factory) -> Path:
    """Folder of 6 rendered clips at 320x240 (see the module docstring)."""
    return _cached_set(request, tmp_path_factory, _FIXTURE_SEED, (320, 240))


@pytest.fixture(scope="session")
def synthetic_clips(synthetic_clips_dir):
    """The 6 clips of `synthetic_clips_dir`, opened and validated."""
    from handcoach.datasets import list_clips

    return list_clips(synthetic_clips_dir)


@pytest.fixture(scope="session")
def synthetic_clips_small_dir(request, tmp_path_factory) -> Path:
    """Folder of 6 rendered clips at 160x120."""
    return _cached_set(request, tmp_path_factory, _FIXTURE_SEED + 1, (160, 120))
