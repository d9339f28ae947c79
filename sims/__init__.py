"""handcoach.sims: MuJoCo cart-pole and ball dribbling behind the Gymnasium API."""
import os as _os

# Offscreen MuJoCo rendering on machines without a display (must precede `import mujoco`).
if not _os.environ.get("DISPLAY"):
    _os.environ.setdefault("MUJOCO_GL", "egl")

__all__: list[str] = []
