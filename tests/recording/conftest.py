"""Fixtures for the recording tools: rendered "camera" videos whose holds follow a prompt schedule."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

# persons.py beside this file; synth.py (the gestures tests' hand-like drawings) for the
# stillness unit tests.
sys.path.insert(0, str(Path(__file__).parent.parent / "gestures"))
sys.path.insert(0, str(Path(__file__).parent))

from persons import render_person  # noqa: E402


@pytest.fixture(scope="session")
def person_video(tmp_path_factory):
    """A rendered person following SCHEDULE (plain wall), and its truth annotation."""
    folder = tmp_path_factory.mktemp("camera")
    return render_person(folder / "person.mkv", seed=0)
