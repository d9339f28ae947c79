"""A teaching session whose teacher is in the pixels: frames -> recogniser -> bus, in lockstep.

`GestureSource` is a feedback source for ``handcoach.learning.Session`` (its ``source_factory``
hook): at each control step ``[t, t + dt)`` it runs the recogniser over every frame with a time
``<= t + dt`` that it has not seen yet and publishes what the recogniser saw, at the frames'
times, before the session takes the step's feedback. So a 30 fps video and a 50 Hz cart-pole
advance together on the video's clock (a frame between two steps is seen by the step it falls
in), and on a live camera the same rule holds on the wall clock.

Frames shown while the env is being reset (between episodes, at or before the next episode's
first step time ``t0``) still go through the recogniser — it needs every frame to keep its
background model and tracks — but their feedback is not published: no agent is acting then.
The recogniser is never reset between episodes: one person, one stream.
"""
from __future__ import annotations

from collections import Counter

from handcoach.gestures.publisher import GestureFeedbackPublisher

__all__ = ["GestureSource"]


class GestureSource:
    """Feedback from frames (a video file or a live capture) through the recogniser.

    Parameters
    ----------
    frames : VideoFrames or CaptureFrames
        Anything with ``frames_until(t) -> [(t, frame), ...]`` raising ``FramesEnded``.
    recognizer : GestureRecognizer
    bus : FeedbackBus
    dt : float
        The env's control period (s).
    source : str
        The ``source`` field of the published events.
    progress : tqdm bar, optional
        Advanced by one per frame; its postfix shows the episode.
    """

    def __init__(self, frames, recognizer, bus, dt: float, source: str = "gestures", progress=None):
        if not dt > 0:
            raise ValueError(f"The 'dt' parameter of GestureSource must be > 0. Got {dt!r} instead.")
        self.frames = frames
        self.recognizer = recognizer
        self.publisher = GestureFeedbackPublisher(recognizer, bus, source=source)
        self.dt = float(dt)
        self.progress = progress
        self.n_frames = 0
        self.holds = Counter()      # hold starts seen, by gesture
        self.episode = 0

    def _feed(self, until: float, publish: bool) -> None:
        batch = self.frames.frames_until(until)
        if publish:
            process = self.publisher.process
        else:
            process = self.recognizer.process
        for t, frame in batch:
            for ev in process(frame, t):
                self.holds[ev.gesture] += 1
        self.n_frames += len(batch)
        if self.progress is not None and batch:
            self.progress.update(len(batch))

    def start_episode(self, episode, seeds, t0) -> None:
        self.episode = episode
        if self.progress is not None:
            self.progress.set_postfix_str(f"episode {episode}", refresh=False)
        self._feed(t0, publish=False)

    def step(self, t, obs, action) -> None:
        self._feed(t + self.dt, publish=True)

    def end_episode(self) -> None:
        pass
