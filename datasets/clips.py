"""Clips on disk: video files and numbered-frame folders, read lazily; FFV1 .mkv written atomically.

A clip is a video file (any container OpenCV reads) or a folder of numbered frames
(``000000.png``, ``000001.png``, ... or JPEG), with an annotation of the same stem beside it
(`handcoach.datasets.format`). Frames are read one at a time, so a clip never has to fit in
memory.
"""
from __future__ import annotations

import os
import re
import shutil
import tempfile
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path

import numpy as np

from .format import Annotation, ClipError, check_against_clip, load_annotation, save_annotation
from .mkv import make_reproducible

__all__ = [
    "VIDEO_SUFFIXES",
    "FRAME_SUFFIXES",
    "Clip",
    "open_clip",
    "open_video",
    "list_clips",
    "write_clip",
    "ClipSummary",
    "summarize_clips",
]

VIDEO_SUFFIXES = (".mkv", ".mp4", ".avi", ".mov", ".webm", ".m4v", ".mpg", ".mpeg", ".wmv",
                  ".ogv", ".flv")
FRAME_SUFFIXES = (".png", ".jpg", ".jpeg")
_NUMBERED = re.compile(r"^(\d+)$")


def _cv2():
    import cv2

    return cv2


class Clip:
    """One clip: a video file or frame folder, and its annotation (None for a bare video).

    Attributes
    ----------
    path : Path
        The video file or frame folder.
    annotation : Annotation or None
    n_frames : int
    fps : float
        From the annotation (or the container, for `open_video`).
    frame_size : (width, height)
    """

    def __init__(self, path: Path, annotation: Annotation | None, n_frames: int, fps: float,
                 frame_size: tuple[int, int], frame_files: list[Path] | None = None):
        self.path = Path(path)
        self.annotation = annotation
        self.n_frames = int(n_frames)
        self.fps = float(fps)
        self.frame_size = (int(frame_size[0]), int(frame_size[1]))
        self._frame_files = frame_files

    @property
    def name(self) -> str:
        return self.path.stem if self.path.is_file() else self.path.name

    @property
    def duration(self) -> float:
        """Length in seconds."""
        return self.n_frames / self.fps

    def __len__(self) -> int:
        return self.n_frames

    def __repr__(self) -> str:
        w, h = self.frame_size
        return f"Clip({str(self.path)!r}, {self.n_frames} frames, {self.fps:g} fps, {w}x{h})"

    def frames(self) -> Iterator[tuple[int, float, np.ndarray]]:
        """Yield ``(index, t_seconds, frame)`` lazily; frame is (H, W, 3) uint8 BGR.

        Raises
        ------
        ClipError
            When a frame cannot be decoded or has another size than the clip's.
        """
        if self._frame_files is not None:
            yield from self._folder_frames()
        else:
            yield from self._video_frames()

    def read(self) -> np.ndarray:
        """All frames as one (n, H, W, 3) uint8 array (for small clips and tests)."""
        w, h = self.frame_size
        out = np.empty((self.n_frames, h, w, 3), np.uint8)
        for i, _, frame in self.frames():
            out[i] = frame
        return out

    def _check_frame(self, frame, i, where):
        w, h = self.frame_size
        if frame is None:
            raise ClipError(where, None, f"frame {i} cannot be read (corrupt or unsupported).")
        if frame.ndim == 2:
            frame = np.repeat(frame[:, :, None], 3, axis=2)
        if frame.shape[:2] != (h, w):
            raise ClipError(where, None, f"frame {i} is {frame.shape[1]}x{frame.shape[0]}, "
                            f"but the clip's frames are {w}x{h}.")
        return frame[:, :, :3]

    def _folder_frames(self):
        cv2 = _cv2()
        for i, f in enumerate(self._frame_files):
            frame = cv2.imread(str(f), cv2.IMREAD_COLOR)
            yield i, i / self.fps, self._check_frame(frame, i, f)

    def _video_frames(self):
        cap = _open_capture(self.path)
        try:
            for i in range(self.n_frames):
                ok, frame = cap.read()
                if not ok:
                    raise ClipError(self.path, None, f"the video ends at frame {i}, before the "
                                    f"{self.n_frames} frames its header announces.")
                yield i, i / self.fps, self._check_frame(frame, i, self.path)
        finally:
            cap.release()


def _open_capture(path: Path):
    cv2 = _cv2()
    if not path.exists():
        raise ClipError(path, None, "video file not found.")
    cap = cv2.VideoCapture(str(path))
    # VideoCapture fails silently: an unreadable file just is not "opened".
    if not cap.isOpened():
        cap.release()
        raise ClipError(path, None, "cannot open the video (not a video file, corrupt, or a "
                        "codec this OpenCV build cannot decode).")
    return cap


def _probe_video(path: Path) -> tuple[int, float, tuple[int, int]]:
    """(n_frames, container fps, (w, h)) of a video; counts frames when the header does not."""
    cv2 = _cv2()
    cap = _open_capture(path)
    try:
        n = int(round(cap.get(cv2.CAP_PROP_FRAME_COUNT)))
        fps = float(cap.get(cv2.CAP_PROP_FPS))
        size = (int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT)))
        ok, frame = cap.read()
        if not ok:
            raise ClipError(path, None, "the video has no readable frame.")
        size = (frame.shape[1], frame.shape[0])
        if n <= 0:  # streams without a frame count in the header: count them
            n = 1
            while cap.grab():
                n += 1
    finally:
        cap.release()
    return n, fps, size


def _frame_files(folder: Path) -> list[Path]:
    """The numbered frames of a folder, in order; raises on a gap or mixed names."""
    numbered = []
    for f in folder.iterdir():
        if f.name.startswith(".") or f.suffix.lower() not in FRAME_SUFFIXES:
            continue
        m = _NUMBERED.match(f.stem)
        if m:
            numbered.append((int(m.group(1)), f))
    if not numbered:
        raise ClipError(folder, None, "frame folder holds no numbered frames "
                        "(expected 000000.png, 000001.png, ... or .jpg).")
    numbered.sort()
    first = numbered[0][0]
    if first not in (0, 1):
        raise ClipError(folder, None, f"frame numbering starts at {first}; it must start at "
                        "0 (or 1).")
    for k, (num, f) in enumerate(numbered):
        if num != first + k:
            if num == first + k - 1:
                raise ClipError(folder, None, f"frame number {num} appears twice "
                                f"({numbered[k - 1][1].name}, {f.name}).")
            raise ClipError(folder, None, f"gap in the frame numbering: frame "
                            f"{first + k} is missing (next is {f.name}).")
    return [f for _, f in numbered]


def _annotation_path(clip_path: Path) -> Path:
    return clip_path.with_name((clip_path.stem if clip_path.suffix else clip_path.name) + ".json")


def _find_media(json_path: Path) -> Path | None:
    folder = json_path.with_suffix("")
    if folder.is_dir():
        return folder
    for suffix in VIDEO_SUFFIXES:
        for cand in (json_path.with_suffix(suffix), json_path.with_suffix(suffix.upper())):
            if cand.is_file():
                return cand
    return None


def _probe(path: Path, fps_hint: float | None) -> tuple[int, float, tuple[int, int], list | None]:
    if path.is_dir():
        files = _frame_files(path)
        cv2 = _cv2()
        first = cv2.imread(str(files[0]), cv2.IMREAD_COLOR)
        if first is None:
            raise ClipError(files[0], None, "cannot read the frame image (corrupt or not an "
                            "image).")
        return len(files), fps_hint or 0.0, (first.shape[1], first.shape[0]), files
    n, fps, size = _probe_video(path)
    return n, fps, size, None


def open_clip(path: str | os.PathLike) -> Clip:
    """Open a clip with its annotation and validate both.

    Parameters
    ----------
    path : path
        The video file, the frame folder, or the annotation ``.json`` beside either.

    Raises
    ------
    ClipError
        Naming the file (and the field) that breaks the format: a missing or unreadable
        video, a gap in a frame folder, a missing annotation, or an annotation that disagrees
        with the clip.
    """
    path = Path(path)
    if path.suffix.lower() == ".json":
        media = _find_media(path)
        if media is None:
            raise ClipError(path, None, "annotation without a clip: no video file "
                            f"({'/'.join(VIDEO_SUFFIXES)}) or frame folder named "
                            f"{path.stem!r} beside it.")
        ann_path, path = path, media
    else:
        if not path.exists():
            raise ClipError(path, None, "clip not found (no such video file or frame folder).")
        ann_path = _annotation_path(path)
        if not ann_path.is_file():
            raise ClipError(path, None, f"clip without an annotation: expected {ann_path.name} "
                            "beside it.")
    annotation = load_annotation(ann_path)
    n, _, size, files = _probe(path, annotation.fps)
    check_against_clip(annotation, n, size, ann_path)
    return Clip(path, annotation, n, annotation.fps, size, files)


def open_video(path: str | os.PathLike, fps: float | None = None) -> Clip:
    """Open a bare video file or frame folder, without an annotation (``teach --video``).

    Parameters
    ----------
    fps : float, optional
        Frame rate; by default the container's (required for a frame folder).
    """
    path = Path(path)
    if not path.exists():
        raise ClipError(path, None, "video not found (no such file or frame folder).")
    n, container_fps, size, files = _probe(path, fps)
    rate = fps if fps is not None else container_fps
    if not rate or rate <= 0 or not np.isfinite(rate):
        raise ClipError(path, "fps", "the frame rate is unknown; pass fps explicitly.")
    return Clip(path, None, n, rate, size, files)


def list_clips(folder: str | os.PathLike) -> list[Clip]:
    """Open and validate every clip of a folder, sorted by name.

    Raises
    ------
    ClipError
        Listing every problem of the folder (``.problems``), each naming its file: bad
        annotations, unreadable videos, annotations without a clip and clips without one.
    FileNotFoundError
        When ``folder`` does not exist.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(f"{folder}: clip folder not found.")
    jsons, media = {}, {}
    for entry in sorted(folder.iterdir()):
        if entry.name.startswith("."):  # hidden files, including our own temp files
            continue
        if entry.is_dir():
            media.setdefault(entry.name, []).append(entry)
        elif entry.suffix.lower() == ".json":
            jsons[entry.stem] = entry
        elif entry.suffix.lower() in VIDEO_SUFFIXES:
            media.setdefault(entry.stem, []).append(entry)
    clips, problems = [], []
    for stem in sorted(set(jsons) | set(media)):
        if stem not in media:
            problems.append(str(ClipError(jsons[stem], None, "annotation without a clip: no "
                                          f"video file or frame folder named {stem!r}.")))
            continue
        if len(media[stem]) > 1:
            names = ", ".join(p.name for p in media[stem])
            problems.append(str(ClipError(folder / stem, None, f"several clips share the stem "
                                          f"{stem!r} ({names}); one annotation cannot serve "
                                          "them all.")))
            continue
        if stem not in jsons:
            problems.append(str(ClipError(media[stem][0], None, "clip without an annotation: "
                                          f"expected {stem}.json beside it.")))
            continue
        try:
            clips.append(open_clip(media[stem][0]))
        except ClipError as exc:
            problems.append(str(exc))
    if problems:
        head = problems[0] if len(problems) == 1 else (
            f"{folder}: {len(problems)} problems:\n  " + "\n  ".join(problems))
        raise ClipError(None, None, head, problems=problems)
    if not clips:
        raise ClipError(folder, None, "the folder holds no clips (video files or frame "
                        "folders with same-stem .json annotations).")
    return clips


def write_clip(path: str | os.PathLike, frames: Iterable[np.ndarray], annotation: Annotation,
               finish: Callable[[Annotation], Annotation] | None = None) -> Clip:
    """Write frames and annotation losslessly and atomically; return the opened clip.

    ``path`` ending in ``.mkv`` writes FFV1 in Matroska, made byte-reproducible (the same
    frames give the same file); a path without a suffix writes a folder of numbered PNGs.
    Frames go to a hidden temporary name first, renamed into place only when complete; the
    annotation is renamed in last, so a killed write never leaves a clip that looks whole
    (at worst a clip without annotation, which `list_clips` reports).

    Parameters
    ----------
    frames : iterable of (H, W, 3) uint8 BGR arrays
        Must match ``annotation.frame_size``; their count must cover the segments and boxes.
    annotation : Annotation
        Its fps and frame_size set up the writer.
    finish : callable, optional
        ``finish(annotation) -> Annotation``, called once the frames are consumed, for writers
        that learn segments or boxes while drawing; its result is what gets written.
    """
    cv2 = _cv2()
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in ("", ".mkv"):
        raise ValueError(f"write_clip writes .mkv (FFV1) or a frame folder (no suffix). "
                         f"Got {path.name!r} instead.")
    path.parent.mkdir(parents=True, exist_ok=True)
    w, h = annotation.frame_size
    ann_path = _annotation_path(path)
    if suffix == ".mkv":
        fd, tmp_name = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=".mkv", dir=path.parent)
        os.close(fd)
        tmp = Path(tmp_name)
    else:
        tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", dir=path.parent))
    try:
        writer = None
        if suffix == ".mkv":
            writer = cv2.VideoWriter(str(tmp), cv2.VideoWriter_fourcc(*"FFV1"),
                                     float(annotation.fps), (w, h))
            if not writer.isOpened():
                raise ClipError(path, None, "OpenCV cannot open an FFV1 writer here.")
        n = 0
        for frame in frames:
            if frame.dtype != np.uint8 or frame.shape != (h, w, 3):
                raise ValueError(f"{path}: frame {n} must be a ({h}, {w}, 3) uint8 BGR array "
                                 f"to match frame_size {w}x{h}. Got {frame.shape} "
                                 f"{frame.dtype} instead.")
            if writer is not None:
                writer.write(frame)
            elif not cv2.imwrite(str(tmp / f"{n:06d}.png"), frame):
                raise ClipError(tmp, None, f"cannot write frame {n}.")
            n += 1
        if writer is not None:
            writer.release()
        if n == 0:
            raise ValueError(f"{path}: no frames given; a clip needs at least one.")
        if finish is not None:
            annotation = finish(annotation)
        check_against_clip(annotation, n, (w, h), ann_path)
        if suffix == ".mkv":
            make_reproducible(tmp)
        ann_path.unlink(missing_ok=True)  # never pair the new frames with an old annotation
        if path.is_dir():
            shutil.rmtree(path)
        os.replace(tmp, path)
    except BaseException:
        if tmp.is_dir():
            shutil.rmtree(tmp, ignore_errors=True)
        else:
            tmp.unlink(missing_ok=True)
        raise
    save_annotation(ann_path, annotation)
    files = sorted(path.glob("*.png")) if suffix == "" else None
    return Clip(path, annotation, n, annotation.fps, (w, h), files)


class ClipSummary:
    """What `summarize_clips` found: clips, frames, minutes, segments per gesture, sizes."""

    def __init__(self, folder: Path, clips: list[Clip]):
        from .format import GESTURES

        self.folder = folder
        self.clips = clips
        self.n_frames = sum(c.n_frames for c in clips)
        self.minutes = sum(c.duration for c in clips) / 60.0
        self.segments = {g: 0 for g in GESTURES}
        self.held_seconds = {g: 0.0 for g in GESTURES}
        for c in clips:
            for s in c.annotation.segments:
                self.segments[s.gesture] += 1
                self.held_seconds[s.gesture] += len(s) / c.fps
        self.frame_sizes: dict[tuple[int, int], int] = {}
        for c in clips:
            self.frame_sizes[c.frame_size] = self.frame_sizes.get(c.frame_size, 0) + 1
        self.fps = sorted({c.fps for c in clips})
        self.without_segments = sum(1 for c in clips if not c.annotation.segments)
        self.with_boxes = sum(1 for c in clips if c.annotation.boxes)

    def text(self) -> str:
        sizes = ", ".join(f"{w}x{h} ({n})" for (w, h), n in sorted(self.frame_sizes.items()))
        lines = [
            f"{self.folder}: {len(self.clips)} clips, {self.n_frames} frames, "
            f"{self.minutes:.2f} min; all valid",
            f"  frame sizes: {sizes}; fps: {', '.join(f'{f:g}' for f in self.fps)}",
            f"  clips without segments: {self.without_segments}; clips with boxes: "
            f"{self.with_boxes}",
            "  segments per gesture:",
        ]
        for g, n in self.segments.items():
            lines.append(f"    {g:<11} {n:4d}  ({self.held_seconds[g]:.1f} s held)")
        missing = [g for g, n in self.segments.items() if n == 0]
        if missing:
            lines.append(f"  note: no segment of {', '.join(missing)}")
        return "\n".join(lines)


def summarize_clips(folder: str | os.PathLike, decode: bool = True,
                    progress: bool = False) -> ClipSummary:
    """Validate every clip of ``folder`` (decoding every frame when ``decode``) and summarise.

    Without ``decode`` only each clip's header and first frame are read (fast); with it, a
    truncated or corrupt video is caught too. ``progress`` shows a tqdm bar over the frames.

    Raises
    ------
    ClipError
        With ``.problems`` listing every problem found, each naming its file.
    """
    folder = Path(folder)
    clips = list_clips(folder)
    problems = []
    if decode:
        from tqdm import tqdm

        bar = tqdm(total=sum(c.n_frames for c in clips), desc="check-clips", unit="frame",
                   disable=not progress)
        for clip in clips:
            try:
                for _ in clip.frames():
                    bar.update(1)
            except ClipError as exc:
                problems.append(str(exc))
        bar.close()
    if problems:
        raise ClipError(None, None, problems[0] if len(problems) == 1 else
                        f"{folder}: {len(problems)} problems", problems=problems)
    return ClipSummary(folder, clips)
