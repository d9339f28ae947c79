"""From gestures to the feedback bus: `GestureFeedbackPublisher`.

DESIGN.md's feedback bus: a held *correction* (positive/negative) is feedback at every frame
while it is held — one `Feedback` per frame, like a held arrow key; a held *evaluation*
(reward/punishment) counts once, at the start of the hold; neutral (and nothing) is no feedback.
"""
from __future__ import annotations

from handcoach.gestures.decoder import GESTURE_TO_FEEDBACK
from handcoach.learning.feedback import Feedback, FeedbackBus

__all__ = ["GestureFeedbackPublisher"]


class GestureFeedbackPublisher:
    """Feed frames to a recogniser and publish what it sees on a bus.

    Parameters
    ----------
    recognizer : GestureRecognizer
    bus : FeedbackBus
    source : str, default="gestures"
        The ``source`` field of the published events.

    Examples
    --------
    >>> pub = GestureFeedbackPublisher(GestureRecognizer(load_model("model")), bus)  # doctest: +SKIP
    >>> for t, frame in iter_capture(cv2.VideoCapture(0)):                           # doctest: +SKIP
    ...     pub.process(frame, t)
    """

    def __init__(self, recognizer, bus: FeedbackBus, source: str = "gestures"):
        if not hasattr(recognizer, "process") or not hasattr(recognizer, "current_hold"):
            raise TypeError(
                f"GestureFeedbackPublisher takes a GestureRecognizer. Got {type(recognizer).__name__} instead."
            )
        if not hasattr(bus, "publish"):
            raise TypeError(f"GestureFeedbackPublisher takes a FeedbackBus. Got {type(bus).__name__} instead.")
        self.recognizer = recognizer
        self.bus = bus
        self.source = source
        self.published = 0

    def process(self, frame, t: float):
        """Process one frame at time ``t``; publish its feedback; return the hold starts (events)."""
        events = self.recognizer.process(frame, t)
        for fb in self.feedback_for(events, t):
            self.bus.publish(fb)
            self.published += 1
        return events

    def feedback_for(self, events, t: float) -> list[Feedback]:
        """The `Feedback` this frame means, given its hold-start ``events`` and the current hold."""
        out = []
        for ev in events:
            meaning = GESTURE_TO_FEEDBACK.get(ev.gesture)
            if meaning is not None and meaning[0] == "evaluation":
                out.append(Feedback(t, meaning[0], meaning[1], self.source))
        hold = self.recognizer.current_hold
        if hold is not None:
            meaning = GESTURE_TO_FEEDBACK.get(hold[0])
            if meaning is not None and meaning[0] == "correction":
                out.append(Feedback(t, meaning[0], meaning[1], self.source))
        return out

    def close(self) -> None:
        """Nothing to release (the recogniser owns no device); for symmetry with channels."""
