"""The camera channel: a simulated teacher's signal shown as a hand gesture and read back.

The keyboard channel puts the teacher's signal on the bus as it is. The camera channel makes it
go the way a person's gesture goes (paper, Sect. 3): the signal is *shown* — by
`handcoach.datasets.GestureStream`, one subject with their own look in their own room in front
of a webcam — and the frames go through the recogniser; only what the recogniser puts on the bus
reaches the learner. Recognition errors, missed and late gestures, false alarms and the time
gestures take all shape the learning as with a person.

How the intended signal becomes a gesture (`GestureTiming`):

- correction +1/-1 -> "positive"/"negative", evaluation +1/-1 -> "reward"/"punishment"; no
  signal -> ``idle`` ("neutral", the paper's gesture for "no feedback").
- Changing gesture takes ``change_s`` (the hand moves through an in-between pose, in view).
- A gesture lasts at least ``min_hold_s`` (0.5 s: a person needs about that long to form and
  show one, DESIGN.md) from the moment the hand starts forming it, however short the key press
  it stands for: it is *shown* (posed) for at least ``min_hold_s - change_s``. While the teacher
  keeps meaning it, it stays; once the teacher sees the action right (the same dead band as at
  the keyboard) the hand lets go. The neutral pose is shown at least ``min_idle_s``.

  Measured (oracle recognition, subjects 0-2, 40 episodes, after_end_s 0.8): with the pose
  itself held at least 0.5 s on top of the 0.3 s change, COACH never learned (AP 25-45) — the
  hand went on showing a correction after the teacher had let go, and more shown-correction
  frames were against the teacher's wish than with it, so the policy overshot every time.
- What reaches the bus is late by the channel's own delay (`CameraStudio.channel_delay_s`: the
  change plus the recogniser's hold decoder), on top of the teacher's reaction; the learner's
  credit window should be moved by that much (`CameraStudio.credit_window`).
- At the start the hand comes into view (the stream's approach, 0.5 s).

A `CameraStudio` lives for the whole session (one person, one stream, one recogniser whose
background model and tracks carry over between episodes); its `channel` method is the
session's ``channel_factory`` and returns a light `CameraChannel` per episode. Frame ``i`` is
rendered at ``i / fps`` on the session clock. At ``send(t, signal)`` every frame up to
``t + dt`` is rendered with the teacher's latest intention and recognised, and its feedback
published at the frame's time — the same rule a `GestureSource` applies to a video, so a session
taught through the camera channel and ``handcoach teach --video`` on the frames it showed (its
``recorder``) give the same events and the same episodes. Frames at or before an episode's first
step (the reset between episodes) are recognised but publish nothing.
"""
from __future__ import annotations

import time
from dataclasses import asdict, dataclass

import numpy as np

from handcoach.gestures.publisher import GestureFeedbackPublisher

__all__ = ["GestureTiming", "CameraStudio", "CameraChannel", "signal_gesture", "subject_appearance",
           "channel_delay_s", "gesture_credit_window"]

_SIGNAL_GESTURE = {
    ("correction", 1): "positive",
    ("correction", -1): "negative",
    ("evaluation", 1): "reward",
    ("evaluation", -1): "punishment",
}


def signal_gesture(signal, idle: str = "neutral") -> str:
    """The gesture that shows ``signal`` (a `handcoach.learning.Signal`); ``idle`` for none."""
    if signal is None or signal.kind is None:
        return idle
    return _SIGNAL_GESTURE[(signal.kind, int(signal.value))]


@dataclass(frozen=True)
class GestureTiming:
    """How long a person takes to show gestures (seconds)."""

    min_hold_s: float = 0.5
    """Shortest a feedback gesture lasts, however short the press it stands for, counted from
    the moment the hand starts forming it (``change_s`` included)."""
    min_idle_s: float = 0.25
    """Shortest the neutral (no feedback) pose is shown between two gestures."""
    change_s: float = 0.3
    """From one gesture to the next: the hand moves through an in-between pose."""
    idle: str = "neutral"
    """What the hand shows when no feedback is meant."""

    def __post_init__(self):
        for name in ("min_hold_s", "min_idle_s", "change_s"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 < v <= 10:
                raise ValueError(f"The '{name}' field of GestureTiming must be in (0, 10] seconds. Got {v!r} instead.")
        if self.idle != "neutral":
            raise ValueError(f"The 'idle' field of GestureTiming must be 'neutral'. Got {self.idle!r} instead.")

    def to_dict(self) -> dict:
        return asdict(self)

    @property
    def min_shown_s(self) -> float:
        """Shortest a feedback gesture is posed: ``min_hold_s - change_s`` (0 when the change
        alone takes that long; the pose then lasts at least one frame)."""
        return max(0.0, self.min_hold_s - self.change_s)


def channel_delay_s(model, fps: float, timing: GestureTiming | None = None) -> float:
    """How much later than a person's intention a gesture's feedback reaches the bus (s): the
    hand's change to the gesture plus the frames ``model``'s hold decoder waits for at ``fps``
    (`retimed` to that rate)."""
    from handcoach.gestures.decoder import HoldDecoder
    from handcoach.gestures.pipeline import retimed

    timing = timing if timing is not None else GestureTiming()
    return timing.change_s + HoldDecoder(**retimed(model.config, float(fps)).decoder).k / float(fps)


def gesture_credit_window(model, fps: float, timing: GestureTiming | None = None,
                          low: float = 0.2, high: float = 0.8) -> tuple[float, float]:
    """The learner's uniform credit window for feedback by gestures: the keyboard's
    ``(low, high)`` (the teacher's reaction) moved later by `channel_delay_s`, rounded to 0.1 s.

    Measured (oracle recognition, subjects 0-2, 40 episodes): with the keyboard's window
    (0.2, 0.8) COACH learned for none of them; with (0.6, 1.2) it reached 5,000-step episodes
    for all three (EC 13, 13, 10)."""
    d = channel_delay_s(model, fps, timing)
    return (round(low + d, 1), round(high + d, 1))


def subject_appearance(subject: int):
    """The look of simulated subject ``subject`` (skin, hand, sleeve, light): fixed per number."""
    from handcoach.datasets.sprites import Appearance

    return Appearance.sample(np.random.default_rng(np.random.SeedSequence([int(subject), 0xA99E])))


class CameraStudio:
    """One subject showing gestures to a webcam for a whole session, and the recogniser watching.

    Parameters
    ----------
    model : GestureModel
        The recogniser's trained model (`load_model`).
    dt : float
        The env's control period (s): at ``send(t)`` frames up to ``t + dt`` are shown.
    subject : int
        Whose look the hand has (`subject_appearance`).
    seed : int
        The room, the camera and every placement of the hand.
    size : (width, height)
        Frame size.
    fps : float
        Frame rate of the simulated webcam.
    timing : GestureTiming, optional
    recorder : FrameRecorder, optional
        Gets every frame shown, at its time (the teacher video).
    scene, effects : bool
        The stream's room and camera effects (False: a plain wall, a perfect camera).
    vocabulary : sequence of str, optional
        The gestures the recogniser reads (`GestureRecognizer`'s; None: all the model knows).

    Attributes
    ----------
    frames : int
        Frames shown so far. ``render_s`` and ``recognise_s`` hold the CPU time spent on each.
    shown : dict
        Gestures shown (holds scheduled), by name.
    """

    def __init__(self, model, dt: float, subject: int = 0, seed: int = 0, size=(320, 240),
                 fps: float = 30.0, timing: GestureTiming | None = None, recorder=None,
                 scene: bool = True, effects: bool = True, vocabulary=None):
        from handcoach.datasets import GestureStream
        from handcoach.gestures.pipeline import GestureRecognizer

        if not dt > 0:
            raise ValueError(f"The 'dt' parameter of CameraStudio must be > 0. Got {dt!r} instead.")
        if isinstance(subject, bool) or not isinstance(subject, (int, np.integer)) or subject < 0:
            raise ValueError(f"The 'subject' parameter of CameraStudio must be an int >= 0. Got {subject!r} instead.")
        self.dt = float(dt)
        self.subject = int(subject)
        self.seed = int(seed)
        self.timing = timing if timing is not None else GestureTiming()
        self.fps = float(fps)
        stream_seed = int(np.random.SeedSequence([self.seed, self.subject, 0xCA3]).generate_state(1)[0])
        self.stream = GestureStream(seed=stream_seed, size=tuple(size), fps=self.fps,
                                    appearance=subject_appearance(self.subject), scene=scene,
                                    effects=effects)
        self.recognizer = GestureRecognizer(model, vocabulary=vocabulary)
        self.recorder = recorder
        self._intent = self.timing.idle
        self._latched = None   # a feedback gesture decided on and not yet shown
        self._cur = None       # the Hold being shown (its end is moved along while it lasts)
        self._next = None      # the Hold the hand is moving to
        self._i = 0            # next frame index
        self._publishers: dict[int, GestureFeedbackPublisher] = {}
        self.frames = 0
        self.render_s = 0.0
        self.recognise_s = 0.0
        self.shown: dict[str, int] = {}
        self.events: dict[str, int] = {}

    # -- the session's channel_factory
    def channel(self, bus, seeds=None) -> "CameraChannel":
        """A `CameraChannel` on ``bus`` for one episode (``seeds`` unused: the studio is seeded
        per session, one person in one room)."""
        pub = self._publishers.get(id(bus))
        if pub is None or pub.bus is not bus:
            pub = GestureFeedbackPublisher(self.recognizer, bus, source="gestures")
            self._publishers = {id(bus): pub}
        return CameraChannel(self, pub)

    __call__ = channel

    # -- scheduling the hand
    def _schedule(self, gesture: str, start: float) -> None:
        d = self.timing.min_idle_s if gesture == self.timing.idle else self.timing.min_shown_s
        self._next = self.stream.show(gesture, start, max(d, 1.0 / self.fps))
        self.shown[gesture] = self.shown.get(gesture, 0) + 1

    def _plan(self, t: float) -> None:
        """Update the schedule for the frame at ``t`` from the current intention."""
        tm = self.timing
        if self._next is not None:
            if t < self._next.start:
                return  # the hand is on its way to the next gesture: nothing to decide
            self._cur, self._next = self._next, None
        cur = self._cur
        # A press shorter than a frame, or made while another gesture is still being shown,
        # is still shown: the person decided to make that gesture.
        want = self._latched if self._latched is not None else self._intent
        if cur is None:  # the first frame: the hand comes into view with the idle pose
            self._schedule(tm.idle, t + self.stream.approach)
            return
        if want == cur.gesture:
            self._latched = None
        step = 1.0 / self.fps
        minimum = tm.min_idle_s if cur.gesture == tm.idle else tm.min_shown_s
        if want != cur.gesture and t >= cur.start + minimum:
            # let go now; the next gesture is formed change_s later
            self._cur = self.stream.set_end(cur, max(t, cur.start + step))
            self._schedule(want, t + tm.change_s)
            self._latched = None
        elif cur.end <= t + step:
            self._cur = self.stream.set_end(cur, t + 2 * step)

    def channel_delay_s(self) -> float:
        """How much later than the teacher's intention its feedback reaches the bus (s): the
        hand's change to the gesture plus the frames the recogniser's hold decoder waits for."""
        return channel_delay_s(self.recognizer.model, self.fps, self.timing)

    def credit_window(self, low: float = 0.2, high: float = 0.8) -> tuple[float, float]:
        """The learner's uniform credit window for this channel (`gesture_credit_window`)."""
        return gesture_credit_window(self.recognizer.model, self.fps, self.timing, low, high)

    def advance(self, until: float, publisher=None) -> None:
        """Show and recognise every frame up to ``until``; publish its feedback if a publisher
        is given (None: the reset between episodes)."""
        fps = self.fps
        while True:
            t = self._i / fps
            if t > until:
                return
            self._plan(t)
            # CPU time of this thread: what the work costs, whatever else the machine runs
            t0 = time.thread_time()
            frame = self.stream.frame(t)
            t1 = time.thread_time()
            if self.recorder is not None:
                self.recorder.write(t, frame)
            t2 = time.thread_time()
            events = (publisher.process(frame, t) if publisher is not None
                      else self.recognizer.process(frame, t))
            t3 = time.thread_time()
            for ev in events:
                self.events[ev.gesture] = self.events.get(ev.gesture, 0) + 1
            self.render_s += t1 - t0
            self.recognise_s += t3 - t2
            self.frames += 1
            self._i += 1

    def intend(self, gesture: str) -> None:
        """What the teacher means from now on (a gesture name; the idle pose for nothing)."""
        self._intent = gesture
        if gesture != self.timing.idle:
            self._latched = gesture

    def close(self) -> None:
        """Finish the recording, if any."""
        if self.recorder is not None:
            self.recorder.close()

    def stats(self) -> dict:
        """Frames, seconds shown, cost per simulated second, gestures shown and recognised."""
        seconds = self.frames / self.fps
        return {
            "frames": self.frames,
            "seconds": seconds,
            "render_s_per_s": self.render_s / seconds if seconds else None,
            "recognise_s_per_s": self.recognise_s / seconds if seconds else None,
            "shown": dict(self.shown),
            "recognised": dict(self.events),
        }


class CameraChannel:
    """`FeedbackChannel` of one episode: the teacher's signal through the studio's pixels."""

    def __init__(self, studio: CameraStudio, publisher: GestureFeedbackPublisher):
        self.studio = studio
        self.publisher = publisher
        self._started = False
        self._closed = False

    def send(self, t: float, signal) -> None:
        """The teacher means ``signal`` from ``t``: show frames up to ``t + dt`` and publish what
        the recogniser sees (frames up to ``t`` of the episode's first step are the reset)."""
        if self._closed:
            raise RuntimeError("CameraChannel.send called after close().")
        studio = self.studio
        if not self._started:
            studio.advance(t, None)
            self._started = True
        studio.intend(signal_gesture(signal, studio.timing.idle))
        studio.advance(t + studio.dt, self.publisher)

    def close(self) -> None:
        """End of the episode: the teacher stops meaning anything (the hand goes back to idle),
        and a gesture decided on but not yet begun is not begun (the episode it was for is
        over)."""
        self.studio.intend(self.studio.timing.idle)
        self.studio._latched = None
        self._closed = True
