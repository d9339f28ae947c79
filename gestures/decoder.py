"""From per-frame labels to held gestures: `HoldDecoder` and `GestureEvent`.

A hold starts when the same gesture has been seen on ``k`` consecutive frames; its
`GestureEvent` carries the time of the frame that confirmed it and the mean score over those
frames. The hold lasts while the gesture keeps being seen and ends after ``release``
consecutive frames of anything else (a one-frame glitch inside a long hold does not split it
into two events). A different gesture seen steadily (``k`` frames) during a hold ends it and
starts the new one.

With ``steady`` the decoder thresholds a run rather than each frame: the caller gives every
frame's best-named gesture and its score (whether or not the score reaches the "none"
threshold), and a frame sees gesture g when the last ``k`` frames all named g and their mean
score reaches ``threshold``. A hand whose scores hover about the threshold (a dim or noisy
picture: on held-out renders, issue 5, most of the missed segments whose frames the SVMs named
right) is held; a mover whose name flickers is not. Replayed on every frame's scores of the
two held-out sets (the same SVMs and tracks), k = 4 frames each above the threshold 0.5 gave
detection 75.7 % / 72.8 %, false alarms 3.38 / 4.32 per minute; ``steady`` k = 6 at 0.5
85.8 % / 77.7 %, 4.64 / 3.24 — but on a third set rendered afterwards 76.1 % / 10.4 against
70.1 % / 6.5: more detections, and more false alarms at the same threshold. With the threshold
chosen by the cross-validation for it (0.75), a model trained with ``steady`` k = 6 detects as
much with fewer false alarms on all three sets (76.9 / 72.8 / 67.1 %, 2.11 / 3.78 / 4.68 per
minute; k = 4 each above its threshold: 75.7 / 72.8 / 70.1 %, 3.38 / 4.32 / 6.48). But it
teaches more slowly through the camera channel: it reads fewer of the posed corrections (40 %
of the frames against 46 %, more of them right: 81 % against 72 %), and in Table 1's
hand-gesture column (15 subjects, COACH) 11 reach AP 5,000, as with the default, but at a median
episode of 22 against 16. So it is not the default (`train-gestures --steady`).

`TrackHolds` runs one `HoldDecoder` per tracked candidate: the hand's run of frames is not
broken by another mover that scores higher on a frame or two, so a longer ``k`` (steadier
decisions, fewer false alarms) keeps the detection rate — measured on held-out renders (the
same SVMs, C=0.03, threshold -0.25, on the tracker windows of 10 clips of other rooms and
subjects): one decoder on the best track per frame, k=8: 55.5 % detected, 8.4 false
alarms/min; one per track, k=8: 67.1 %, 11.4/min; k=4 on the best track (before): 67.1 %,
23.6/min. What decides k, though, is teaching: the camera channel shows a correction for as
little as 6 frames (a quick key press), which k=8 never confirms; with models whose "none"
threshold was chosen for k=4 (`train-gestures --k 4`, events), COACH learned cart-pole through
the camera channel for subjects 0 and 1 within 40 episodes, and in none of 4 runs at k=8. So
``RecognizerConfig`` defaults to k=4.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, replace

from handcoach.gestures.roi import _check_number

__all__ = ["GestureEvent", "HoldDecoder", "ScoreSmoother", "TrackHolds", "GESTURE_TO_FEEDBACK", "gestures_for"]

GESTURE_TO_FEEDBACK: dict[str, tuple[str, int] | None] = {
    "positive": ("correction", +1),
    "negative": ("correction", -1),
    "reward": ("evaluation", +1),
    "punishment": ("evaluation", -1),
    "neutral": None,
}
"""What a held gesture means on the feedback bus: ``(kind, value)``, or None for no feedback."""


def gestures_for(listens_to: str | None) -> tuple[str, ...] | None:
    """The gestures a learner that learns from ``listens_to`` feedback can be taught with.

    ``"correction"`` -> positive, negative and neutral; ``"evaluation"`` -> reward, punishment
    and neutral; None (or a learner that takes no feedback) -> None, every gesture.

    >>> gestures_for("correction")
    ('positive', 'negative', 'neutral')
    """
    if listens_to is None:
        return None
    kinds = {v[0] for v in GESTURE_TO_FEEDBACK.values() if v is not None}
    if listens_to not in kinds:
        raise ValueError(
            f"A learner listens to one of {sorted(kinds)} or None. Got {listens_to!r} instead."
        )
    return tuple(g for g, v in GESTURE_TO_FEEDBACK.items() if v is None or v[0] == listens_to)


@dataclass(frozen=True)
class GestureEvent:
    """The start of a held gesture.

    Attributes
    ----------
    t : float
        Time (seconds, the frames' clock) of the frame that confirmed the hold.
    gesture : str
        One of the five gestures.
    score : float
        Mean SVM score of the gesture over the confirming frames.
    frame : int
        Index of that frame in the stream (-1 when unknown).
    """

    t: float
    gesture: str
    score: float
    frame: int = -1


class HoldDecoder:
    """k-consecutive-frames hold detector.

    Parameters
    ----------
    k : int, default=3
        Consecutive frames of one gesture that start a hold.
    release : int, default=3
        Consecutive frames of something else that end it.
    none_label : str, default="none"
    steady : bool, default=False
        Frames are ``(best-named gesture, its score)`` and a frame sees gesture g when the
        last ``k`` frames all named g with a mean score of at least ``threshold``; the hold
        starts on the first such frame and ends after ``release`` frames without. False: the
        labels are decided already ("none" below the threshold) and ``k`` of them in a row
        start a hold.
    threshold : float, default=0.0
        With ``steady``: the mean score the last ``k`` frames must reach.

    Examples
    --------
    >>> dec = HoldDecoder(k=2, release=1)
    >>> [dec.update(i / 10, g, 1.0) for i, g in enumerate(["none", "reward", "reward", "reward"])]
    [None, None, GestureEvent(t=0.2, gesture='reward', score=1.0, frame=2), None]
    >>> dec.current_hold
    ('reward', 0.2)
    >>> dec = HoldDecoder(k=3, steady=True, threshold=0.5)   # scores about the threshold
    >>> [dec.update(i / 10, "reward", s) for i, s in enumerate([0.6, 0.4, 0.6])][-1]
    GestureEvent(t=0.2, gesture='reward', score=0.5333333333333333, frame=2)
    """

    def __init__(self, k=3, release=3, none_label="none", steady=False, threshold=0.0):
        _check_number(k, "k", "HoldDecoder", 1, integer=True)
        _check_number(release, "release", "HoldDecoder", 1, integer=True)
        if not isinstance(steady, bool):
            raise ValueError(f"The 'steady' parameter of HoldDecoder must be True or False. Got {steady!r} instead.")
        if (isinstance(threshold, bool) or not isinstance(threshold, (int, float))
                or not math.isfinite(threshold)):
            raise ValueError(
                f"The 'threshold' parameter of HoldDecoder must be a finite number. Got {threshold!r} instead."
            )
        self.k = k
        self.release = release
        self.none_label = none_label
        self.steady = steady
        self.threshold = float(threshold)
        self.reset()

    def reset(self) -> None:
        """Forget the current run and hold."""
        self._run_label = None
        self._run_len = 0
        self._run_score = 0.0
        self._hold = None          # (gesture, start_t)
        self._off = 0              # frames since the held gesture was last seen
        self._frame = -1
        self._named = deque(maxlen=self.k)  # steady: the last k (gesture, score) frames

    @property
    def current_hold(self):
        """``(gesture, start_t)`` of the hold in progress, or None."""
        return self._hold

    def retime(self, k: int, release: int) -> None:
        """Hold after ``k`` frames and release after ``release`` from now on (a stream at another
        frame rate, `handcoach.gestures.pipeline.retimed`); the run and hold in progress are kept."""
        _check_number(k, "k", "HoldDecoder", 1, integer=True)
        _check_number(release, "release", "HoldDecoder", 1, integer=True)
        self.k, self.release = k, release
        self._named = deque(self._named, maxlen=k)

    def update(self, t: float, label: str, score: float = 0.0, k: int | None = None):
        """Feed one frame's label (with ``steady``: the best-named gesture, whatever its score)
        and score; returns a `GestureEvent` when a hold starts, else None. ``k``: on this frame
        a hold starts (or switches) after this many frames of a run instead of ``self.k``
        (`TrackHolds`' ``other_k``; not with ``steady``)."""
        self._frame += 1
        if k is None:
            k = self.k
        elif self.steady:
            raise ValueError(f"HoldDecoder.update: a steady decoder holds after its own k frames; got k={k!r}.")
        if self.steady:
            label, score = self._steady(label, score)
            k = 1
        if label == self._run_label:
            self._run_len += 1
            self._run_score += score
        else:
            self._run_label, self._run_len, self._run_score = label, 1, score
        if self._hold is not None:
            if label == self._hold[0]:
                self._off = 0
                return None
            self._off += 1
            switched = label != self.none_label and label is not None and self._run_len >= k
            if self._off >= self.release or switched:
                self._hold = None
        if (self._hold is None and label != self.none_label and label is not None
                and self._run_len >= k):
            self._hold = (label, t)
            self._off = 0
            return GestureEvent(t, label, self._run_score / self._run_len, self._frame)
        return None

    def _steady(self, named, score):
        """This frame's label under ``steady``: the gesture the last k frames all named, if
        their mean score reaches the threshold, with that mean; else none."""
        recent = self._named
        recent.append((named, float(score)))
        mean = sum(s for _, s in recent) / len(recent)
        if (len(recent) == self.k and named != self.none_label and named is not None
                and all(g == named for g, _ in recent) and mean >= self.threshold):
            return named, mean
        return self.none_label, mean


class ScoreSmoother:
    """Each track's gesture scores smoothed over its frames: ``s = alpha * s_last + (1 - alpha) *
    s_frame``, the first frame of a track taken as it is.

    A held hand whose window reads its gesture on most frames, but not on ``k`` in a row (a dim
    or noisy picture, a pose turned far), is held on its smoothed scores; a mover read as a
    gesture on a frame or two is not. ``alpha`` 0 is off. Measured (issue 5, docs/gestures.md: the
    200-clip CNN with its localiser; alpha 0.8, k = 8 and threshold 4 chosen on a sixth set of
    renders): on the five held-out sets 88.1 % of the gestures detected with 1.17 false alarms
    per minute, against 83.6 % with 0.54 for the plain hold chosen the same way (k = 10,
    threshold 4) — about on the plain holds' curve there (k = 8, threshold 3: 88.0 % with 1.35),
    above it on three other sets; at the annotated boxes 95.9 % with 0.10 against 94.3 % with 0.40.

    Parameters
    ----------
    alpha : float in [0, 1), default=0.0
        Weight of the last smoothed scores.

    Examples
    --------
    >>> import numpy as np
    >>> sm = ScoreSmoother(alpha=0.5)
    >>> sm.update({7: np.array([4.0, 0.0])})[7]
    array([4., 0.])
    >>> sm.update({7: np.array([0.0, 2.0]), 8: np.array([1.0, 1.0])})
    {7: array([2., 1.]), 8: array([1., 1.])}
    >>> sm.update({8: np.array([3.0, 3.0])})     # track 7 is gone: it starts afresh if it comes back
    {8: array([2., 2.])}
    """

    def __init__(self, alpha=0.0):
        if (isinstance(alpha, bool) or not isinstance(alpha, (int, float)) or not math.isfinite(alpha)
                or not 0 <= alpha < 1):
            raise ValueError(f"The 'alpha' parameter of ScoreSmoother must be a number in [0, 1). "
                             f"Got {alpha!r} instead.")
        self.alpha = float(alpha)
        self.reset()

    def reset(self) -> None:
        """Forget every track."""
        self._last = {}

    def update(self, scores: dict) -> dict:
        """``{track_id: scores}`` of this frame -> the same tracks' smoothed scores (the input as
        it is with ``alpha`` 0). Tracks not given are forgotten."""
        if not self.alpha:
            return scores
        a, last = self.alpha, self._last
        out = {}
        for tid, s in scores.items():
            prev = last.get(tid)
            out[tid] = s if prev is None else a * prev + (1 - a) * s
        self._last = out
        return out


class TrackHolds:
    """One `HoldDecoder` per tracked candidate; a hold starts when any track's hold does.

    Each frame gets every track's ``(track_id, label, score)``. A track seen for the first
    time gets a fresh decoder; a track no longer reported has its decoder (and hold) dropped.
    At most one event per frame (the first track's, in the order given — oldest first in the
    pipeline), and none for a gesture another track is already holding (one hand seen twice).

    With ``other_k``, one person's one hand: while the track whose event came last is still
    reported, every other track's hold starts only after ``other_k`` frames (a mover elsewhere in
    the room, a face, a second arm, has to read a gesture for longer); once that track is gone,
    every track holds after ``k`` again. Replayed on the built-in cnn400's tracks (issue 5,
    docs/gestures.md), ``other_k`` = 12 frames with k = 8: on renderer 3's five held-out sets
    88.5 % detected with 0.90 false alarms per minute against 88.6 % with 1.35 (at threshold 5:
    86.9 % with 0.36 against 86.1 % with 0.54); on ``val`` 91.3 % / 1.27 against 90.5 % / 1.48;
    on two sets rendered for the check (20 clips) 87.6 % / 0.44 both ways. Most false alarms it
    removes came from a second track in an outdoor scene; 16 frames lost one or two more
    segments on the check sets. Through the camera channel it can cost what it saves: the demo's
    8-clip SVMs (k = 4) with ``other_k`` = 8 read 22 of 36 positive poses (some last 6 frames) and
    COACH never reached the cap (AP 155 against 500), so it is a model's setting, chosen and
    taught with (`RecognizerConfig.other_track_k`: None unless set; builtin:cnn600 has 14).

    Parameters
    ----------
    k, release, none_label, steady, threshold
        As `HoldDecoder`, for every track.
    other_k : int or None, default=None
        Frames (at least ``k``) a track other than the one of the last event needs while that
        one is reported; None: ``k`` for every track. Not with ``steady``.

    Examples
    --------
    >>> holds = TrackHolds(k=2, release=1)
    >>> holds.update(0.0, [(0, "reward", 1.0), (1, "none", 0.0)])
    >>> holds.update(0.1, [(0, "positive", 2.0), (1, "none", 0.0)])   # a glitch on track 0
    >>> holds.update(0.2, [(0, "positive", 2.0), (1, "reward", 1.0)])
    GestureEvent(t=0.2, gesture='positive', score=2.0, frame=2)
    >>> holds.current_hold
    ('positive', 0.2)
    """

    def __init__(self, k=3, release=3, none_label="none", steady=False, threshold=0.0, other_k=None):
        # validates the parameters
        HoldDecoder(k=k, release=release, none_label=none_label, steady=steady, threshold=threshold)
        _check_other_k(other_k, k, steady)
        self.other_k = other_k
        self.k = k
        self.release = release
        self.none_label = none_label
        self.steady = steady
        self.threshold = float(threshold)
        self.reset()

    def reset(self) -> None:
        """Forget every track's run and hold."""
        self._decoders: dict = {}
        self._frame = -1
        self._announced = None  # track id of the last event

    def retime(self, k: int, release: int, other_k: int | None = None) -> None:
        """`HoldDecoder.retime` for every track's decoder and the tracks to come; ``other_k``
        too when given (None: kept)."""
        HoldDecoder(k=k, release=release)  # validates
        other_k = self.other_k if other_k is None else other_k
        _check_other_k(other_k, k, self.steady)  # a kept other_k below the new k is named too
        self.k, self.release, self.other_k = k, release, other_k
        for dec in self._decoders.values():
            dec.retime(k, release)

    @property
    def current_hold(self):
        """``(gesture, start_t)`` of the hold in progress: that of the track whose event came
        last while it lasts, else the earliest started of the other tracks' holds; or None."""
        dec = self._decoders.get(self._announced)
        if dec is not None and dec.current_hold is not None:
            return dec.current_hold
        holds = [d.current_hold for d in self._decoders.values() if d.current_hold is not None]
        return min(holds, key=lambda h: h[1]) if holds else None

    def update(self, t: float, observations):
        """Feed one frame: ``observations`` is an iterable of ``(track_id, label, score)``.
        Returns a `GestureEvent` when a hold starts, else None."""
        self._frame += 1
        old = self._decoders
        new = {}
        started = []
        focus = None  # the track of the last event, while it is reported (other_k)
        if self.other_k is not None:
            observations = list(observations)
            if any(tid == self._announced for tid, _, _ in observations):
                focus = self._announced
        for tid, label, score in observations:
            dec = old.get(tid)
            if dec is None:
                dec = HoldDecoder(k=self.k, release=self.release, none_label=self.none_label,
                                  steady=self.steady, threshold=self.threshold)
            new[tid] = dec
            ev = dec.update(t, label, score, self.other_k if focus is not None and tid != focus else None)
            if ev is not None:
                started.append((tid, ev))
        self._decoders = new
        for tid, ev in started:
            if not any(d.current_hold is not None and d.current_hold[0] == ev.gesture
                       and d.current_hold[1] < ev.t for o, d in new.items() if o != tid):
                self._announced = tid
                return replace(ev, frame=self._frame)
        return None


def _check_other_k(other_k, k, steady, what="'other_k' parameter of TrackHolds") -> None:
    """`TrackHolds`' ``other_k`` (or ``what``): None, or a whole number of frames >= ``k``, not
    with ``steady``."""
    if other_k is None:
        return
    if isinstance(other_k, bool) or not isinstance(other_k, int) or other_k < k:
        raise ValueError(f"The {what} must be None or a whole number of frames >= k ({k}). "
                         f"Got {other_k!r} instead.")
    if steady:
        raise ValueError(f"The {what} needs steady=False (a steady decoder holds after its own k frames).")
