"""handcoach.learning: feedback bus, features, COACH and baselines, simulated teachers, sessions."""
from .base import LEARNERS, Learner, LearnerFileError, load_learner, make_learner
from .actamer import ACTAMER
from .coach import COACH
from .credit import CreditAssigner, GammaDelay, UniformDelay
from .features import RBFFeatures, cartpole_features, dribble_features
from .sarsa import SARSALambda
from .tamer import TAMER
from .feedback import (
    FEEDBACK_KINDS,
    Feedback,
    FeedbackBus,
    FeedbackChannel,
    KeyboardChannel,
    Signal,
)

__all__: list[str] = [
    "LEARNERS",
    "Learner",
    "LearnerFileError",
    "load_learner",
    "make_learner",
    "COACH",
    "TAMER",
    "ACTAMER",
    "SARSALambda",
    "RBFFeatures",
    "CreditAssigner",
    "GammaDelay",
    "UniformDelay",
    "cartpole_features",
    "dribble_features",
    "FEEDBACK_KINDS",
    "Feedback",
    "FeedbackBus",
    "FeedbackChannel",
    "KeyboardChannel",
    "Signal",
]
