"""Where a hand was held still: per-frame motion of a prompted recording, and prompt tightening.

A guided recording knows when the person was *asked* to hold a gesture; people react late,
drop the hand early, and move while forming the pose. `StillnessMeter` measures, per frame,
how much of the picture changed over the last ``lag_s`` seconds (brightness-matched, so a
camera's exposure steps do not count), and follows the raised hand and arm with the
recogniser's ROI and Kalman tracker (`MotionROI` against the background seen while the person
rested, `HandTracker`) for the hand boxes. In each prompt's window the hand coming in and going
out are two bursts of motion; `tighten` takes the calm stretch between them that best overlaps
the prompt, with thresholds scaled to that window's own bursts and noise, so they adapt to the
camera, the room and how large the hand is in the picture.
"""
from __future__ import annotations

from collections import deque
from dataclasses import asdict, dataclass

import cv2
import numpy as np

from handcoach.gestures.roi import MotionROI
from handcoach.gestures.tracking import HandTracker

__all__ = ["StillnessConfig", "StillnessMeter", "HeldSegment", "tighten", "still_runs"]


@dataclass(frozen=True)
class StillnessConfig:
    """How holds are found in a prompted recording, and how far they may stray from a prompt."""

    working_width: int = 160
    """Width at which frames are analysed (smaller frames at their own size; boxes are
    reported in frame pixels)."""
    pixel_threshold: float = 15.0
    """Grey-level change between frames above which a pixel counts as moving."""
    foreground_threshold: float = 30.0
    """Colour difference from the resting background above which a pixel is hand (or arm)."""
    still_fraction: float = 0.4
    """A hold's first and last frames have motion below ``low + still_fraction * (peak - low)``
    (``low``: the prompt window's 20th percentile; ``peak``: the smaller of its two bursts,
    the hand coming in and going out), so thresholds adapt to the camera's noise and to how
    large the hand is in the picture."""
    break_fraction: float = 0.8
    """Motion above ``low + break_fraction * (peak - low)`` (a burst) ends a hold; less inside
    a hold (a drift, a tremor, a flicker) does not split it."""
    min_motion: float = 0.01
    """A window whose motion peak is below this fraction of the frame saw no hand come in."""
    lag_s: float = 0.2
    """Motion compares each frame with the one this long before: a hand travelling in changes
    much over that time, a tremor or a small drift does not add up."""
    reference_s: float = 0.5
    """The resting background is the median of this many seconds before each prompt."""
    min_hold_s: float = 0.3
    """Shortest still run that counts as a hold."""
    min_cover: float = 0.5
    """Shortest still run, as a fraction of the prompted hold (a fragment of a hold split by a
    glitch is no better than the prompt itself)."""
    early_s: float = 0.5
    """A hold may start this long before its prompt (the person anticipated)."""
    late_s: float = 1.0
    """A hold may last this long after the prompt to rest (the person reacted late)."""

    def __post_init__(self):
        for name, value in asdict(self).items():
            if isinstance(value, bool) or not isinstance(value, (int, float)) or value < 0:
                raise ValueError(f"The '{name}' field of StillnessConfig must be a number >= 0. "
                                 f"Got {value!r} instead.")
        if not isinstance(self.working_width, int) or self.working_width < 16:
            raise ValueError(f"The 'working_width' field of StillnessConfig must be an int >= 16. "
                             f"Got {self.working_width!r} instead.")


class StillnessMeter:
    """Per-frame motion, hand area and hand box of a prompted recording, as frames arrive.

    ``motion[i]`` is the fraction of the frame's pixels that changed from frame ``i - 1`` to
    ``i`` (frames brightness-matched and slightly blurred, so sensor noise and exposure steps do
    not count). Each prompt opens a *window* at its "get ready" time: the person was resting,
    hand out of view, just before, so the median of the last ``reference_s`` seconds of frames
    is that prompt's background; a `MotionROI` that never learns (its background is that
    reference) and a `HandTracker` follow the raised hand and arm through the window, which
    closes ``late_s`` after the prompt's end or at the next prompt.

    Parameters
    ----------
    prompts : sequence of objects with ``ready``, ``start``, ``end`` (seconds), in time order
    config : StillnessConfig, optional

    Attributes
    ----------
    times, motion, area : list of float
        Frame time; moving fraction; largest foreground blob as a fraction of the frame (0
        outside windows).
    boxes : list of (x, y, w, h) or None
        The tracked hand-and-arm box on each frame (frame pixels), None outside windows.
    windows : list of (prompt index, first frame, end frame)
    """

    def __init__(self, prompts, fps: float, config: StillnessConfig | None = None):
        self.prompts = list(prompts)
        self.fps = float(fps)
        self.config = config if config is not None else StillnessConfig()
        self.working_width = int(self.config.working_width)
        self.times: list[float] = []
        self.motion: list[float] = []
        self.area: list[float] = []
        self.boxes: list[tuple | None] = []
        self.windows: list[tuple[int, int, int]] = []
        self._recent: deque = deque()
        self._k = -1
        self._closes = -np.inf
        self._roi = self._tracker = None
        self._greys: deque = deque()
        self.lag = 1
        self._scale = None

    def __len__(self) -> int:
        return len(self.times)

    def _small(self, frame):
        if self._scale is None:
            h, w = frame.shape[:2]
            ww = min(self.working_width, w)
            self._scale = ww / w
            self._work = (ww, max(8, int(round(h * self._scale))))
            self.lag = max(1, int(round(self.config.lag_s * self.fps)))
        small = frame if self._scale == 1 else cv2.resize(frame, self._work,
                                                          interpolation=cv2.INTER_AREA)
        if small.ndim == 2:
            small = cv2.cvtColor(small, cv2.COLOR_GRAY2BGR)
        small = cv2.GaussianBlur(small[:, :, :3], (3, 3), 0)
        level = float(np.median(cv2.cvtColor(small, cv2.COLOR_BGR2GRAY)))
        if level > 0:  # brightness-matched: an exposure step is not motion
            small = cv2.convertScaleAbs(small, alpha=128.0 / level)
        return small

    def _open(self, k):
        c = self.config
        p = self.prompts[k]
        ref = [f for (ft, f) in self._recent if p.ready - c.reference_s <= ft < p.ready]
        if not ref and self._recent:
            ref = [self._recent[-1][1]]
        self._roi = MotionROI(alpha=0.0, alpha_foreground=0.0, threshold=c.foreground_threshold,
                              reset_fraction=1.0)
        if ref:
            self._roi(np.median(np.stack(ref), axis=0).astype(np.uint8))
        self._tracker = HandTracker()
        nxt = self.prompts[k + 1].ready if k + 1 < len(self.prompts) else np.inf
        self._closes = min(p.end + c.late_s, nxt)
        self._k = k
        self.windows.append((k, len(self.times), len(self.times)))

    def update(self, frame: np.ndarray, t: float):
        """Measure one frame at time ``t``; returns the tracked box (frame pixels) or None."""
        c = self.config
        small = self._small(frame)
        grey = cv2.cvtColor(small, cv2.COLOR_BGR2GRAY)
        motion = 0.0
        self._greys.append(grey)
        if len(self._greys) > self.lag + 1:
            self._greys.popleft()
        ref = self._greys[0]
        if len(self._greys) > 1 and ref.shape == grey.shape:
            motion = float(np.count_nonzero(cv2.absdiff(grey, ref) > c.pixel_threshold))
            motion /= grey.size
        self._recent.append((t, small))
        while self._recent and self._recent[0][0] < t - c.reference_s - 0.5:
            self._recent.popleft()
        if self._k + 1 < len(self.prompts) and t >= self.prompts[self._k + 1].ready:
            self._open(self._k + 1)
        box, area = None, 0.0
        if self._roi is not None and t < self._closes:
            found = self._roi(small)
            area = found.area / grey.size
            tracked = self._tracker.update(found.box, t)
            if tracked is not None:
                s = 1.0 / self._scale
                box = tuple(float(v * s) for v in tracked)
            k, first, _ = self.windows[-1]
            self.windows[-1] = (k, first, len(self.times) + 1)
        else:
            self._roi = self._tracker = None
        self.times.append(float(t))
        self.motion.append(motion)
        self.area.append(float(area))
        self.boxes.append(box)
        return box


def _rate(times):
    if len(times) < 2 or times[-1] <= times[0]:
        return 30.0
    return (len(times) - 1) / (times[-1] - times[0])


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


def tighten(prompts, meter: StillnessMeter) -> list[HeldSegment]:
    """Turn prompted holds into the frames where the hand was actually held still.

    Parameters
    ----------
    prompts : sequence of objects with ``gesture``, ``start``, ``end`` (seconds), in time order
        The holds the person was asked for (the meter's prompts).
    meter : StillnessMeter
        Fed with every recorded frame.

    Returns
    -------
    list of HeldSegment
        One per prompt that was recorded, never overlapping. In each prompt's window, calm
        stretches (no burst of motion) that come after the hand came in (a burst) are trimmed
        to where motion falls under the still threshold; motion ``m[a..b-1]`` compares each
        frame with the one ``lag`` frames before, so frames ``a - lag .. b - 1`` look alike and
        are the candidate. Of those at least ``min_hold_s`` long, within ``early_s`` before the
        prompt to ``late_s`` after it, the one overlapping the prompt most is the hold. Without
        one, the prompt's own interval (if it was recorded to its end), flagged
        ``source="prompt"``; prompts the recording stopped before are left out.
    """
    c = meter.config
    times = np.asarray(meter.times, float)
    motion = np.asarray(meter.motion, float)
    n = len(times)
    if n == 0:
        return []
    fps = _rate(times)
    windows = {k: (first, end) for k, first, end in meter.windows}

    def frame(t):  # first frame at or after t
        return int(np.searchsorted(times, t - 0.5 / fps))

    out: list[HeldSegment] = []
    floor = 0
    for k, p in enumerate(prompts):
        if p.start >= times[-1] or k not in windows:
            break
        first, wend = windows[k]
        ps, pe = frame(p.start), frame(p.end)
        min_len = max(1, int(round(c.min_hold_s * fps)), int(round(c.min_cover * (pe - ps))))
        lo = max(frame(p.start - c.early_s), first + 1, floor + 1)
        hi = min(wend, n)
        best, best_key = None, None
        seg_motion = motion[first + 1:wend]
        # The scale is the smaller of the two bursts, coming in and going out, so that a
        # lamp switched during one of them does not raise the thresholds above the other.
        mid = min(max(frame((p.start + p.end) / 2), first + 2), wend - 1)
        bursts = [float(m.max()) for m in (motion[first + 1:mid], motion[mid:wend]) if len(m)]
        bursts = [b for b in bursts if b >= c.min_motion]
        peak = min(bursts) if bursts else 0.0
        if peak >= c.min_motion and hi > lo:
            low = float(np.percentile(seg_motion, 20))
            thr = low + c.still_fraction * (peak - low)
            high = low + c.break_fraction * (peak - low)
            lag = meter.lag
            # Calm stretches (no motion above `high`: entering and leaving are the window's
            # bursts), trimmed at both ends to where motion falls under `thr` (the burst's
            # tail); a drift or tremor inside a hold does not split it.
            for a, b in still_runs(motion <= high, lo, hi):
                quiet = np.flatnonzero(motion[a:b] <= thr)
                if not len(quiet):
                    continue
                entered = np.any(motion[first + 1:a] > high)  # the hand came in first
                a, b = a + int(quiet[0]), a + int(quiet[-1]) + 1
                s, e = max(a - lag, 0), b  # changes a..b-1 still: frames a-lag .. b-1 alike
                if e - s < min_len or not entered:
                    continue
                key = (min(e, pe) - max(s, ps), e - s)
                if key[0] > 0 and (best_key is None or key > best_key):
                    best, best_key = (s, e), key
        if best is not None:
            seg = HeldSegment(max(best[0], floor), best[1], p.gesture, "held")
        elif p.end <= times[-1] + 0.5 / fps and pe > max(ps, floor):
            seg = HeldSegment(max(ps, floor), pe, p.gesture, "prompt")
        else:
            continue
        out.append(seg)
        floor = seg.end
    return out
