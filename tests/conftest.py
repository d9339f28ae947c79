"""Shared pytest configuration. Part-specific fixtures live in tests/<part>/conftest.py."""
import os

# Offscreen MuJoCo rendering for every test (the parts set it too; this makes it explicit).
if not os.environ.get("DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "egl")
