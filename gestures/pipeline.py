"""The recogniser: frames in, gesture events out (the paper's Fig. 2(a)).

`HandFinder` composes the ROI branches and the tracker and cuts the normalised hand window;
`GestureRecognizer` adds the LBP descriptor, the five SVMs and the hold decoder. Neither owns
anything but the composition: every stage is its own class (`roi`, `tracking`, `descriptor`,
`classifier`, `decoder`).

Frames may be any size and rate, colour (BGR, BGRA) or grey: the ROI branches run at a working
resolution (``RecognizerConfig.working_width``) and boxes are mapped back to the frame's pixels;
the hand window is cut from the full-resolution frame. All frames of one stream must have the
same size (`reset` starts a new stream).
"""
from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field, fields

import cv2
import numpy as np

from handcoach.gestures.decoder import GestureEvent, HoldDecoder
from handcoach.gestures.roi import ColourEdgeROI, MotionROI
from handcoach.gestures.tracking import HandTracker

__all__ = ["RecognizerConfig", "HandFinder", "HandObservation", "GestureRecognizer", "FrameResult",
           "iter_capture"]


@dataclass(frozen=True)
class RecognizerConfig:
    """Everything but the learned weights that fixes what the recogniser does."""

    working_width: int = 160
    """Width (pixels) at which the ROI branches run; smaller frames run at their own size."""
    window_side: int = 48
    """Side of the square hand window the LBP histograms are computed on."""
    box_margin: float = 0.15
    """The square window's side is ``(1 + box_margin) * max(w, h)`` of the hand box."""
    mask_background: bool = True
    """Blank the subtracted background inside the window (the descriptor ignores it)."""
    freeze_margin: float = 0.5
    """The background stops learning inside the tracked box grown by this fraction."""
    reuse_tolerance: float = 0.5
    """A window whose mean absolute difference from the last classified one is at most this
    (grey levels) keeps the last label: a still hand is not classified again."""
    motion: dict = field(default_factory=dict)
    """Keyword parameters of `MotionROI`."""
    edges: dict = field(default_factory=dict)
    """Keyword parameters of `ColourEdgeROI`."""
    tracker: dict = field(default_factory=dict)
    """Keyword parameters of `HandTracker`."""
    decoder: dict = field(default_factory=lambda: {"k": 3, "release": 3})
    """Keyword parameters of `HoldDecoder`."""

    def __post_init__(self):
        if isinstance(self.working_width, bool) or not isinstance(self.working_width, int) or self.working_width < 16:
            raise ValueError(
                f"The 'working_width' field of RecognizerConfig must be an int >= 16. Got {self.working_width!r} instead."
            )
        if isinstance(self.window_side, bool) or not isinstance(self.window_side, int) or self.window_side < 8:
            raise ValueError(
                f"The 'window_side' field of RecognizerConfig must be an int >= 8. Got {self.window_side!r} instead."
            )
        for name in ("box_margin", "freeze_margin", "reuse_tolerance"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 <= v <= 3:
                raise ValueError(
                    f"The '{name}' field of RecognizerConfig must be a number in [0, 3]. Got {v!r} instead."
                )
        for name in ("motion", "edges", "tracker", "decoder"):
            if not isinstance(getattr(self, name), dict):
                raise ValueError(f"The '{name}' field of RecognizerConfig must be a dict of parameters.")

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict, where: str = "RecognizerConfig") -> "RecognizerConfig":
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"{where}: unknown recogniser setting(s) {unknown}; expected some of {sorted(known)}.")
        return cls(**d)


@dataclass
class HandObservation:
    """What `HandFinder` saw on one frame (boxes in frame pixels, ``(x, y, w, h)``)."""

    roi_box: tuple | None
    """The motion branch's largest blob."""
    box: tuple | None
    """The Kalman-filtered hand box (None without a track)."""
    window: np.ndarray | None
    """The normalised hand window ``(side, side)`` uint8 (0 = background), None without a track."""


def _as_bgr_or_grey(frame, where):
    if not isinstance(frame, np.ndarray):
        raise TypeError(f"{where}: a frame must be a numpy array. Got {type(frame).__name__} instead.")
    if frame.dtype != np.uint8:
        raise ValueError(f"{where}: frames must be uint8. Got dtype {frame.dtype} instead.")
    if frame.ndim == 3 and frame.shape[2] == 1:
        frame = frame[:, :, 0]
    elif frame.ndim == 3 and frame.shape[2] == 4:
        frame = cv2.cvtColor(frame, cv2.COLOR_BGRA2BGR)
    if not (frame.ndim == 2 or (frame.ndim == 3 and frame.shape[2] == 3)):
        raise ValueError(
            f"{where}: a frame must be (H, W) grey or (H, W, 3) BGR uint8. Got shape {frame.shape} instead."
        )
    if frame.shape[0] < 8 or frame.shape[1] < 8:
        raise ValueError(f"{where}: a frame must be at least 8x8 pixels. Got shape {frame.shape} instead.")
    return frame


class HandFinder:
    """ROI (motion + colour edges) -> Kalman-tracked box -> normalised hand window.

    Parameters
    ----------
    config : RecognizerConfig, optional
    """

    def __init__(self, config: RecognizerConfig | None = None):
        self.config = config if config is not None else RecognizerConfig()
        c = self.config
        self.motion = MotionROI(**c.motion)
        self.edges = ColourEdgeROI(**c.edges)
        self.tracker = HandTracker(**c.tracker)
        self.reset()

    def reset(self) -> None:
        """Start a new stream (any frame size)."""
        self.motion.reset()
        self.edges.reset()
        self.tracker.reset()
        self._size = None
        self._frame = None
        self._small = None
        self._hand_mask = None
        self._moving = None

    def _setup(self, frame):
        h, w = frame.shape[:2]
        self._size = (w, h)
        ww = min(self.config.working_width, w)
        self._scale = ww / w
        self._work = (ww, max(8, int(round(h * self._scale))))

    def __call__(self, frame: np.ndarray, t: float) -> HandObservation:
        """Process one frame at time ``t`` (seconds)."""
        frame = _as_bgr_or_grey(frame, "HandFinder")
        if self._size is None:
            self._setup(frame)
        elif (frame.shape[1], frame.shape[0]) != self._size:
            raise ValueError(
                f"HandFinder: frame of size {frame.shape[1]}x{frame.shape[0]} in a stream of "
                f"{self._size[0]}x{self._size[1]} frames (call reset() to start a new stream)."
            )
        self._frame = frame
        small = frame if self._scale == 1 else cv2.resize(frame, self._work, interpolation=cv2.INTER_AREA)
        self._small = small
        freeze = self._grown(self.tracker.box, self.config.freeze_margin)
        m = self.motion(small, freeze)
        e = self.edges(small, freeze)
        box = self.tracker.update(m.box, t)
        self._moving = cv2.bitwise_or(self.motion.foreground, e.mask)
        if box is None:
            self._hand_mask = None
            return HandObservation(self._to_frame(m.box), None, None)
        # The paper: the moving-edge blob intersected with the Kalman-filtered box.
        x, y, w, h = (int(round(v)) for v in box)
        inside = np.zeros_like(self._moving)
        x0, y0 = max(x, 0), max(y, 0)
        inside[y0:y + h, x0:x + w] = self._moving[y0:y + h, x0:x + w]
        self._hand_mask = inside
        full_box = self._to_frame(box)
        return HandObservation(self._to_frame(m.box), full_box, self.window(full_box))

    def _grown(self, box, margin):
        if box is None:
            return None
        x, y, w, h = box
        return (x - margin * w / 2, y - margin * h / 2, w * (1 + margin), h * (1 + margin))

    def _to_frame(self, box):
        if box is None:
            return None
        s = 1.0 / self._scale
        return tuple(float(v * s) for v in box)

    def window(self, box, restrict: bool = True) -> np.ndarray | None:
        """The normalised window of ``box`` (frame pixels) on the last frame: square, grey,
        ``window_side`` pixels, background blanked to 0 if ``mask_background``.

        ``restrict``: keep only the moving pixels inside the tracked box (the pipeline); False
        keeps every moving pixel (training windows cut at annotated boxes)."""
        if self._frame is None or box is None:
            return None
        c = self.config
        x, y, w, h = box
        side = (1 + c.box_margin) * max(w, h)
        if side < 2:
            return None
        cx, cy = x + w / 2, y + h / 2
        x0, y0 = int(round(cx - side / 2)), int(round(cy - side / 2))
        s = int(round(side))
        crop = _crop_padded(self._frame, x0, y0, s)
        grey = crop if crop.ndim == 2 else cv2.cvtColor(crop, cv2.COLOR_BGR2GRAY)
        n = c.window_side
        win = cv2.resize(grey, (n, n), interpolation=cv2.INTER_AREA)
        if not c.mask_background:
            return win
        np.maximum(win, 1, out=win)
        mask_src = self._hand_mask if (restrict and self._hand_mask is not None) else self._moving
        k = self._scale
        m = _crop_padded(mask_src, int(round(x0 * k)), int(round(y0 * k)), max(1, int(round(s * k))))
        m = cv2.resize(m, (n, n), interpolation=cv2.INTER_LINEAR)
        win[m < 128] = 0
        return win


def _crop_padded(img, x0, y0, s):
    """``img[y0:y0+s, x0:x0+s]`` with zero padding outside the image."""
    h, w = img.shape[:2]
    if x0 >= 0 and y0 >= 0 and x0 + s <= w and y0 + s <= h:
        return img[y0:y0 + s, x0:x0 + s]
    out = np.zeros((s, s) + img.shape[2:], img.dtype)
    ax0, ay0 = max(x0, 0), max(y0, 0)
    ax1, ay1 = min(x0 + s, w), min(y0 + s, h)
    if ax1 > ax0 and ay1 > ay0:
        out[ay0 - y0:ay1 - y0, ax0 - x0:ax1 - x0] = img[ay0:ay1, ax0:ax1]
    return out


@dataclass
class FrameResult:
    """The recogniser's view of one frame (for reports and overlays)."""

    t: float
    roi_box: tuple | None
    box: tuple | None
    label: str
    score: float


class GestureRecognizer:
    """The whole pipeline on a stream of frames.

    Parameters
    ----------
    model : GestureModel
        From `train_model` or `load_model`: the configuration, the fitted `LBPTransformer`
        and the fitted `GestureSVMs`.

    Examples
    --------
    >>> rec = GestureRecognizer(load_model("model"))          # doctest: +SKIP
    >>> for i, frame in enumerate(frames):                     # doctest: +SKIP
    ...     for ev in rec.process(frame, t=i / 30):
    ...         print(ev.t, ev.gesture, ev.score)
    """

    def __init__(self, model):
        for attr in ("config", "descriptor", "classifier"):
            if not hasattr(model, attr):
                raise TypeError(
                    f"GestureRecognizer takes a GestureModel (from train_model or load_model). "
                    f"Got {type(model).__name__} instead."
                )
        self.model = model
        self.finder = HandFinder(model.config)
        self.decoder = HoldDecoder(**model.config.decoder)
        self._descriptor = model.descriptor
        self._classifier = model.classifier
        self._gestures = [str(g) for g in model.classifier.gestures_]
        self._threshold = float(model.classifier.threshold)
        self._reuse = float(model.config.reuse_tolerance)
        self.last: FrameResult | None = None
        self._last_window = None
        self._last_label = ("none", 0.0)
        self.frames = 0
        self.seconds = 0.0

    def reset(self) -> None:
        """Start a new stream (new size, new clip)."""
        self.finder.reset()
        self.decoder.reset()
        self.last = None
        self._last_window = None

    @property
    def current_hold(self):
        """``(gesture, start_t)`` of the gesture held now, or None."""
        return self.decoder.current_hold

    def classify(self, window: np.ndarray) -> tuple[str, float, np.ndarray]:
        """Label, best score and all gesture scores of one normalised window."""
        f = self._descriptor.describe(window)
        s = self._classifier.scores(f[None, :])[0]
        i = int(np.argmax(s))
        label = self._gestures[i] if s[i] >= self._threshold else self._classifier.none_label
        return label, float(s[i]), s

    def process(self, frame: np.ndarray, t: float) -> list[GestureEvent]:
        """Process one frame at time ``t`` (seconds); returns the holds that started on it."""
        start = time.perf_counter()
        obs = self.finder(frame, t)
        win = obs.window
        if win is None:
            label, score = "none", 0.0  # nothing tracked: no classification at all
            self._last_window = None
        elif (self._last_window is not None
              and cv2.norm(win, self._last_window, cv2.NORM_L1) <= self._reuse * win.size):
            label, score = self._last_label  # the hand has not changed: same answer
        else:
            label, score, _ = self.classify(win)
            self._last_window, self._last_label = win, (label, score)
        ev = self.decoder.update(t, label, score)
        self.last = FrameResult(t, obs.roi_box, obs.box, label, score)
        self.seconds += time.perf_counter() - start
        self.frames += 1
        return [] if ev is None else [ev]


def iter_capture(capture, clock=None):
    """``(t, frame)`` from a `cv2.VideoCapture` (a camera or a file) until it ends.

    Parameters
    ----------
    capture : cv2.VideoCapture
        Already opened (raises ``ValueError`` if not).
    clock : callable or None
        Returns the time of a frame in seconds. None: the capture's own timestamp
        (``CAP_PROP_POS_MSEC``) when it advances, else the wall clock since the first frame.
    """
    if not capture.isOpened():
        raise ValueError("iter_capture: the VideoCapture is not open (missing file or camera?).")
    t0 = time.monotonic()
    last = -1.0
    while True:
        ok, frame = capture.read()
        if not ok:
            return
        if clock is not None:
            t = float(clock())
        else:
            ms = capture.get(cv2.CAP_PROP_POS_MSEC)
            t = ms / 1000.0 if ms and ms / 1000.0 > last else time.monotonic() - t0
        last = t
        yield t, frame
