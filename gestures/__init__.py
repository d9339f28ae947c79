"""handcoach.gestures: frames -> gesture events (ROI, Kalman tracking, LBP, SVMs, decoder).

Stages (each usable alone): `MotionROI`, `ColourEdgeROI` (roi), `HandTracker` (tracking),
`LBPTransformer` (descriptor), `GestureSVMs` (classifier), `HoldDecoder` (decoder).
`HandFinder` and `GestureRecognizer` (pipeline) compose them; `GestureFeedbackPublisher`
puts what the recogniser sees on a `handcoach.learning.feedback.FeedbackBus`.
"""
from .classifier import GestureSVMs
from .decoder import GESTURE_TO_FEEDBACK, GestureEvent, HoldDecoder
from .descriptor import LBPTransformer
from .evaluate import evaluate, match_segments
from .model_io import MODEL_FORMAT, MODEL_VERSION, GestureModel, load_model, save_model
from .pipeline import FrameResult, GestureRecognizer, HandFinder, HandObservation, RecognizerConfig, iter_capture
from .publisher import GestureFeedbackPublisher
from .roi import ColourEdgeROI, MotionROI, RoiResult, box_iou
from .tracking import HandTracker
from .train import TrainConfig, collect_windows, train_model

__all__ = [
    "MotionROI",
    "ColourEdgeROI",
    "RoiResult",
    "box_iou",
    "HandTracker",
    "LBPTransformer",
    "GestureSVMs",
    "HoldDecoder",
    "GestureEvent",
    "GESTURE_TO_FEEDBACK",
    "RecognizerConfig",
    "HandFinder",
    "HandObservation",
    "GestureRecognizer",
    "FrameResult",
    "iter_capture",
    "GestureFeedbackPublisher",
    "GestureModel",
    "save_model",
    "load_model",
    "MODEL_FORMAT",
    "MODEL_VERSION",
    "TrainConfig",
    "collect_windows",
    "train_model",
    "evaluate",
    "match_segments",
]
