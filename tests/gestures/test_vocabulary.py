import numpy as np
import pytest

from handcoach.datasets import list_clips
from handcoach.gestures import GestureRecognizer, gestures_for


def test_a_learners_feedback_kind_gives_its_gestures_and_neutral():
    assert gestures_for("correction") == ("positive", "negative", "neutral")
    assert gestures_for("evaluation") == ("reward", "punishment", "neutral")
    assert gestures_for(None) is None
    with pytest.raises(ValueError, match="'reward'"):
        gestures_for("reward")


def test_a_restricted_recogniser_reads_the_best_gesture_of_its_vocabulary(synth_clips, synth_model):
    full = GestureRecognizer(synth_model)
    only = GestureRecognizer(synth_model, vocabulary=("positive", "negative", "neutral"))
    clip = list_clips(synth_clips)[0]
    seen_outside = 0
    for i, t, frame in clip.frames():
        for _, _, window in full.finder(frame, t).tracks:
            label, score, s = full.classify(window)
            label2, score2, _ = only.classify(window)
            keep = [j for j, g in enumerate(full._gestures) if g in only.vocabulary]
            best = max(keep, key=lambda j: s[j])
            want = full._gestures[best] if s[best] >= full._threshold else "none"
            assert label2 == want and score2 == pytest.approx(s[best])
            seen_outside += label in ("reward", "punishment")
    assert seen_outside > 0  # the clip's evaluation gestures did exercise the restriction


def test_a_vocabulary_the_model_does_not_know_is_refused(synth_model):
    with pytest.raises(ValueError, match="'wave'"):
        GestureRecognizer(synth_model, vocabulary=("positive", "wave"))
    with pytest.raises(ValueError, match="vocabulary"):
        GestureRecognizer(synth_model, vocabulary=())


def test_a_restricted_recogniser_emits_only_its_gestures_on_a_clip(synth_clips, synth_model):
    clip = list_clips(synth_clips)[0]
    rec = GestureRecognizer(synth_model, vocabulary=("reward", "punishment", "neutral"))
    events = [ev.gesture for i, t, f in clip.frames() for ev in rec.process(f, t)]
    held = [s.gesture for s in clip.annotation.segments if s.gesture in rec.vocabulary]
    assert set(events) <= {"reward", "punishment", "neutral"}
    assert [g for g in events if g in held] and all(g in events for g in held)
