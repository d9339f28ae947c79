"""Frames with their session times: a video file on its own clock, a live camera on the wall clock.

A teaching session driven by pixels needs, each control step, "every frame seen up to time T".
Both sources here answer `frames_until(T)` with the ``(t, frame)`` pairs not yet returned whose
time is at most ``T``, and raise `FramesEnded` once the stream cannot cover ``T`` (the video is
over, the camera is gone):

- `VideoFrames`: frame i of a video file at ``i / fps`` (or at the times of a ``.times.csv``
  written beside it by a recorded live session), never waiting: a replay runs as fast as the
  recogniser allows. ``loop=True`` goes round again, the clock running on.
- `CaptureFrames`: a live ``cv2.VideoCapture`` read by a thread; each frame is stamped with the
  session clock when it is read, and `frames_until(T)` waits until the clock has passed ``T``.
  Stamping and queueing happen under one lock, so when `frames_until(T)` returns, no frame with a
  time ``<= T`` can still arrive: a live session and its recording see exactly the same frames at
  each step.

`FrameRecorder` writes what a session saw (FFV1 ``.mkv``, lossless) and the frame times
(``<stem>.times.csv``: ``frame,t`` rows and a final ``end,T`` row, the time up to which the
recording covers the session), so that ``handcoach teach --video`` on it replays the session
exactly.
"""
from __future__ import annotations

import collections
import csv
import math
import os
import threading
import time
from pathlib import Path
from typing import Callable

import numpy as np

__all__ = ["FramesEnded", "VideoFrames", "CaptureFrames", "FrameRecorder", "times_path",
           "read_times"]


class FramesEnded(Exception):
    """The frame stream cannot cover the time asked for (video over, camera gone).

    Attributes
    ----------
    reason : str
        One line for the user ("the video ended at 300.0 s", "camera 0 stopped delivering
        frames at 12.3 s").
    t : float
        Time at which the stream ended.
    """

    def __init__(self, reason: str, t: float):
        super().__init__(reason)
        self.reason = reason
        self.t = float(t)


def times_path(video) -> Path:
    """The frame-times file that goes with a recorded video: ``<stem>.times.csv`` beside it."""
    video = Path(video)
    return video.with_name(video.stem + ".times.csv")


def read_times(path) -> tuple[np.ndarray, float | None]:
    """Frame times (and the covered end time, if recorded) from a ``.times.csv`` file.

    Raises
    ------
    ValueError
        Naming the file and line when a row is not ``frame,t`` with consecutive frames and
        non-decreasing times.
    """
    path = Path(path)
    times, end = [], None
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: cannot read the frame times ({exc}).") from None
    if not rows or rows[0] != ["frame", "t"]:
        raise ValueError(f"{path}: the first line must be 'frame,t'. Got {rows[:1]} instead.")
    for line, row in enumerate(rows[1:], start=2):
        try:
            if len(row) != 2:
                raise ValueError
            if row[0] == "end":
                end = float(row[1])
                continue
            k, t = int(row[0]), float(row[1])
        except ValueError:
            raise ValueError(f"{path}, line {line}: expected 'frame,t' or 'end,t'. Got {row} instead.") from None
        if k != len(times) or not math.isfinite(t) or (times and t < times[-1]):
            raise ValueError(
                f"{path}, line {line}: frame {k} at {t}: frames must be numbered 0, 1, ... "
                "with non-decreasing times."
            )
        times.append(t)
    return np.asarray(times, dtype=np.float64), end


class VideoFrames:
    """A video file (or frame folder) on its own clock.

    Parameters
    ----------
    path : path-like
        Anything `handcoach.datasets.open_video` reads.
    loop : bool
        Go round again at the end (lap ``L`` shifted by ``L`` video durations).
    fps : float, optional
        Frame rate; default the container's (required for a frame folder).
    times : "auto" or None
        "auto": use ``<stem>.times.csv`` beside the video when it exists (a recorded live
        session); None: always ``i / fps``.

    Raises
    ------
    handcoach.datasets.ClipError
        When the video does not exist or cannot be decoded (a ValueError naming the file).
    ValueError
        When the times file does not match the video.
    """

    def __init__(self, path, loop: bool = False, fps: float | None = None, times: str | None = "auto"):
        from handcoach.datasets import open_video

        self.clip = open_video(path, fps=fps)
        self.path = self.clip.path
        self.fps = self.clip.fps
        self.frame_size = self.clip.frame_size
        self.n_frames = self.clip.n_frames
        self.loop = bool(loop)
        tp = times_path(self.path)
        self.times_file = tp if (times == "auto" and tp.is_file()) else None
        if self.times_file is not None:
            self.times, end = read_times(tp)
            if len(self.times) != self.n_frames:
                raise ValueError(
                    f"{tp}: {len(self.times)} frame times for the {self.n_frames} frames of "
                    f"{self.path.name}; the two files do not belong together."
                )
            self.end = end if end is not None else float(self.times[-1]) + 1.0 / self.fps
        else:
            self.times = np.arange(self.n_frames, dtype=np.float64) / self.fps
            self.end = self.n_frames / self.fps
        # One lap's length: a looped video starts again one frame interval after its end.
        self.period = max(self.end, float(self.times[-1]) + 1.0 / self.fps)
        self.lap = 0
        self._it = None
        self._done = False      # every frame read (and not looping)
        self._next = None       # the (t, frame) read ahead but not yet due
        self.frames_read = 0

    @property
    def duration(self) -> float:
        """Seconds the video covers (one lap)."""
        return self.end

    def _read_one(self):
        if self._done:
            return None
        if self._it is None:
            self._it = self.clip.frames()
        try:
            i, _, frame = next(self._it)
        except StopIteration:
            self._it = None
            if not self.loop:
                self._done = True
                return None
            self.lap += 1
            self._it = self.clip.frames()
            i, _, frame = next(self._it)
        self.frames_read += 1
        return self.lap * self.period + float(self.times[i]), frame

    def covered_until(self) -> float:
        """The latest time the stream covers (inf when looping)."""
        return math.inf if self.loop else self.end

    def frames_until(self, until: float) -> list[tuple[float, np.ndarray]]:
        """The frames not yet returned with ``t <= until``, in order.

        Raises
        ------
        FramesEnded
            When ``until`` lies beyond the end of the video (its frames, if any, are not lost:
            they are returned by nothing, as no step can use them).
        """
        if until > self.covered_until():
            raise FramesEnded(f"the video ended at {self.end:.2f} s", self.end)
        out = []
        while True:
            if self._next is None:
                self._next = self._read_one()
                if self._next is None:
                    return out
            if self._next[0] > until:
                return out
            out.append(self._next)
            self._next = None

    def close(self) -> None:
        self._it = None


class CaptureFrames:
    """A live ``cv2.VideoCapture`` read on its own thread, frames stamped with the session clock.

    Parameters
    ----------
    source : int, str or cv2.VideoCapture
        Camera index, device/URL/file, or an open capture.
    clock : callable
        Session time in seconds (the live session's wall clock).
    pace_fps : float, optional
        Read no faster than this (a video file standing in for a camera); None for a camera,
        which paces itself.
    recorder : FrameRecorder, optional
        Gets every frame the session takes, with its time.
    name : str, optional
        How errors name the source ("camera 0").

    Raises
    ------
    ValueError
        When the capture does not open (no such camera, device busy, unreadable file) or
        delivers no first frame within ``open_timeout`` seconds.
    """

    def __init__(self, source, clock: Callable[[], float], pace_fps: float | None = None,
                 recorder: "FrameRecorder | None" = None, name: str | None = None,
                 open_timeout: float = 5.0, max_queue_s: float = 10.0):
        import cv2

        self.name = name or (f"camera {source}" if isinstance(source, int) else str(source))
        if isinstance(source, (int, str, os.PathLike)):
            cap = cv2.VideoCapture(source if isinstance(source, int) else str(source))
        else:
            cap = source
        if not cap.isOpened():
            cap.release()
            raise ValueError(
                f"{self.name}: cannot open it (no such camera, the device is busy, or not a "
                "readable video). List cameras with `v4l2-ctl --list-devices` on Linux."
            )
        self._cap = cap
        fps = float(cap.get(cv2.CAP_PROP_FPS) or 0.0)
        self.fps = fps if 1.0 <= fps <= 240.0 else 30.0
        self.clock = clock
        self.pace_fps = pace_fps
        self.recorder = recorder
        self._lock = threading.Lock()
        self._queue: collections.deque = collections.deque()
        self._ended: tuple[str, float] | None = None
        self._stop = threading.Event()
        self._first = threading.Event()
        self.frame_size = None
        self.dropped = 0
        self._max_queue = max(1, int(max_queue_s * self.fps))
        self._thread = threading.Thread(target=self._run, name=f"capture {self.name}", daemon=True)
        self._thread.start()
        if not self._first.wait(open_timeout):
            self.close()
            raise ValueError(f"{self.name}: opened, but no frame arrived within {open_timeout:g} s.")
        if self._ended is not None and not self._queue:
            self.close()
            raise ValueError(f"{self.name}: opened, but delivered no frame ({self._ended[0]}).")

    def _run(self):
        start = time.monotonic()
        n = 0
        try:
            while not self._stop.is_set():
                if self.pace_fps:
                    wait = start + n / self.pace_fps - time.monotonic()
                    if wait > 0:
                        time.sleep(wait)
                ok, frame = self._cap.read()
                if not ok or frame is None:
                    with self._lock:
                        self._ended = (f"{self.name} stopped delivering frames", self.clock())
                    return
                with self._lock:
                    # Stamped under the lock that frames_until drains with (see the module doc).
                    t = self.clock()
                    if self.frame_size is None:
                        self.frame_size = (frame.shape[1], frame.shape[0])
                    self._queue.append((t, frame))
                    if len(self._queue) > self._max_queue:  # the session fell far behind
                        self._queue.popleft()
                        self.dropped += 1
                n += 1
                self._first.set()
        finally:
            self._first.set()

    def frames_until(self, until: float) -> list[tuple[float, np.ndarray]]:
        """Wait until the clock passes ``until``; return the frames stamped up to then.

        Raises
        ------
        FramesEnded
            When the camera stopped before ``until`` (the frames it gave are returned first by
            earlier calls; none is lost).
        """
        while True:
            now = self.clock()
            if now >= until:
                break
            with self._lock:
                ended = self._ended
            if ended is not None and ended[1] < until:
                break
            time.sleep(min(until - now, 0.005))
        out = []
        with self._lock:
            q = self._queue
            while q and q[0][0] <= until:
                out.append(q.popleft())
            ended = self._ended
        if self.recorder is not None:
            for t, frame in out:
                self.recorder.write(t, frame)
        if ended is not None and ended[1] < until and not out:
            raise FramesEnded(f"{ended[0]} at {ended[1]:.2f} s", ended[1])
        if self.recorder is not None:
            self.recorder.covered = until
        return out

    def covered_until(self) -> float:
        return math.inf

    def close(self) -> None:
        """Stop the reader thread and release the capture (the recorder is closed by its owner)."""
        self._stop.set()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout=2.0)
        self._cap.release()


class FrameRecorder:
    """Write the frames a session saw, losslessly (FFV1 .mkv), with their times.

    Parameters
    ----------
    path : path-like
        A ``.mkv`` file; ``<stem>.times.csv`` is written beside it.
    fps : float
        Nominal frame rate written in the container (the true times are in the times file).
    times : bool
        Write the times file (False when the times are exactly ``i / fps``, as for frames
        rendered on a simulated clock).
    """

    def __init__(self, path, fps: float, times: bool = True):
        path = Path(path)
        if path.suffix.lower() != ".mkv":
            raise ValueError(f"--save-video writes FFV1 in Matroska: give a .mkv path. Got {path.name!r} instead.")
        if path.is_dir():
            raise ValueError(f"{path}: is a folder; give the .mkv file to write.")
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self.fps = float(fps)
        self.times_file = times_path(path) if times else None
        self._writer = None
        self._times_fh = None
        self.n = 0
        self.covered = None
        self.frame_size = None

    def write(self, t: float, frame: np.ndarray) -> None:
        import cv2

        if self._writer is None:
            h, w = frame.shape[:2]
            self.frame_size = (w, h)
            self._writer = cv2.VideoWriter(str(self.path), cv2.VideoWriter_fourcc(*"FFV1"), self.fps, (w, h))
            if not self._writer.isOpened():
                raise ValueError(f"{self.path}: OpenCV cannot open an FFV1 writer here.")
            if self.times_file is not None:
                self._times_fh = open(self.times_file, "w", encoding="utf-8", buffering=1 << 16)
                self._times_fh.write("frame,t\n")
        if frame.ndim == 2:
            frame = np.repeat(frame[:, :, None], 3, axis=2)
        self._writer.write(np.ascontiguousarray(frame[:, :, :3]))
        if self._times_fh is not None:
            self._times_fh.write(f"{self.n},{t!r}\n")
        self.n += 1

    def close(self) -> None:
        """Finish the file (safe to call twice; a recording cut short is still a valid video)."""
        if self._writer is not None:
            self._writer.release()
            self._writer = None
        if self._times_fh is not None:
            if self.covered is not None:
                self._times_fh.write(f"end,{self.covered!r}\n")
            self._times_fh.close()
            self._times_fh = None
