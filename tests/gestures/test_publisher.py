import pytest

from handcoach.gestures import GestureEvent, GestureFeedbackPublisher
from handcoach.learning.feedback import FeedbackBus


class ScriptedRecognizer:
    """Stands in for GestureRecognizer: a fixed gesture per frame, holds after 1 frame."""

    def __init__(self, labels):
        self.labels = list(labels)
        self.current_hold = None

    def process(self, frame, t):
        g = self.labels.pop(0)
        if g is None:
            self.current_hold = None
            return []
        if self.current_hold is None or self.current_hold[0] != g:
            self.current_hold = (g, t)
            return [GestureEvent(t, g, 1.0)]
        return []


def _run(labels):
    bus = FeedbackBus()
    pub = GestureFeedbackPublisher(ScriptedRecognizer(labels), bus)
    for i in range(len(labels)):
        pub.process(None, i * 0.1)
    return [(round(fb.t, 3), fb.kind, fb.value, fb.source) for fb in bus.take(until=99)]


def test_a_held_correction_is_one_feedback_per_frame_while_held():
    assert _run([None, "positive", "positive", "positive", None]) == [
        (0.1, "correction", 1, "gestures"), (0.2, "correction", 1, "gestures"),
        (0.3, "correction", 1, "gestures")]


def test_an_evaluation_counts_once_at_the_start_of_its_hold():
    assert _run(["punishment"] * 4 + [None, "reward", "reward"]) == [
        (0.0, "evaluation", -1, "gestures"), (0.5, "evaluation", 1, "gestures")]


def test_neutral_publishes_nothing():
    assert _run(["neutral"] * 3) == []


def test_negative_is_a_decrease():
    assert _run(["negative"]) == [(0.0, "correction", -1, "gestures")]


def test_the_publisher_checks_what_it_is_given():
    with pytest.raises(TypeError, match="FeedbackBus"):
        GestureFeedbackPublisher(ScriptedRecognizer([]), bus=[])
