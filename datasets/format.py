"""The annotation of a clip: typed objects, validation with errors that name file and field.

A clip's annotation is a JSON file with the clip's stem (DESIGN.md, "Clip folder")::

    {"version": 1, "fps": 30.0, "frame_size": [320, 240],
     "segments": [{"start": 12, "end": 57, "gesture": "positive"}],
     "boxes": [[12, 140, 60, 48, 64]],
     "meta": {"subject": "alice", "background": "office"}}

`load_annotation` checks everything the file alone can tell (syntax, fields, types, gestures,
segment order and overlap, boxes inside the frame); `check_against_clip` checks what needs the
clip too (frame count and size), and `open_clip` calls both.
"""
from __future__ import annotations

import json
import math
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = [
    "GESTURES",
    "FORMAT_VERSION",
    "ClipError",
    "Segment",
    "Box",
    "Annotation",
    "load_annotation",
    "save_annotation",
    "check_against_clip",
]

GESTURES: tuple[str, ...] = ("positive", "negative", "reward", "punishment", "neutral")
"""The five gestures of the paper, in the order the recogniser reports them."""

FORMAT_VERSION = 1
"""The annotation format version this code reads and writes."""


class ClipError(ValueError):
    """A clip or annotation breaks the clip-folder format.

    The message always starts with the file, then the field: ``"clips/a.json: fps: must be
    > 0. Got -3 instead."``. ``.path`` and ``.field`` hold them for programs; ``.problems``
    holds every message when one error reports a whole folder.
    """

    def __init__(self, path: str | os.PathLike | None, field: str | None, message: str,
                 problems: list[str] | None = None):
        self.path = None if path is None else str(path)
        self.field = field
        self.reason = message
        where = ": ".join(p for p in (self.path, field) if p)
        text = f"{where}: {message}" if where else message
        self.problems = problems if problems is not None else [text]
        super().__init__(text)


@dataclass(frozen=True, order=True)
class Segment:
    """Frames ``start`` .. ``end - 1`` in which the person holds ``gesture``."""

    start: int
    end: int
    gesture: str

    def __len__(self) -> int:
        return self.end - self.start

    def __contains__(self, frame: int) -> bool:
        return self.start <= frame < self.end


@dataclass(frozen=True, order=True)
class Box:
    """The hand's bounding box on one frame, in pixels: top-left ``(x, y)``, size ``(w, h)``."""

    frame: int
    x: int
    y: int
    w: int
    h: int

    def as_xywh(self) -> tuple[int, int, int, int]:
        return (self.x, self.y, self.w, self.h)


@dataclass(frozen=True)
class Annotation:
    """What a clip shows: held gestures (segments), hand boxes and free metadata.

    Parameters
    ----------
    version : int
        Format version, `FORMAT_VERSION`.
    fps : float
        Frames per second; frame ``i`` is at ``i / fps`` seconds.
    frame_size : (width, height)
        Frame size in pixels.
    segments : tuple of Segment
        Sorted by start, not overlapping.
    boxes : tuple of Box
        At most one per frame, sorted by frame. May be empty (boxes are optional).
    meta : dict
        Free metadata (subject, background, renderer settings...).
    """

    version: int
    fps: float
    frame_size: tuple[int, int]
    segments: tuple[Segment, ...] = ()
    boxes: tuple[Box, ...] = ()
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        object.__setattr__(self, "segments", tuple(sorted(self.segments)))
        object.__setattr__(self, "boxes", tuple(sorted(self.boxes)))
        object.__setattr__(self, "frame_size", tuple(int(v) for v in self.frame_size))
        object.__setattr__(self, "_box_index", {b.frame: b for b in self.boxes})

    def gesture_at(self, frame: int) -> str | None:
        """The gesture held at ``frame``, or None outside every segment."""
        for seg in self.segments:
            if seg.start <= frame < seg.end:
                return seg.gesture
            if seg.start > frame:
                break
        return None

    def box_at(self, frame: int) -> Box | None:
        """The hand's box on ``frame``, or None when none is annotated."""
        return self._box_index.get(frame)

    def labels(self, n_frames: int) -> list[str | None]:
        """The gesture of every frame ``0 .. n_frames - 1`` (None outside segments)."""
        out: list[str | None] = [None] * n_frames
        for seg in self.segments:
            for i in range(max(seg.start, 0), min(seg.end, n_frames)):
                out[i] = seg.gesture
        return out

    def to_dict(self) -> dict[str, Any]:
        return {
            "version": self.version,
            "fps": self.fps,
            "frame_size": list(self.frame_size),
            "segments": [{"start": s.start, "end": s.end, "gesture": s.gesture}
                         for s in self.segments],
            "boxes": [[b.frame, b.x, b.y, b.w, b.h] for b in self.boxes],
            "meta": self.meta,
        }

    @classmethod
    def from_dict(cls, data: Any, path: str | os.PathLike | None = None) -> "Annotation":
        """Validate a parsed JSON object and build the annotation; `ClipError` names the field."""
        return _parse(data, path)


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _parse(data: Any, path) -> Annotation:
    if not isinstance(data, dict):
        raise ClipError(path, None, f"the annotation must be a JSON object. "
                        f"Got {type(data).__name__} instead.")
    for key in ("version", "fps", "frame_size", "segments"):
        if key not in data:
            raise ClipError(path, key, "missing field (an annotation needs version, fps, "
                            "frame_size and segments).")
    unknown = sorted(set(data) - {"version", "fps", "frame_size", "segments", "boxes", "meta"})
    if unknown:
        raise ClipError(path, unknown[0], "unknown field (known: version, fps, frame_size, "
                        "segments, boxes, meta; put free data in meta).")

    version = data["version"]
    if version != FORMAT_VERSION or not _is_int(version):
        raise ClipError(path, "version", f"unknown version {version!r}; this handcoach reads "
                        f"version {FORMAT_VERSION}.")

    fps = data["fps"]
    if not _is_number(fps) or not math.isfinite(fps) or fps <= 0:
        raise ClipError(path, "fps", f"must be a number > 0. Got {fps!r} instead.")

    size = data["frame_size"]
    if (not isinstance(size, list) or len(size) != 2 or not all(_is_int(v) for v in size)
            or min(size) <= 0):
        raise ClipError(path, "frame_size", f"must be [width, height] with two integers > 0. "
                        f"Got {size!r} instead.")
    width, height = size

    raw_segments = data["segments"]
    if not isinstance(raw_segments, list):
        raise ClipError(path, "segments", f"must be a list. Got {type(raw_segments).__name__}.")
    segments = []
    for k, s in enumerate(raw_segments):
        name = f"segments[{k}]"
        if not isinstance(s, dict):
            raise ClipError(path, name, 'must be an object {"start", "end", "gesture"}. '
                            f"Got {s!r} instead.")
        for key in ("start", "end", "gesture"):
            if key not in s:
                raise ClipError(path, f"{name}.{key}", "missing field.")
        extra = sorted(set(s) - {"start", "end", "gesture"})
        if extra:
            raise ClipError(path, f"{name}.{extra[0]}", "unknown field (a segment has start, "
                            "end, gesture).")
        start, end, gesture = s["start"], s["end"], s["gesture"]
        for key, v in (("start", start), ("end", end)):
            if not _is_int(v) or v < 0:
                raise ClipError(path, f"{name}.{key}", f"must be an integer >= 0. "
                                f"Got {v!r} instead.")
        if end <= start:
            raise ClipError(path, f"{name}.end", f"({end}) must be after start ({start}); "
                            "end is exclusive.")
        if gesture not in GESTURES:
            hint = _did_you_mean(gesture)
            raise ClipError(path, f"{name}.gesture", f"unknown gesture {gesture!r}; expected "
                            f"one of {', '.join(GESTURES)}.{hint}")
        segments.append((k, Segment(start, end, gesture)))
    order = sorted(segments, key=lambda ks: ks[1].start)
    for (ka, a), (kb, b) in zip(order, order[1:]):
        if b.start < a.end:
            raise ClipError(path, f"segments[{kb}]", f"frames {b.start}..{b.end} overlap "
                            f"segments[{ka}] (frames {a.start}..{a.end}); segments must not "
                            "overlap.")

    raw_boxes = data.get("boxes", [])
    if not isinstance(raw_boxes, list):
        raise ClipError(path, "boxes", f"must be a list. Got {type(raw_boxes).__name__}.")
    boxes, seen = [], {}
    for k, b in enumerate(raw_boxes):
        name = f"boxes[{k}]"
        if not isinstance(b, list) or len(b) != 5 or not all(_is_int(v) for v in b):
            raise ClipError(path, name, "must be [frame, x, y, w, h] with five integers. "
                            f"Got {b!r} instead.")
        frame, x, y, w, h = b
        if frame < 0:
            raise ClipError(path, name, f"frame {frame} does not exist (frames start at 0).")
        if w <= 0 or h <= 0:
            raise ClipError(path, name, f"w and h must be > 0. Got w={w}, h={h}.")
        if x < 0 or y < 0 or x + w > width or y + h > height:
            raise ClipError(path, name, f"box x={x}, y={y}, w={w}, h={h} lies outside the "
                            f"{width}x{height} frame.")
        if frame in seen:
            raise ClipError(path, name, f"second box for frame {frame} (first: "
                            f"boxes[{seen[frame]}]); one box per frame.")
        seen[frame] = k
        boxes.append(Box(frame, x, y, w, h))

    meta = data.get("meta", {})
    if not isinstance(meta, dict):
        raise ClipError(path, "meta", f"must be an object. Got {type(meta).__name__} instead.")
    return Annotation(version, float(fps), (width, height), tuple(s for _, s in segments),
                      tuple(boxes), meta)


def _did_you_mean(word: Any) -> str:
    if not isinstance(word, str):
        return ""
    import difflib

    close = difflib.get_close_matches(word.lower(), GESTURES, n=1)
    return f" Did you mean {close[0]!r}?" if close else ""


def load_annotation(path: str | os.PathLike) -> Annotation:
    """Read and validate an annotation file.

    Raises
    ------
    ClipError
        Naming the file and the field (and the line, for a JSON syntax error).
    FileNotFoundError
        When the file does not exist.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise FileNotFoundError(f"{path}: annotation file not found.") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ClipError(path, None, f"cannot read the annotation ({exc}).") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ClipError(path, None, f"JSON syntax error at line {exc.lineno}, column "
                        f"{exc.colno}: {exc.msg}.") from None
    return _parse(data, path)


def save_annotation(path: str | os.PathLike, annotation: Annotation) -> None:
    """Write ``annotation`` as JSON, atomically (a temp file renamed over ``path``)."""
    path = Path(path)
    _parse(annotation.to_dict(), path)  # never write what we would refuse to read
    text = json.dumps(annotation.to_dict(), indent=1) + "\n"
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def check_against_clip(annotation: Annotation, n_frames: int, frame_size: tuple[int, int],
                       path: str | os.PathLike | None) -> None:
    """Check what needs the clip: frame size, segments and boxes within its frames.

    Raises
    ------
    ClipError
        Naming the annotation file and the field.
    """
    if tuple(annotation.frame_size) != tuple(frame_size):
        w, h = annotation.frame_size
        raise ClipError(path, "frame_size", f"[{w}, {h}] disagrees with the clip's frames, "
                        f"which are {frame_size[0]}x{frame_size[1]}.")
    for k, seg in enumerate(annotation.segments):
        if seg.end > n_frames:
            raise ClipError(path, f"segments[{k}].end", f"({seg.end}) runs past the clip's "
                            f"last frame ({n_frames - 1}; end is exclusive, so at most "
                            f"{n_frames}).")
    for k, box in enumerate(annotation.boxes):
        if box.frame >= n_frames:
            raise ClipError(path, f"boxes[{k}]", f"frame {box.frame} does not exist; the clip "
                            f"has frames 0..{n_frames - 1}.")
