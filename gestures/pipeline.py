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

import math
import time
from collections import deque
from dataclasses import asdict, dataclass, field, fields, replace

import cv2
import numpy as np

from handcoach.gestures.decoder import GestureEvent, HoldDecoder, ScoreSmoother, TrackHolds, _check_other_k
from handcoach.gestures.roi import ColourEdgeROI, MotionROI, SkinBox, box_iou
from handcoach.gestures.tracking import HandTracker

__all__ = ["RecognizerConfig", "STEADY_DECODER", "BOX_CANDIDATES", "candidate_boxes", "HandFinder", "HandObservation",
           "GestureRecognizer", "FrameResult", "iter_capture"]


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
    """Blank the subtracted background inside the window (the descriptor ignores it). Measured
    (issue 5; 40 clips, five held-out sets, 245 segments): without it 55.5 % detected with 11.6
    false alarms per minute against 66.5 % with 8.4. Two other masks were no better: the moving
    mask closed and its holes filled (a hand at rest keeps only its outline; 63.6 % / 8.2), and
    that with the learnt skin colour's pixels added (63.8 % / 8.1)."""
    freeze_margin: float = 0.5
    """The background stops learning inside the tracked box grown by this fraction."""
    max_tracks: int = 5
    """Hand candidates tracked at once (other movers are tracked too; the SVMs pick the hand)."""
    reuse_tolerance: float = 0.5
    """A window whose mean absolute difference from the last classified one is at most this
    (grey levels) keeps the last label: a still hand is not classified again."""
    motion: dict = field(default_factory=lambda: {"gain": True})
    """Keyword parameters of `MotionROI`. By default with ``gain``: the background follows the
    room's light level (a lamp, a cloud, a webcam's exposure), so a light switched does not mark
    the room as moving. Measured (issue 5; `train-gestures` on 40 clips, five held-out sets, 601
    segments): detection 67.0 % -> 69.1 % with 7.78 -> 8.76 false alarms per minute at the
    threshold cross-validation picks, 3-5 points more at equal false alarms between 1 and 4 per
    minute; through the camera channel (Table 1's hand-gesture column) COACH reached 5,000 steps
    for 14 of the 15 subjects against 11. Models written before it have ``{}`` (no gain) and keep
    it. Not by default: ``dark_threshold`` (`MotionROI`; `train-gestures --dark-threshold`). On
    renders it detects a little more, but through the camera channel it taught COACH worse."""
    edges: dict = field(default_factory=dict)
    """Keyword parameters of `ColourEdgeROI`."""
    tracker: dict = field(default_factory=dict)
    """Keyword parameters of `HandTracker`."""
    decoder: dict = field(default_factory=lambda: {"k": 4, "release": 3})
    """Keyword parameters of `HoldDecoder` (with ``steady``, its ``threshold`` is the
    classifier's). k = 4 frames each above the "none" threshold (0.13 s at 30 fps), chosen by
    what a learner makes of it: through the camera channel, whose shortest pose is 6 frames,
    COACH learned cart-pole (subjects 0 and 1, 40 episodes) with k = 4 and in no run with k = 8,
    though k = 8 had fewer false alarms on held-out clips. ``STEADY_DECODER`` (`train-gestures
    --steady`) has fewer false alarms on held-out renders at the same detection rate and teaches
    more slowly through the camera channel (see `handcoach.gestures.decoder`)."""
    per_track_holds: bool = True
    """One hold decoder per track (`TrackHolds`); False: one decoder fed the best-scoring
    track's label on each frame (models written before this setting existed)."""
    skin: dict | None = field(default_factory=lambda: {"adaptive": {}})
    """Keyword parameters of `SkinBox`, which cuts the ROI's boxes (before tracking) and the
    tracked boxes (before the window) down to their largest skin-coloured moving region;
    None: the boxes as they are (models written before this setting existed). By default the
    skin colour is learnt per stream (``adaptive``: `SkinHistogram`, from the tracks whose
    windows read a gesture) and replaces the fixed chroma range once learnt. Measured on the
    held-out renders (issue 5; `train-gestures` on 40 clips, two test sets of other subjects and
    rooms): detection 49.5 % / 60.5 % -> 62.1 % / 62.0 %, false alarms 2.53 / 4.32 -> 2.11 /
    3.78 per minute against the fixed range alone (``{}``, models written before)."""

    skin_regions: int = 2
    """Once the hand's colour is learnt (``skin["adaptive"]``), the largest skin-coloured moving
    regions (up to this many; the arm cut applied as to motion blobs) join the motion branch's
    candidates, where no candidate box already covers them (IoU < 0.5): a hand whose motion blob
    merged with the arm, the face or a mover is still found. 0: the motion candidates only
    (models written before this setting existed). Measured (issue 5; `train-gestures` on 40
    clips, two held-out sets of other subjects and rooms): detection 70.1 % / 63.0 % -> 75.7 % /
    72.8 %, false alarms 2.11 / 4.32 -> 3.38 / 4.32 per minute; the hand tracked on 86.6 ->
    93.2 % and 76.1 -> 83.0 % of the held frames."""

    mirror_reads: bool = False
    """Read every window twice, as it is and mirrored left to right, and average the two
    readings' gesture scores (the paper's five gestures point up or down and read the same
    mirrored). Costs a second classification per window. Measured (issue 5: renderer 3's five
    held-out sets, 245 segments): the default SVMs of 40 clips 68.0 % detected with 10.3 false
    alarms per minute against 68.5 % with 10.9 at their threshold, 2-6 points more at equal false
    alarms at stricter ones (1.25: 56 % with 1.4 against 53 % with 1.6), 424 frames/s at 320x240
    against 432; a CNN trained with the mirror (`WindowCNN.mirror`) gains nothing (200 clips:
    86.3 % with 3.2 against 86.3 % with 3.0). Not the default: at the default threshold it reads
    about as many gestures. Models written before this setting existed read each window once."""

    smooth: float = 0.0
    """Smooth each track's gesture scores over its frames before the "none" threshold and the
    hold decoder (`ScoreSmoother`: weight ``smooth`` of the last smoothed scores; 0 = off, as
    in models written before this setting existed). `evaluate-gestures --smooth A`; measured in
    `ScoreSmoother`'s notes. Not the default: on the five held-out renders it moved the CNN's
    operating point along its curve more than it raised the curve."""

    other_track_k: int | None = None
    """With ``per_track_holds``: while the track whose event came last is still tracked, another
    track's hold starts only after this many frames (`TrackHolds`' ``other_k``: one person's one
    hand; a mover elsewhere must read a gesture for longer); None: after ``k`` on every track (as
    models written before this setting). At the model's ``fps``, scaled as ``k`` is.
    `evaluate-gestures --other-track-k K`; measured in `TrackHolds`' notes."""

    fps: float | None = None
    """The frame rate (frames/s) the decoder's frame counts (``k``, ``release``) and ``smooth``
    are set for: `train_model` writes its clips' rate. On a stream at another rate (more than
    `RETIME_TOLERANCE` off), `GestureRecognizer` scales them to the same durations
    (`retimed`) and the finder's per-frame rates to the same time constants (`HandFinder.retime`),
    from the rate it measures in the frames' timestamps. Measured (issue 5, docs/gestures.md: the
    built-in CNN, k = 8 at 30 fps, on two sets rendered at 15, 30 and 60 fps): the median latency
    0.27-0.28 s at every rate, where counting frames as they come gave 0.53-0.60 s at 15 fps and
    0.13 s at 60; seed 123's set 84.0 % detected at all three rates (counting frames: 79.8 % at
    15, 86.2 % at 60 with three times the false alarms). None: frame counts as they are, at any
    rate (models written before this setting)."""

    def __post_init__(self):
        if self.fps is not None and (isinstance(self.fps, bool) or not isinstance(self.fps, (int, float))
                                     or not math.isfinite(self.fps) or self.fps <= 0):
            raise ValueError(f"The 'fps' field of RecognizerConfig must be a number > 0 or None. "
                             f"Got {self.fps!r} instead.")
        if isinstance(self.working_width, bool) or not isinstance(self.working_width, int) or self.working_width < 16:
            raise ValueError(
                f"The 'working_width' field of RecognizerConfig must be an int >= 16. Got {self.working_width!r} instead."
            )
        if isinstance(self.window_side, bool) or not isinstance(self.window_side, int) or self.window_side < 8:
            raise ValueError(
                f"The 'window_side' field of RecognizerConfig must be an int >= 8. Got {self.window_side!r} instead."
            )
        if isinstance(self.max_tracks, bool) or not isinstance(self.max_tracks, int) or self.max_tracks < 1:
            raise ValueError(
                f"The 'max_tracks' field of RecognizerConfig must be an int >= 1. Got {self.max_tracks!r} instead."
            )
        for name in ("box_margin", "freeze_margin", "reuse_tolerance"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 <= v <= 3:
                raise ValueError(
                    f"The '{name}' field of RecognizerConfig must be a number in [0, 3]. Got {v!r} instead."
                )
        if isinstance(self.skin_regions, bool) or not isinstance(self.skin_regions, int) or not 0 <= self.skin_regions <= 10:
            raise ValueError(
                f"The 'skin_regions' field of RecognizerConfig must be an int in [0, 10]. Got {self.skin_regions!r} instead."
            )
        for name in ("per_track_holds", "mirror_reads"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(
                    f"The '{name}' field of RecognizerConfig must be True or False. Got {getattr(self, name)!r} instead."
                )
        s = self.smooth
        if isinstance(s, bool) or not isinstance(s, (int, float)) or not 0 <= s < 1:  # NaN fails too
            raise ValueError(f"The 'smooth' field of RecognizerConfig must be a number in [0, 1). Got {s!r} instead.")
        for name in ("motion", "edges", "tracker", "decoder"):
            if not isinstance(getattr(self, name), dict):
                raise ValueError(f"The '{name}' field of RecognizerConfig must be a dict of parameters.")
        if self.other_track_k is not None:
            if not self.per_track_holds:
                raise ValueError("The 'other_track_k' field of RecognizerConfig needs per_track_holds=True "
                                 "(one hold decoder per track).")
            held = HoldDecoder(**self.decoder)
            _check_other_k(self.other_track_k, held.k, held.steady, "'other_track_k' field of RecognizerConfig")
        if self.skin is not None and not isinstance(self.skin, dict):
            raise ValueError(
                f"The 'skin' field of RecognizerConfig must be a dict of SkinBox parameters or None. "
                f"Got {self.skin!r} instead."
            )

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict, where: str = "RecognizerConfig") -> "RecognizerConfig":
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"{where}: unknown recogniser setting(s) {unknown}; expected some of {sorted(known)}.")
        # a saved configuration without the setting windowed the tracked box as it was
        d = {"skin": None, "skin_regions": 0, "mirror_reads": False, **d}
        # a saved configuration without the setting decoded the best track only
        return cls(**{"per_track_holds": False, **d})


BOX_CANDIDATES = ((0.0, 0.0, 1.0), (0.0, 0.0, 0.85), (0.0, 0.0, 1.18), (0.15, 0.0, 1.0), (-0.15, 0.0, 1.0),
                  (0.0, 0.15, 1.0), (0.0, -0.15, 1.0))
"""The boxes a model with a box scorer (`TrainConfig.box_choice`) reads a track at: ``(dx, dy,
scale)`` — the centre moved by ``dx`` and ``dy`` of the track box's sides, the sides scaled."""


def candidate_boxes(box) -> list:
    """`BOX_CANDIDATES` about ``box`` ``(x, y, w, h)``; the first is ``box`` itself."""
    x, y, w, h = box
    cx, cy = x + w / 2, y + h / 2
    return [(cx + dx * w - w * s / 2, cy + dy * h - h * s / 2, w * s, h * s) for dx, dy, s in BOX_CANDIDATES]


def read_scores(classifier, descriptor, windows, mirror: bool) -> np.ndarray:
    """The classifier's gesture scores ``(n, n_gestures)`` of ``windows``; with ``mirror``
    (`RecognizerConfig.mirror_reads`) the mean of each window's and its left-right mirror's,
    both read in one call."""
    F = np.stack([descriptor.describe(w) for w in windows])
    if not mirror:
        return classifier.scores(F)
    M = np.stack([descriptor.describe(np.ascontiguousarray(np.asarray(w)[:, ::-1])) for w in windows])
    S = classifier.scores(np.concatenate([F, M]))
    return (S[:len(F)] + S[len(F):]) / 2


STEADY_DECODER = {"k": 6, "release": 3, "steady": True}
"""`RecognizerConfig.decoder` of `train-gestures --steady`: a hold starts when a track's last 6
frames all name one gesture with a mean score at the "none" threshold."""


RETIME_TOLERANCE = 0.1
"""A stream within this fraction of `RecognizerConfig.fps` runs the decoder as it is set (a
live camera's jitter changes nothing)."""

MIN_HOLD_FRAMES = 4
"""`retimed` never lets a hold start on fewer frames than this (or than the model's own k, if
fewer): each frame's reading is as noisy at any rate, and a hold needs a few of them. Measured
(issue 5, docs/gestures.md, "Other frame rates": the default SVMs, k = 4 at 30 fps, on two sets
rendered at 15 fps): k = 2 there detected 78.4 % with 17.5 false alarms per minute, against
65.1 % with 3.6 at k = 4 (at 30 fps 66.5 % with 9.1)."""


def rate_ratio(config: RecognizerConfig, fps: float | None) -> float:
    """``fps`` over the rate ``config`` is set for (`RecognizerConfig.fps`); 1 when either rate
    is None or they are within `RETIME_TOLERANCE` of each other."""
    base = config.fps
    if base is None or fps is None or abs(fps / base - 1.0) <= RETIME_TOLERANCE:
        return 1.0
    return fps / base


def retimed(config: RecognizerConfig, fps: float | None) -> RecognizerConfig:
    """``config`` for a stream at ``fps``: the decoder's ``k`` and ``release`` scaled to the same
    durations as at ``config.fps`` (rounded; ``k`` at least `MIN_HOLD_FRAMES` or the model's own,
    ``release`` at least 1) and ``smooth`` to the same time constant (``smooth ** (config.fps /
    fps)``); ``config`` itself when either rate is None or they are within `RETIME_TOLERANCE` of
    each other.

    >>> c = RecognizerConfig(decoder={"k": 8, "release": 3}, smooth=0.8, fps=30.0)
    >>> r = retimed(c, 15.0)
    >>> r.decoder, round(r.smooth, 2)
    ({'k': 4, 'release': 2}, 0.64)
    >>> retimed(c, 29.0) is c
    True
    >>> retimed(RecognizerConfig(decoder={"k": 4, "release": 3}, fps=30.0), 15.0).decoder  # k: 4 at least
    {'k': 4, 'release': 2}
    """
    ratio = rate_ratio(config, fps)
    if ratio == 1.0:
        return config
    held = HoldDecoder(**config.decoder)  # its defaults where the config names none
    k = max(round(held.k * ratio), min(held.k, MIN_HOLD_FRAMES))
    decoder = {**config.decoder, "k": k, "release": max(1, round(held.release * ratio))}
    other = None if config.other_track_k is None else max(k, round(config.other_track_k * ratio))
    return replace(config, decoder=decoder, smooth=config.smooth ** (1.0 / ratio) if config.smooth else 0.0,
                   other_track_k=other)


def with_hold(config: RecognizerConfig, k: int) -> RecognizerConfig:
    """``config`` with holds after ``k`` frames, and ``other_track_k`` (if set) scaled by the same
    factor (at least ``k``).

    >>> with_hold(RecognizerConfig(decoder={"k": 8, "release": 3}, other_track_k=12), 4).other_track_k
    6
    """
    own = HoldDecoder(**config.decoder).k
    other = None if config.other_track_k is None else max(k, round(config.other_track_k * k / own))
    return replace(config, decoder={**config.decoder, "k": k}, other_track_k=other)


def make_decoder(config: RecognizerConfig, threshold: float):
    """The hold decoder ``config`` asks for: `TrackHolds` (per track) or one `HoldDecoder`; a
    ``steady`` one thresholds the mean score of a run at ``threshold`` (the classifier's)."""
    kw = config.decoder
    if kw.get("steady", False):
        kw = {**kw, "threshold": float(threshold)}
    return TrackHolds(**kw, other_k=config.other_track_k) if config.per_track_holds else HoldDecoder(**kw)


@dataclass
class HandObservation:
    """What `HandFinder` saw on one frame (boxes in frame pixels, ``(x, y, w, h)``)."""

    roi_box: tuple | None
    """The motion branch's largest blob."""
    box: tuple | None
    """The Kalman-filtered hand box (None without a track)."""
    window: np.ndarray | None
    """The normalised hand window ``(side, side)`` uint8 (0 = background), None without a track."""
    tracks: list = field(default_factory=list)
    """Every confirmed track as ``(track_id, box, window)``, oldest first (``box``/``window``
    above are the first)."""
    candidates: list = field(default_factory=list)
    """What the ROI found: the motion branch's candidate boxes (before the skin stage cuts them)
    and the skin regions added to them."""
    states: list = field(default_factory=list)
    """Every track's Kalman-filtered box, confirmed or not, before the skin stage cuts it."""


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
    """ROI (motion + colour edges) -> Kalman-tracked boxes -> normalised hand windows.

    Every hand candidate of the motion branch (up to ``config.max_tracks``) gets its own
    `HandTracker`; candidates are assigned to tracks by IoU with the track's box, unassigned
    ones start new tracks. The background is frozen inside every tracked box. With
    ``config.skin`` `SkinBox` cuts each candidate's box to its hand before it is tracked, and
    each filtered box before its window is cut.

    Parameters
    ----------
    config : RecognizerConfig, optional
    """

    def __init__(self, config: RecognizerConfig | None = None):
        self.config = config if config is not None else RecognizerConfig()
        c = self.config
        self.motion = MotionROI(**c.motion)
        self.edges = ColourEdgeROI(**c.edges)
        self.skin = SkinBox(**c.skin) if c.skin is not None else None
        self._tracker_kw = dict(c.tracker)
        self._max_missed = HandTracker(**c.tracker).max_missed  # validates the parameters once, here
        learnt = self.skin.model if self.skin is not None else None
        self._rates = (self.motion.alpha, self.motion.alpha_foreground, self.edges.alpha,
                       learnt.decay if learnt is not None else None)
        self.reset()

    def retime(self, ratio: float) -> None:
        """Run the stages at the same time constants on a stream at ``ratio`` times the frame
        rate they are set for (`RecognizerConfig.fps`): the background's and the colour edges'
        learning rates and the learnt skin colour's decay become ``1 - (1 - a) ** (1 / ratio)``
        a frame, and a track coasts ``ratio`` times the frames without a measurement
        (``max_missed``, rounded). 1: as configured."""
        def per_frame(a):
            return a if ratio == 1 else 1.0 - (1.0 - a) ** (1.0 / ratio)

        motion, foreground, edges, decay = self._rates
        self.motion.alpha, self.motion.alpha_foreground = per_frame(motion), per_frame(foreground)
        self.edges.alpha = per_frame(edges)
        if decay is not None:
            self.skin.model.decay = per_frame(decay)
        missed = max(0, round(self._max_missed * ratio))
        self._tracker_kw["max_missed"] = missed
        for tr in self.tracks:
            tr.max_missed = missed

    def reset(self) -> None:
        """Start a new stream (any frame size)."""
        self.motion.reset()
        self.edges.reset()
        if self.skin is not None:
            self.skin.reset()
        self.tracks: list[HandTracker] = []
        self.measured: set[int] = set()
        self._next_id = 0
        self._size = None
        self._frame = None
        self._small = None
        self._moving = None

    @property
    def tracker(self):
        """The oldest confirmed track (or an inactive one)."""
        for tr in self.tracks:
            if tr.active:
                return tr
        return HandTracker(**self._tracker_kw)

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
        margin = self.config.freeze_margin
        freeze = [self._grown(tr._state_box(), margin) for tr in self.tracks if tr._kf is not None] or None
        m = self.motion(small, freeze)
        e = self.edges(small, freeze)
        self._moving = cv2.bitwise_or(self.motion.foreground, e.mask)
        boxes = [c.box for c in m.candidates]
        found = list(boxes)  # what the ROI found, before the skin stage cuts it
        if self.skin is not None and (boxes or self.tracks):
            # the Kalman filter follows the hand, not the arm or mover it is joined to
            self.skin.prepare(small, self.motion.foreground)
            boxes = [self.skin.cut(b) for b in boxes]
            if self.config.skin_regions and self.skin.learnt:
                # the hand as its colour shows it, where no motion blob holds it alone
                for box in self.motion.blobs(self.skin.hand_mask, self.config.skin_regions):
                    if all(box_iou(box, b) < 0.5 for b in boxes):
                        boxes.append(box)
                        found.append(box)
        self._associate(boxes, t)
        tracks = []
        for tr in self.tracks:
            box = tr.box
            if box is not None:
                if self.skin is not None:
                    box = self.skin.cut(box)  # the filtered box too
                full = self._to_frame(box)
                win = self.window(full)
                if win is not None:
                    tracks.append((tr.track_id, full, win))
        first = tracks[0] if tracks else (None, None, None)
        return HandObservation(self._to_frame(m.box), first[1], first[2], tracks,
                               [self._to_frame(b) for b in found],
                               [self._to_frame(tr._state_box()) for tr in self.tracks])

    def learn_skin(self, box) -> None:
        """Teach `SkinBox`'s colour model (``config.skin["adaptive"]``) that the moving pixels
        inside ``box`` (frame pixels, on the last frame) are hand — a track whose window read a
        gesture. Without a colour model, nothing."""
        if self.skin is None or box is None or self._frame is None:
            return
        k = self._scale
        self.skin.learn(tuple(v * k for v in box))

    def _associate(self, boxes, t):
        """Greedy IoU assignment of candidate boxes to tracks (oldest first), then births."""
        free = list(range(len(boxes)))
        self.measured = set()  # ids of the tracks that got an ROI box on this frame
        for tr in self.tracks:
            best, best_iou = None, tr.gate
            if tr._kf is not None:
                ref = tr._state_box()
                for j in free:
                    iou = box_iou(ref, boxes[j])
                    if iou >= best_iou:
                        best, best_iou = j, iou
            if best is not None:
                free.remove(best)
            tr.update(None if best is None else boxes[best], t)
            if best is not None:
                self.measured.add(tr.track_id)
        self.tracks = [tr for tr in self.tracks if tr._kf is not None]
        for j in free:
            if len(self.tracks) >= self.config.max_tracks:
                break
            tr = HandTracker(**self._tracker_kw)
            tr.track_id = self._next_id
            self._next_id += 1
            tr.update(boxes[j], t)
            self.tracks.append(tr)
            self.measured.add(tr.track_id)

    def _grown(self, box, margin):
        if box is None:
            return None
        x, y, w, h = box
        return (x - margin * w / 2, y - margin * h / 2, w * (1 + margin), h * (1 + margin))

    def correct(self, track_id, box) -> None:
        """Fuse ``box`` (frame pixels, this frame) into the Kalman filter of the track
        ``track_id`` as a second measurement (`HandTracker.correct`); no such track: nothing."""
        for tr in self.tracks:
            if tr.track_id == track_id:
                tr.correct(tuple(float(v) * self._scale for v in box))
                return

    def _to_frame(self, box):
        if box is None:
            return None
        s = 1.0 / self._scale
        return tuple(float(v * s) for v in box)

    def window(self, box, restrict: bool = True) -> np.ndarray | None:
        """The normalised window of ``box`` (frame pixels) on the last frame: square, grey,
        ``window_side`` pixels, background blanked to 0 if ``mask_background``.

        ``restrict``: keep only the moving pixels inside ``box`` itself — the paper's moving
        edges intersected with the filtered box (the pipeline); False keeps every moving pixel
        of the square (training windows cut at annotated boxes)."""
        cut = self._cut(box, restrict, self.config.mask_background)
        if cut is None:
            return None
        win, m = cut
        if m is None:
            return win
        np.maximum(win, 1, out=win)
        win[m < 128] = 0
        return win

    def view(self, box) -> tuple[np.ndarray, np.ndarray] | None:
        """The square `window` cuts for ``box`` (``restrict=False``) without blanking: its grey
        levels and the moving mask (uint8, 255 = moving), both ``window_side`` pixels a side —
        what the localiser sees with ``view="grey"``, where a hand that hardly differs from its
        background is still drawn."""
        return self._cut(box, False, True)

    def _cut(self, box, restrict, with_mask):
        """``(grey window, moving mask or None)`` of ``box`` on the last frame (None: no frame or
        a box under 2 pixels); the mask restricted to ``box`` itself if ``restrict``."""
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
        if not with_mask:
            return win, None
        k = self._scale
        ms = max(1, int(round(s * k)))
        m = _crop_padded(self._moving, int(round(x0 * k)), int(round(y0 * k)), ms)
        m = cv2.resize(m, (n, n), interpolation=cv2.INTER_LINEAR)
        if restrict:
            # zero the square outside the box itself (window pixels per frame pixel: n / s)
            f = n / s
            bx0, by0 = int(round((x - x0) * f)), int(round((y - y0) * f))
            bx1, by1 = int(round((x + w - x0) * f)), int(round((y + h - y0) * f))
            m[:, :max(bx0, 0)] = 0
            m[:, max(bx1, 0):] = 0
            m[:max(by0, 0), :] = 0
            m[max(by1, 0):, :] = 0
        return win, m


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
    tracks: tuple = ()
    """``(track_id, gesture, score)`` of every track classified on the frame: the gesture its
    window scored best for (even below the "none" threshold) and that score — what a decoder
    at another threshold would have seen (`handcoach.gestures.evaluate`'s operating points)."""
    boxes: tuple = ()
    """``(track_id, box)`` of the same tracks: the box each was read at (frame pixels; after the
    skin stage, the box localiser and the box scorer)."""
    observation: HandObservation | None = None
    """What `HandFinder` saw on the frame (its candidates and Kalman states for the reports)."""


class GestureRecognizer:
    """The whole pipeline on a stream of frames.

    Parameters
    ----------
    model : GestureModel
        From `train_model` or `load_model`: the configuration, the fitted `LBPTransformer`
        and the fitted `GestureSVMs`.
    vocabulary : sequence of str or None, default=None
        The gestures to recognise (None: every gesture the model knows). A window is read as
        the best-scoring gesture *of these* (or none when it scores below the threshold): when
        the learner takes corrections only, a hand showing "positive" whose "reward" score is
        higher still reads "positive" — the person teaching it uses no evaluation gestures, so
        mistaking one for them would only lose the correction (`gestures_for` gives the
        vocabulary of a learner's feedback kind).

    A model with a box scorer (``train-gestures --box-choice``) reads each track at the one of
    `BOX_CANDIDATES` about its box that the scorer rates highest.

    Examples
    --------
    >>> rec = GestureRecognizer(load_model("model"))          # doctest: +SKIP
    >>> for i, frame in enumerate(frames):                     # doctest: +SKIP
    ...     for ev in rec.process(frame, t=i / 30):
    ...         print(ev.t, ev.gesture, ev.score)
    """

    def __init__(self, model, vocabulary=None):
        for attr in ("config", "descriptor", "classifier"):
            if not hasattr(model, attr):
                raise TypeError(
                    f"GestureRecognizer takes a GestureModel (from train_model or load_model). "
                    f"Got {type(model).__name__} instead."
                )
        self.model = model
        self.finder = HandFinder(model.config)
        c = model.config
        self._descriptor = model.descriptor
        self._classifier = model.classifier
        self._steady = bool(c.decoder.get("steady", False))
        self.decoder = make_decoder(c, model.classifier.threshold)
        self._gestures = [str(g) for g in model.classifier.gestures_]
        self.vocabulary = None
        self._mask = None  # -inf on the scores of gestures outside the vocabulary
        if vocabulary is not None:
            vocabulary = [str(g) for g in vocabulary]
            unknown = sorted(set(vocabulary) - set(self._gestures))
            if unknown or not vocabulary:
                raise ValueError(
                    f"The 'vocabulary' of GestureRecognizer must be gestures the model knows "
                    f"({self._gestures}). Got {vocabulary!r} instead."
                )
            self.vocabulary = tuple(g for g in self._gestures if g in vocabulary)
            self._mask = np.array([0.0 if g in vocabulary else -np.inf for g in self._gestures])
        self._localiser = getattr(model, "localiser", None)
        scorer = getattr(model, "box_scorer", None)
        self._box_w = None if scorer is None else np.asarray(scorer[:-1], float)  # the intercept ranks nothing
        self._threshold = float(model.classifier.threshold)
        self._reuse = float(model.config.reuse_tolerance)
        self.smoother = ScoreSmoother(float(getattr(c, "smooth", 0.0)))
        self.last: FrameResult | None = None
        self._cache = {}
        self.frames = 0
        self.seconds = 0.0
        self._ratio = 1.0  # the stream's rate over the model's, as the finder runs
        self._dts = deque(maxlen=15)  # the last intervals between frames' timestamps (s)
        self._t_last = None
        self.rate = None
        """The stream's frame rate as measured (frames/s; the median of the last 15 intervals),
        or None before the fourth frame. The decoder runs at `retimed` settings for it."""

    def reset(self) -> None:
        """Start a new stream (new size, new clip)."""
        self.finder.reset()
        self.decoder.reset()
        self.smoother.reset()
        self.last = None
        self._cache = {}
        self._dts.clear()
        self._t_last = None
        self.rate = None
        self._retime(None)

    def _observe_time(self, t: float) -> None:
        """Measure the stream's rate from ``t`` and retime the decoder and smoother to it."""
        if self._t_last is not None and t > self._t_last:
            self._dts.append(t - self._t_last)
        self._t_last = t
        if len(self._dts) >= 3 and self.model.config.fps is not None:  # one slow start is not a rate
            self.rate = 1.0 / float(np.median(self._dts))
            if rate_ratio(self.model.config, self.rate) != self._ratio:  # within the tolerance: nothing to do
                self._retime(self.rate)

    def _retime(self, rate) -> None:
        """Run the decoder, the smoother and the finder for a stream at ``rate`` (None: as set)."""
        c = retimed(self.model.config, rate)
        held = HoldDecoder(**c.decoder)
        if isinstance(self.decoder, TrackHolds):
            if (held.k, held.release, c.other_track_k) != (self.decoder.k, self.decoder.release, self.decoder.other_k):
                self.decoder.retime(held.k, held.release, c.other_track_k)
        elif (held.k, held.release) != (self.decoder.k, self.decoder.release):
            self.decoder.retime(held.k, held.release)
        self.smoother.alpha = float(c.smooth)
        self._ratio = rate_ratio(self.model.config, rate)
        self.finder.retime(self._ratio)

    @property
    def current_hold(self):
        """``(gesture, start_t)`` of the gesture held now, or None."""
        return self.decoder.current_hold

    def classify(self, window: np.ndarray) -> tuple[str, float, np.ndarray]:
        """Label, best score and all gesture scores of one normalised window."""
        return self.classify_many([window])[0]

    def classify_many(self, windows) -> list[tuple[str, float, np.ndarray]]:
        """`classify` of several windows by one call of the classifier (a CNN's forward pass
        costs less per window in a batch)."""
        S = read_scores(self._classifier, self._descriptor, windows, self.model.config.mirror_reads)
        if self._mask is not None:
            S = S + self._mask
        return [(*self.decide(s)[:2], s) for s in S]

    def decide(self, scores: np.ndarray) -> tuple[str, float, str]:
        """``(label, score, named)`` of one window's gesture scores: the best gesture (named),
        its score, and the label — that gesture at the "none" threshold or above, else none."""
        j = int(np.argmax(scores))
        named, score = self._gestures[j], float(scores[j])
        return (named if score >= self._threshold else self._classifier.none_label), score, named

    def _choose_box(self, tid, box, win):
        """``(tid, box, window)`` at the candidate box about the track's that the model's box
        scorer rates highest (the track's own on a tie)."""
        best = (float(self._descriptor.describe(win) @ self._box_w), box, win)
        for b in candidate_boxes(box)[1:]:
            w = self.finder.window(b)
            if w is not None:
                q = float(self._descriptor.describe(w) @ self._box_w)
                if q > best[0]:
                    best = (q, b, w)
        return tid, best[1], best[2]

    def process(self, frame: np.ndarray, t: float) -> list[GestureEvent]:
        """Process one frame at time ``t`` (seconds); returns the holds that started on it."""
        start = time.perf_counter()
        self._observe_time(t)
        obs = self.finder(frame, t)
        if self._localiser is not None:
            obs.tracks = self._localiser.refine(self.finder, obs.tracks)
        if self._box_w is not None:
            obs.tracks = [self._choose_box(*track) for track in obs.tracks]
        best = None  # (score, label, box, named) of the most gesture-like track
        cache = {}
        seen = []  # (track_id, label, score) of every track, for per-track holds
        named_scores = []  # (track_id, named, score) of every track
        steady = self._steady
        # Reusing a coasting track's last answer was measured worse (a hand that leaves keeps its
        # gesture for max_missed frames: more false alarms); only an unchanged window keeps its
        # answer. The changed ones are classified together.
        fresh = []
        for tid, box, win in obs.tracks:
            prev = self._cache.get(tid)
            if prev is not None and cv2.norm(win, prev[0], cv2.NORM_L1) <= self._reuse * win.size:
                cache[tid] = prev  # the hand has not changed: same answer
            else:
                fresh.append((tid, win))
        if fresh:
            for (tid, win), (label, score, s) in zip(fresh, self.classify_many([w for _, w in fresh])):
                cache[tid] = (win, label, score, self.decide(s)[2], s)
        smoothed = None
        if self.smoother.alpha:
            smoothed = self.smoother.update({tid: cache[tid][4] for tid, _, _ in obs.tracks})
        for tid, box, win in obs.tracks:
            _, label, score, named, _ = cache[tid]
            if smoothed is not None:
                label, score, named = self.decide(smoothed[tid])
            # a steady decoder thresholds runs of frames itself: it gets the name, not the label
            seen.append((tid, named if steady else label, score))
            named_scores.append((tid, named, score))
            if label != self._classifier.none_label:
                self.finder.learn_skin(box)  # the hand's colour, for the skin stage
            if best is None or score > best[0]:
                best = (score, label, box, named)
        self._cache = cache
        # nothing tracked: no classification at all
        score, label, box, named = best if best is not None else (0.0, "none", None, "none")
        if isinstance(self.decoder, TrackHolds):
            ev = self.decoder.update(t, seen)
        else:
            ev = self.decoder.update(t, named if steady else label, score)
        self.last = FrameResult(t, obs.roi_box, box, label, score, tuple(named_scores),
                                tuple((tid, b) for tid, b, _ in obs.tracks), obs)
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
