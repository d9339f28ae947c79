"""handcoach.datasets: clips on disk (format, readers, writers) and synthetic hand renders."""
import os as _os

# Offscreen MuJoCo rendering on machines without a display (must precede `import mujoco`).
if not _os.environ.get("DISPLAY"):
    _os.environ.setdefault("MUJOCO_GL", "egl")

from .clips import (  # noqa: E402
    FRAME_SUFFIXES,
    VIDEO_SUFFIXES,
    Clip,
    ClipSummary,
    list_clips,
    summarize_clips,
    open_clip,
    open_video,
    write_clip,
)
from .render import RENDER_VERSION, contact_sheet, render_clip, render_clips  # noqa: E402
from .sprites import VIEWS, Appearance, SpriteBank  # noqa: E402
from .stream import GestureStream, Hold, StreamFrame  # noqa: E402
from .format import (  # noqa: E402
    FORMAT_VERSION,
    GESTURES,
    Annotation,
    Box,
    ClipError,
    Segment,
    check_against_clip,
    load_annotation,
    save_annotation,
)

__all__ = [
    "GESTURES",
    "FORMAT_VERSION",
    "VIDEO_SUFFIXES",
    "FRAME_SUFFIXES",
    "ClipError",
    "Segment",
    "Box",
    "Annotation",
    "load_annotation",
    "save_annotation",
    "check_against_clip",
    "Clip",
    "open_clip",
    "open_video",
    "list_clips",
    "write_clip",
    "ClipSummary",
    "summarize_clips",
    "RENDER_VERSION",
    "render_clip",
    "render_clips",
    "contact_sheet",
    "GestureStream",
    "StreamFrame",
    "Hold",
    "Appearance",
    "SpriteBank",
    "VIEWS",
]
