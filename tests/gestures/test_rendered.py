"""The whole chain on the shared rendered clips (tests/conftest.py): a real hand, an arm, a
person and other movers in the room."""
import numpy as np

from handcoach.datasets import list_clips
from handcoach.gestures import HandFinder, TrainConfig, box_iou, evaluate, train_model


def test_the_hand_is_among_the_tracked_candidates_on_most_held_frames(synthetic_clips_small_dir):
    hits = []
    for clip in list_clips(synthetic_clips_small_dir):
        ann = clip.annotation
        boxes = {b.frame: b.as_xywh() for b in ann.boxes}
        finder = HandFinder()
        for i, t, frame in clip.frames():
            obs = finder(frame, t)
            if ann.gesture_at(i) is not None and i in boxes:
                hits.append(max((box_iou(b, boxes[i]) for _, b, _ in obs.tracks), default=0.0) > 0)
    assert len(hits) > 50
    assert np.mean(hits) > 0.7


def test_training_and_evaluating_on_rendered_clips_runs_the_whole_chain(synthetic_clips_small_dir, tmp_path):
    clips = list_clips(synthetic_clips_small_dir)
    logged = []
    model = train_model(clips, TrainConfig(C_grid=(0.03,), threshold_grid=(0.0,), n_splits=2),
                        progress=False, log=logged.append)
    assert any("cross-validation (2 folds grouped by clip)" in line for line in logged)
    assert set(model.classifier.gestures_) == {"positive", "negative", "reward", "punishment", "neutral"}
    report = evaluate(model, clips, tmp_path / "r", progress=False, log=lambda *a: None)
    assert report["segments"] == 10 and report["clips"] == 6
    # on its own training clips the recogniser must find most holds
    assert report["mean_detection_rate"] >= 0.5
    assert report["roi_iou_mean"] > 0.1 and report["iou_frames"] > 0
