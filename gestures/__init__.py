"""handcoach.gestures: frames -> gesture events (ROI, Kalman tracking, LBP, SVMs, decoder).

Stages (each usable alone): `MotionROI`, `ColourEdgeROI`, `SkinBox`, `SkinHistogram` (roi), `HandTracker`
(tracking), `LBPTransformer` (descriptor), `GestureSVMs` (classifier), `HoldDecoder` and
`TrackHolds` (decoder).
`HandFinder` and `GestureRecognizer` (pipeline) compose them; `GestureFeedbackPublisher`
puts what the recogniser sees on a `handcoach.learning.feedback.FeedbackBus`.
`record_clip` (recording) and `Annotator` (annotate) make annotated clips of a person's own
hands: guided recording with holds found where the hand was held still (holds), and a
key-driven annotation editor.
"""
from .annotate import Annotator, TrackerBoxes, parse_keys
from .classifier import GestureSVMs
from .decoder import GESTURE_TO_FEEDBACK, GestureEvent, HoldDecoder, ScoreSmoother, TrackHolds, gestures_for
from .descriptor import LBPTransformer
from .evaluate import evaluate, match_segments
from .holds import HeldSegment, StillnessConfig, StillnessMeter, tighten
from .model_io import (BUILTIN, MODEL_FORMAT, MODEL_VERSION, GestureModel, builtin_models, load_model, model_file,
                       save_model)
from .pipeline import FrameResult, GestureRecognizer, HandFinder, HandObservation, RecognizerConfig, iter_capture
from .publisher import GestureFeedbackPublisher
from .recording import (Prompt, ScheduleConfig, open_camera, phase_at, prompt_schedule,
                        record_clip)
from .roi import ColourEdgeROI, MotionROI, RoiResult, SkinBox, SkinHistogram, box_iou
from .tracking import HandTracker
from .train import TrainConfig, collect_windows, train_model

__all__ = [
    # guided recording and annotation (record-clips, annotate)
    "ScheduleConfig",
    "Prompt",
    "prompt_schedule",
    "phase_at",
    "open_camera",
    "record_clip",
    "StillnessConfig",
    "StillnessMeter",
    "HeldSegment",
    "tighten",
    "Annotator",
    "TrackerBoxes",
    "parse_keys",
    "MotionROI",
    "ColourEdgeROI",
    "SkinBox",
    "SkinHistogram",
    "RoiResult",
    "box_iou",
    "HandTracker",
    "LBPTransformer",
    "GestureSVMs",
    "HoldDecoder",
    "ScoreSmoother",
    "TrackHolds",
    "GestureEvent",
    "GESTURE_TO_FEEDBACK",
    "gestures_for",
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
    "model_file",
    "builtin_models",
    "BUILTIN",
    "MODEL_FORMAT",
    "MODEL_VERSION",
    "TrainConfig",
    "collect_windows",
    "train_model",
    "evaluate",
    "match_segments",
]
