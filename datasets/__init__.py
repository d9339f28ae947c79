"""handcoach.datasets: clips on disk (format, readers, writers) and synthetic hand renders."""
import os as _os

# Offscreen MuJoCo rendering on machines without a display (must precede `import mujoco`).
if not _os.environ.get("DISPLAY"):
    _os.environ.setdefault("MUJOCO_GL", "egl")

__all__: list[str] = []
