"""handcoach.learning: feedback bus, features, COACH and baselines, simulated teachers, sessions."""
from .base import LEARNERS, Learner, LearnerFileError, load_learner, make_learner
from .actamer import ACTAMER
from .coach import COACH
from .credit import CreditAssigner, GammaDelay, UniformDelay
from .features import RBFFeatures, cartpole_features, dribble_features
from .sarsa import SARSALambda
from .tamer import TAMER
from .experiments import COLUMNS, DESIGNS, ChannelSpec, Design, ExperimentError, PlannedSession, plan_table1, run_sessions
from .table1 import PAPER_TABLE1, run_table1, write_table1
from .metrics import average_performance, episodes_to_convergence, episodes_to_threshold, first_episode_reaching
from .plots import plot_curve
from .session import (
    ENVS,
    EpisodeStats,
    FeedbackSource,
    NoSource,
    Session,
    SessionConfig,
    SessionResult,
    SessionResumeError,
    TeacherSource,
    keyboard_channel,
    load_session_config,
    run_episode,
    run_session,
)
from .session_io import SessionFolder
from .teachers import SimulatedTeacher, Traits, subject_traits
from .feedback import (
    FEEDBACK_KINDS,
    Feedback,
    FeedbackBus,
    FeedbackChannel,
    KeyboardChannel,
    Signal,
)
from .live import EpisodeWatch, LiveClock, SessionStopped, StoppedResult, check_teachable, run_until_stopped
from .replay import ReplayReport, ReplaySource, read_events, replay_session
from .keyboard_ui import KeyboardSource, KeyHold, TerminalKeys, TerminalView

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
    "COLUMNS",
    "DESIGNS",
    "ChannelSpec",
    "Design",
    "ExperimentError",
    "PlannedSession",
    "plan_table1",
    "run_sessions",
    "PAPER_TABLE1",
    "run_table1",
    "write_table1",
    "average_performance",
    "episodes_to_convergence",
    "episodes_to_threshold",
    "first_episode_reaching",
    "plot_curve",
    "ENVS",
    "EpisodeStats",
    "FeedbackSource",
    "NoSource",
    "Session",
    "SessionConfig",
    "SessionFolder",
    "SessionResult",
    "SessionResumeError",
    "TeacherSource",
    "keyboard_channel",
    "load_session_config",
    "run_episode",
    "run_session",
    "SimulatedTeacher",
    "Traits",
    "subject_traits",
    "EpisodeWatch",
    "LiveClock",
    "SessionStopped",
    "StoppedResult",
    "check_teachable",
    "run_until_stopped",
    "ReplayReport",
    "ReplaySource",
    "read_events",
    "replay_session",
    "KeyboardSource",
    "KeyHold",
    "TerminalKeys",
    "TerminalView",
]
