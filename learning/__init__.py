"""handcoach.learning: feedback bus, features, COACH and baselines, simulated teachers, sessions."""
from .feedback import (
    FEEDBACK_KINDS,
    Feedback,
    FeedbackBus,
    FeedbackChannel,
    KeyboardChannel,
    Signal,
)

__all__: list[str] = [
    "FEEDBACK_KINDS",
    "Feedback",
    "FeedbackBus",
    "FeedbackChannel",
    "KeyboardChannel",
    "Signal",
]
