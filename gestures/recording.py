"""Guided recording of a person's own gestures (``handcoach record-clips``).

A recording follows a prompt schedule: a countdown, then for every repeat and gesture "get
ready: show positive" (the hand comes up and forms the pose), "HOLD positive" (the hand is
held still), "rest" (the hand goes down). The camera (a device or a video file standing in for
one) is recorded losslessly while the person is prompted in a window or in the terminal; the
clip's annotation comes from the schedule, tightened by `handcoach.gestures.holds.tighten` to
the frames where the tracked hand was actually held still.

Frames go to a hidden temporary FFV1 file as they arrive, so a camera that stops, a closed
window or Ctrl-C keep everything recorded so far; the clip is then written with
`handcoach.datasets.write_clip` (atomic, validated, reproducible) and the temporary file removed.
"""
from __future__ import annotations

import datetime as _dt
import os
import socket
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import cv2
import numpy as np

from handcoach.datasets import GESTURES, Annotation, ClipError, Segment, write_clip
from handcoach.gestures.holds import HeldSegment, StillnessConfig, StillnessMeter, tighten

__all__ = ["ScheduleConfig", "Prompt", "Phase", "prompt_schedule", "phase_at", "Camera",
           "open_camera", "RecordingResult", "CameraEnded", "record_clip", "next_clip_path", "parse_gestures"]


@dataclass(frozen=True)
class ScheduleConfig:
    """What the person is asked to do, and when (seconds)."""

    gestures: tuple = GESTURES
    """Gestures to prompt, in order (each repeat shows all of them)."""
    repeats: int = 3
    """How many times each gesture is prompted in one clip."""
    lead_s: float = 3.0
    """Countdown before the first prompt (get in front of the camera)."""
    ready_s: float = 1.5
    """"Get ready: show X" before each hold (raise the hand, form the pose)."""
    hold_s: float = 2.0
    """How long each gesture is to be held still."""
    rest_s: float = 1.5
    """"Rest" after each hold (lower the hand)."""
    shuffle: bool = False
    """Shuffle the gesture order within each repeat (so the person cannot anticipate)."""
    seed: int = 0
    """Seed of the shuffle."""

    def __post_init__(self):
        parse_gestures(",".join(self.gestures) if not isinstance(self.gestures, str)
                       else self.gestures)
        if isinstance(self.repeats, bool) or not isinstance(self.repeats, int) or self.repeats < 1:
            raise ValueError(f"The 'repeats' field of ScheduleConfig must be an int >= 1. "
                             f"Got {self.repeats!r} instead.")
        for name in ("lead_s", "ready_s", "rest_s", "hold_s"):
            v = getattr(self, name)
            low_ok = v > 0 if name == "hold_s" else v >= 0
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not low_ok:
                bound = "> 0" if name == "hold_s" else ">= 0"
                raise ValueError(f"The '{name}' field of ScheduleConfig must be a number {bound}. "
                                 f"Got {v!r} instead.")

    @property
    def duration(self) -> float:
        """Length of one clip's schedule in seconds."""
        per = self.ready_s + self.hold_s + self.rest_s
        return self.lead_s + per * self.repeats * len(self.gestures)


def parse_gestures(text: str) -> tuple[str, ...]:
    """``"positive,negative"`` -> ``("positive", "negative")``; unknown names raise ValueError."""
    import difflib

    names = tuple(g.strip() for g in str(text).split(",") if g.strip())
    if not names:
        raise ValueError(f"--gestures: no gesture given; expected some of {', '.join(GESTURES)}.")
    for g in names:
        if g not in GESTURES:
            close = difflib.get_close_matches(g.lower(), GESTURES, n=1)
            hint = f" Did you mean {close[0]!r}?" if close else ""
            raise ValueError(f"--gestures: unknown gesture {g!r}; expected some of "
                             f"{', '.join(GESTURES)}.{hint}")
    return names


@dataclass(frozen=True)
class Prompt:
    """One prompted hold: get ready at ``ready``, hold from ``start`` to ``end`` (seconds)."""

    gesture: str
    ready: float
    start: float
    end: float
    repeat: int


def prompt_schedule(config: ScheduleConfig) -> list[Prompt]:
    """The prompts of one clip, in time order.

    Examples
    --------
    >>> c = ScheduleConfig(gestures=("positive", "negative"), repeats=1, lead_s=2, ready_s=1,
    ...                    hold_s=2, rest_s=1)
    >>> [(p.gesture, p.ready, p.start, p.end) for p in prompt_schedule(c)]
    [('positive', 2.0, 3.0, 5.0), ('negative', 6.0, 7.0, 9.0)]
    """
    rng = np.random.default_rng(config.seed)
    t = float(config.lead_s)
    out = []
    for r in range(config.repeats):
        order = list(config.gestures)
        if config.shuffle:
            order = [order[i] for i in rng.permutation(len(order))]
        for g in order:
            start = t + config.ready_s
            end = start + config.hold_s
            out.append(Prompt(g, t, start, end, r))
            t = end + config.rest_s
    return out


@dataclass(frozen=True)
class Phase:
    """What the person is asked to do at one instant."""

    kind: str
    """"countdown", "ready", "hold", "rest" or "done"."""
    gesture: str | None
    remaining: float
    """Seconds left in this phase."""
    index: int
    """Index of the prompt this phase belongs to (-1 for the countdown)."""

    @property
    def text(self) -> str:
        secs = int(np.ceil(self.remaining - 1e-9))
        if self.kind == "countdown":
            return f"recording starts in {secs}..."
        if self.kind == "ready":
            return f"get ready: show {self.gesture.upper()} in {secs}..."
        if self.kind == "hold":
            return f"HOLD {self.gesture.upper()} still ({secs} s)"
        if self.kind == "rest":
            return "rest: lower your hand"
        return "done"


def phase_at(prompts: list[Prompt], config: ScheduleConfig, t: float) -> Phase:
    """The phase of the schedule at time ``t`` (seconds from the recording's start)."""
    if not prompts or t < prompts[0].ready:
        first = prompts[0].ready if prompts else config.lead_s
        return Phase("countdown", None, first - t, -1)
    for k, p in enumerate(prompts):
        rest_end = p.end + config.rest_s
        if t < p.start:
            return Phase("ready", p.gesture, p.start - t, k)
        if t < p.end:
            return Phase("hold", p.gesture, p.end - t, k)
        if t < rest_end:
            return Phase("rest", p.gesture, rest_end - t, k)
    return Phase("done", None, 0.0, len(prompts))


class Camera:
    """A camera device or a video file standing in for one: ``read() -> (frame, t) | None``.

    For a file, ``t`` is the frame's index over the file's frame rate (the test clock); for a
    device it is the wall clock since the first frame.
    """

    def __init__(self, capture, spec: str, is_file: bool, fps: float):
        self.capture = capture
        self.spec = spec
        self.is_file = is_file
        self.fps = float(fps)
        self._n = 0
        self._t0 = None
        self._pending = None

    def unread(self, frame, t) -> None:
        """Give a frame back: the next `read` returns it again."""
        self._pending = (frame, t)

    def read(self):
        if self._pending is not None:
            got, self._pending = self._pending, None
            return got
        ok, frame = self.capture.read()
        if not ok or frame is None:
            return None
        if self.is_file:
            t = self._n / self.fps
        else:
            now = time.monotonic()
            self._t0 = now if self._t0 is None else self._t0
            t = now - self._t0
        self._n += 1
        return frame, t

    def describe(self) -> dict:
        """What the clip's meta says about the camera."""
        try:
            backend = self.capture.getBackendName()
        except cv2.error:
            backend = "unknown"
        return {"source": self.spec, "kind": "file" if self.is_file else "device",
                "backend": backend}

    def close(self) -> None:
        self.capture.release()


def open_camera(spec: str, size: tuple[int, int] | None = None, fps: float | None = None) -> Camera:
    """Open camera number ``spec`` (``"0"``) or the video file ``spec``.

    Raises
    ------
    ValueError
        Naming the camera when it does not open (not connected, busy, no permission) or the
        file when it is missing or unreadable.
    """
    spec = str(spec)
    is_file = not spec.isdigit()
    if is_file:
        if not Path(spec).is_file():
            raise FileNotFoundError(f"--camera {spec}: no such camera number or video file.")
        cap = cv2.VideoCapture(spec)
    else:
        cap = cv2.VideoCapture(int(spec))
        if cap.isOpened():
            if size is not None:
                cap.set(cv2.CAP_PROP_FRAME_WIDTH, size[0])
                cap.set(cv2.CAP_PROP_FRAME_HEIGHT, size[1])
            if fps is not None:
                cap.set(cv2.CAP_PROP_FPS, fps)
    if not cap.isOpened():
        cap.release()
        what = (f"video file {spec} cannot be opened (not a video, or a codec this OpenCV "
                "cannot decode)" if is_file else
                f"camera {spec} does not open (not connected, used by another program, or no "
                "permission; try another number)")
        raise ValueError(f"--camera {spec}: {what}.")
    rate = float(cap.get(cv2.CAP_PROP_FPS) or 0.0)
    if not np.isfinite(rate) or rate <= 0 or rate > 1000:
        rate = float(fps or 30.0)
    return Camera(cap, spec, is_file, rate)


class CameraEnded(ClipError):
    """The camera gave no frame at all (nothing was written)."""


@dataclass
class RecordingResult:
    """What `record_clip` wrote."""

    path: Path
    annotation: Annotation
    n_frames: int
    segments: list[HeldSegment] = field(default_factory=list)
    stopped: str | None = None
    """Why the recording ended before its schedule did (None when it ran to the end)."""


def next_clip_path(out: Path, subject: str) -> Path:
    """``OUT/SUBJECT-NN.mkv`` with the first number not taken (never overwrites a clip)."""
    safe = "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in subject) or "subject"
    k = 1
    while True:
        path = out / f"{safe}-{k:02d}.mkv"
        if not path.exists() and not path.with_suffix(".json").exists():
            return path
        k += 1


def record_clip(camera: Camera, path: Path, schedule: ScheduleConfig, prompter,
                meta: dict | None = None, stillness: StillnessConfig | None = None,
                realtime: bool = False, log=print) -> RecordingResult:
    """Record one guided clip from ``camera`` to ``path`` (.mkv) with its annotation.

    Parameters
    ----------
    camera : Camera
        From `open_camera`; left open (several clips may come from one camera).
    prompter : object with ``show(frame, t, phase, box) -> bool``
        `handcoach.gestures.prompters.TerminalPrompter` or ``WindowPrompter``; False from
        ``show`` stops the recording.
    meta : dict, optional
        Merged into the annotation's meta (who, where); the camera, time and schedule are added.
    realtime : bool
        Pace a video-file camera at its frame rate (a device is always real time).

    Raises
    ------
    ClipError
        When the camera gives no frame at all (nothing is written).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    prompts = prompt_schedule(schedule)
    meter = StillnessMeter(prompts, camera.fps, stillness)
    recorded_at = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
    fd, tmp_name = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=".recording.mkv",
                                    dir=path.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    writer, size, stopped, t0 = None, None, None, None
    wall0 = time.monotonic()
    try:
        try:
            while True:
                got = camera.read()
                if got is None:
                    if meter.times and meter.times[-1] < schedule.duration - 1.5 / camera.fps:
                        stopped = (f"the camera stopped at {meter.times[-1]:.1f} s of "
                                   f"{schedule.duration:.1f} s")
                    break
                frame, t = got
                t0 = t if t0 is None else t0
                if t - t0 >= schedule.duration:
                    camera.unread(frame, t)  # the next clip's first frame
                    break
                t -= t0  # the schedule's clock starts at this clip's first frame
                if frame.ndim == 2:
                    frame = cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR)
                frame = np.ascontiguousarray(frame[:, :, :3])
                if writer is None:
                    size = (frame.shape[1], frame.shape[0])
                    writer = cv2.VideoWriter(str(tmp), cv2.VideoWriter_fourcc(*"FFV1"),
                                             camera.fps, size)
                    if not writer.isOpened():
                        raise ClipError(path, None, "OpenCV cannot open an FFV1 writer here.")
                elif (frame.shape[1], frame.shape[0]) != size:
                    stopped = (f"the camera changed its frame size to {frame.shape[1]}x"
                               f"{frame.shape[0]} at {t:.1f} s")
                    break
                writer.write(frame)
                box = meter.update(frame, t)
                if not prompter.show(frame, t, phase_at(prompts, schedule, t), box):
                    stopped = f"stopped by the user at {t:.1f} s"
                    break
                if realtime and camera.is_file:
                    wait = t - (time.monotonic() - wall0)
                    if wait > 0:
                        time.sleep(wait)
        except KeyboardInterrupt:
            stopped = "interrupted (Ctrl-C)"
        finally:
            if writer is not None:
                writer.release()
        n = len(meter)
        if n == 0:
            raise CameraEnded(path, None, f"camera {camera.spec} gave no frame; nothing recorded.")
        times = np.asarray(meter.times)
        fps = camera.fps if camera.is_file or n < 2 else (n - 1) / max(times[-1] - times[0], 1e-6)
        held = tighten(prompts, meter)
        ann = Annotation(
            version=1, fps=float(fps), frame_size=size,
            segments=tuple(Segment(s.start, s.end, s.gesture) for s in held),
            meta={**(meta or {}), **_meta(camera, size, fps, recorded_at, schedule, prompts, held,
                                          stillness, stopped)})
        write_clip(path, _read_back(tmp, n, path), ann)
    finally:
        tmp.unlink(missing_ok=True)
    if stopped:
        log(f"{path}: {stopped}; kept the {n} frames recorded ({n / fps:.1f} s) as a shorter clip.")
    return RecordingResult(path, ann, n, held, stopped)


def _read_back(tmp: Path, n: int, path: Path):
    cap = cv2.VideoCapture(str(tmp))
    try:
        for i in range(n):
            ok, frame = cap.read()
            if not ok:
                raise ClipError(path, None, f"the temporary recording {tmp.name} ends at frame "
                                f"{i} of {n}.")
            yield frame
    finally:
        cap.release()


def _meta(camera, size, fps, recorded_at, schedule, prompts, held, stillness, stopped):
    from importlib.metadata import PackageNotFoundError, version

    try:
        __version__ = version("handcoach")
    except PackageNotFoundError:  # running from a source tree that is not installed
        __version__ = "unknown"
    cam = {**camera.describe(), "size": list(size), "fps": round(float(fps), 3)}
    sched = {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(schedule).items()}
    sched["prompts"] = [{"gesture": p.gesture, "start_s": round(p.start, 3),
                         "end_s": round(p.end, 3)} for p in prompts]
    return {
        "recorded_at": recorded_at,
        "host": socket.gethostname(),
        "camera": cam,
        "recorded_by": f"handcoach record-clips {__version__}",
        "schedule": sched,
        "segments_from": [s.source for s in held],
        "stillness": asdict(stillness if stillness is not None else StillnessConfig()),
        "stopped_early": stopped,
    }
