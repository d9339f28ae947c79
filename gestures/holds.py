"""Where a hand was held still: per-frame stillness from the ROI and tracker, and prompt tightening.

A guided recording knows when the person was *asked* to hold a gesture; people react late,
drop the hand early, and move while forming the pose. `StillnessMeter` runs the recogniser's
ROI and Kalman tracker (`MotionROI`, `HandTracker`) over the frames, against a background
taken while the person rested, and measures, per frame, how fast the tracked box moves (centre and size, in box sizes per second) and how many pixels
inside it change (fingers moving inside a still box). A frame is *still* when a hand is tracked
and both stay under their thresholds. `tighten` then turns each prompt into the run of still
frames that best overlaps it.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

from collections import deque

import cv2
import numpy as np

from handcoach.gestures.roi import MotionROI
from handcoach.gestures.tracking import HandTracker

__all__ = ["StillnessConfig", "StillnessMeter", "HeldSegment", "tighten", "still_runs"]


@dataclass(frozen=True)
class StillnessConfig:
    """When a tracked hand counts as held still, and how far a hold may stray from its prompt."""

    max_speed: float = 0.5
    """Largest box motion (centre or size change, in box sizes per second) of a held hand."""
    max_changed: float = 0.04
    """Largest fraction of the box's pixels that may change between frames (moving fingers)."""
    pixel_threshold: int = 18
    """Colour change between frames above which a hand pixel counts as changed."""
    foreground_threshold: float = 30.0
    """Colour difference from the resting background above which a pixel is hand (or arm)."""
    reference_s: float = 0.5
    """The resting background is the median of this many seconds before each prompt."""
    smooth_s: float = 0.1
    """Half-width of the running median applied to both measures (one noisy frame is no motion)."""
    min_hold_s: float = 0.3
    """Shortest still run that counts as a hold."""
    early_s: float = 0.5
    """A hold may start this long before its prompt (the person anticipated)."""
    late_s: float = 1.0
    """A hold may last this long after the prompt to rest (the person reacted late)."""

    def __post_init__(self):
        for name, value in asdict(self).items():
            if isinstance(value, bool) or not isinstance(value, (int, float)) or value < 0:
                raise ValueError(f"The '{name}' field of StillnessConfig must be a number >= 0. "
                                 f"Got {value!r} instead.")


class StillnessMeter:
    """Per-frame hand box and stillness of a prompted recording, measured as frames arrive.

    Each prompt opens a *window* at its "get ready" time: the person was resting, hand out of
    view, just before, so the median of the last ``reference_s`` seconds of frames is that
    prompt's background. A `MotionROI` that never learns (its background is that reference) and
    a `HandTracker` follow the hand through the window, which closes ``late_s`` after the
    prompt's end (or at the next prompt). Frames are brightness-matched to the reference first,
    so a camera's exposure steps or a lamp do not read as motion. Outside windows there is no box.

    Parameters
    ----------
    prompts : sequence of objects with ``ready``, ``start``, ``end`` (seconds), in time order
    config : StillnessConfig, optional
    working_width : int, default=160
        Width at which the frames are analysed (boxes are reported in frame pixels).

    Attributes
    ----------
    times : list of float
    boxes : list of (x, y, w, h) or None
        The tracked box on each frame (frame pixels).
    speeds : list of float
        Box motion in box sizes per second (inf where no hand is tracked or on a new track).
    changed : list of float
        Fraction of the hand's pixels that changed since the previous frame (1 without a box).
    """

    def __init__(self, prompts, config: StillnessConfig | None = None, working_width: int = 160):
        self.prompts = list(prompts)
        self.config = config if config is not None else StillnessConfig()
        self.working_width = int(working_width)
        self.times: list[float] = []
        self.boxes: list[tuple | None] = []
        self.speeds: list[float] = []
        self.changed: list[float] = []
        self._recent: deque = deque()
        self._k = -1          # index of the open window's prompt
        self._closes = -np.inf
        self._roi = self._tracker = None
        self._prev = None
        self._scale = None

    def __len__(self) -> int:
        return len(self.times)

    def _small(self, frame):
        if self._scale is None:
            h, w = frame.shape[:2]
            ww = min(self.working_width, w)
            self._scale = ww / w
            self._work = (ww, max(8, int(round(h * self._scale))))
        small = frame if self._scale == 1 else cv2.resize(frame, self._work,
                                                          interpolation=cv2.INTER_AREA)
        if small.ndim == 2:
            small = cv2.cvtColor(small, cv2.COLOR_GRAY2BGR)
        return cv2.GaussianBlur(small, (3, 3), 0)

    def _open(self, k, t):
        c = self.config
        p = self.prompts[k]
        ref = [f for (ft, f) in self._recent if p.ready - c.reference_s <= ft < p.ready]
        if not ref:
            ref = [self._recent[-1][1]] if self._recent else []
        self._ref = np.median(np.stack(ref), axis=0).astype(np.uint8) if ref else None
        self._ref_level = float(np.median(cv2.cvtColor(self._ref, cv2.COLOR_BGR2GRAY))) \
            if self._ref is not None else None
        self._roi = MotionROI(alpha=0.0, alpha_foreground=0.0, threshold=c.foreground_threshold,
                              reset_fraction=1.0)
        if self._ref is not None:
            self._roi(self._ref)
        self._tracker = HandTracker()
        nxt = self.prompts[k + 1].ready if k + 1 < len(self.prompts) else np.inf
        self._closes = min(p.end + c.late_s, nxt)
        self._k = k
        self._prev = None

    def update(self, frame: np.ndarray, t: float):
        """Measure one frame at time ``t``; returns its tracked box (frame pixels) or None."""
        c = self.config
        small = self._small(frame)
        self._recent.append((t, small))
        while self._recent and self._recent[0][0] < t - c.reference_s - 1.0:
            self._recent.popleft()
        k = self._k + 1
        if k < len(self.prompts) and t >= self.prompts[k].ready:
            self._open(k, t)
        box, speed, changed = None, np.inf, 1.0
        if self._roi is not None and t < self._closes:
            level = float(np.median(cv2.cvtColor(small, cv2.COLOR_BGR2GRAY)))
            if self._ref_level is not None and level > 0:
                small = cv2.convertScaleAbs(small, alpha=self._ref_level / level)
            found = self._roi(small)
            tracked = self._tracker.update(found.box, t)
            if tracked is not None and found.box is not None and self._prev is not None:
                pbox, pframe, pt = self._prev
                if pbox is not None:
                    size = max(tracked[2], tracked[3], pbox[2], pbox[3], 1.0)
                    cx, cy = tracked[0] + tracked[2] / 2, tracked[1] + tracked[3] / 2
                    px, py = pbox[0] + pbox[2] / 2, pbox[1] + pbox[3] / 2
                    speed = max(abs(cx - px), abs(cy - py), abs(tracked[2] - pbox[2]),
                                abs(tracked[3] - pbox[3])) / size / max(t - pt, 1e-6)
                    changed = _changed_fraction(small, pframe, found.mask, c.pixel_threshold)
            self._prev = (tracked, small, t)
            if tracked is not None:
                s = 1.0 / self._scale
                box = tuple(float(v * s) for v in tracked)
        elif self._roi is not None:
            self._roi = self._tracker = None
        self.times.append(float(t))
        self.boxes.append(box)
        self.speeds.append(float(speed))
        self.changed.append(float(changed))
        return box

    def still(self) -> np.ndarray:
        """Boolean per frame: a hand is tracked and held still (after the running median)."""
        n = len(self.times)
        if n == 0:
            return np.zeros(0, bool)
        c = self.config
        fps = _rate(self.times)
        half = int(round(c.smooth_s * fps))
        speed = _running_median(np.asarray(self.speeds), half)
        changed = _running_median(np.asarray(self.changed), half)
        tracked = np.array([b is not None for b in self.boxes])
        return tracked & (speed <= c.max_speed) & (changed <= c.max_changed)


def _changed_fraction(frame, prev, mask, threshold):
    """Fraction of the ``mask`` pixels whose colour changed by more than ``threshold``."""
    area = cv2.countNonZero(mask)
    if prev is None or prev.shape != frame.shape or area == 0:
        return 1.0
    diff = cv2.absdiff(frame, prev).max(axis=2)
    return float(np.count_nonzero((diff > threshold) & (mask > 0))) / area


def _rate(times):
    if len(times) < 2 or times[-1] <= times[0]:
        return 30.0
    return (len(times) - 1) / (times[-1] - times[0])


def _running_median(x, half):
    if half <= 0 or len(x) < 3:
        return x
    padded = np.pad(x, half, mode="edge")
    windows = np.lib.stride_tricks.sliding_window_view(padded, 2 * half + 1)
    return np.median(windows, axis=1)


def still_runs(still: np.ndarray, lo: int = 0, hi: int | None = None) -> list[tuple[int, int]]:
    """The runs ``(start, end)`` (end exclusive) of True in ``still[lo:hi]``, in frame indices.

    Examples
    --------
    >>> still_runs(np.array([0, 1, 1, 0, 1], bool))
    [(1, 3), (4, 5)]
    """
    hi = len(still) if hi is None else min(hi, len(still))
    runs, start = [], None
    for i in range(max(lo, 0), hi):
        if still[i] and start is None:
            start = i
        elif not still[i] and start is not None:
            runs.append((start, i))
            start = None
    if start is not None:
        runs.append((start, hi))
    return runs


@dataclass(frozen=True)
class HeldSegment:
    """One prompt's segment: frames ``start .. end - 1``, and whether the hand was seen held.

    ``source`` is ``"held"`` (a still run of the tracked hand) or ``"prompt"`` (no still run
    was found: the prompt's own interval, so the person's intent is kept and flagged).
    """

    start: int
    end: int
    gesture: str
    source: str


def tighten(prompts, times, still, config: StillnessConfig | None = None) -> list[HeldSegment]:
    """Turn prompted holds into the frames where the hand was actually held still.

    Parameters
    ----------
    prompts : sequence of objects with ``gesture``, ``start``, ``end`` (seconds), in time order
        The holds the person was asked for.
    times : (n,) array of float
        Each recorded frame's time, on the prompts' clock, increasing.
    still : (n,) bool array
        `StillnessMeter.still` of those frames.

    Returns
    -------
    list of HeldSegment
        One per prompt that was recorded, never overlapping: the still run inside the prompt's
        search window (``early_s`` before the hold prompt to ``late_s`` after its end, but not
        into a neighbour's prompt) that overlaps the prompt most; without one, the prompt's own
        interval if it was recorded to its end. Prompts the recording stopped before are left
        out.
    """
    c = config if config is not None else StillnessConfig()
    times = np.asarray(times, float)
    still = np.asarray(still, bool)
    n = len(times)
    if n == 0:
        return []
    fps = _rate(times)
    min_len = max(1, int(round(c.min_hold_s * fps)))

    def frame(t):  # first frame at or after t
        return int(np.searchsorted(times, t - 0.5 / fps))

    out: list[HeldSegment] = []
    floor = 0
    for k, p in enumerate(prompts):
        if p.start >= times[-1]:
            break
        nxt = prompts[k + 1].start if k + 1 < len(prompts) else np.inf
        lo = max(frame(p.start - c.early_s), floor)
        hi = min(frame(min(p.end + c.late_s, nxt)), n)
        ps, pe = frame(p.start), frame(p.end)
        best, best_key = None, None
        for s, e in still_runs(still, lo, hi):
            if e - s < min_len:
                continue
            key = (min(e, pe) - max(s, ps), e - s)
            if key[0] > 0 and (best_key is None or key > best_key):
                best, best_key = (s, e), key
        if best is not None:
            seg = HeldSegment(best[0], best[1], p.gesture, "held")
        elif p.end <= times[-1] + 0.5 / fps and pe > max(ps, floor):
            seg = HeldSegment(max(ps, floor), pe, p.gesture, "prompt")
        else:
            continue
        out.append(seg)
        floor = seg.end
    return out
