import pytest

from handcoach.gestures import GestureEvent, HoldDecoder


def _feed(dec, labels, fps=10.0):
    return [ev for i, g in enumerate(labels) if (ev := dec.update(i / fps, g, 1.0 + i)) is not None]


def test_a_hold_starts_after_k_consecutive_frames_with_the_mean_score():
    events = _feed(HoldDecoder(k=3), ["none", "reward", "reward", "reward", "reward"])
    assert events == [GestureEvent(t=0.3, gesture="reward", score=(2 + 3 + 4) / 3, frame=3)]


def test_fewer_than_k_frames_start_nothing():
    assert _feed(HoldDecoder(k=3), ["positive", "positive", "none", "positive", "positive"]) == []


def test_a_short_glitch_inside_a_hold_does_not_split_it():
    dec = HoldDecoder(k=2, release=3)
    events = _feed(dec, ["neutral"] * 4 + ["none", "none"] + ["neutral"] * 4)
    assert [e.gesture for e in events] == ["neutral"]


def test_the_hold_ends_after_release_frames_and_a_new_one_can_start():
    dec = HoldDecoder(k=2, release=2)
    events = _feed(dec, ["negative"] * 3 + ["none"] * 2 + ["negative"] * 2)
    assert [(e.gesture, e.frame) for e in events] == [("negative", 1), ("negative", 6)]


def test_another_gesture_seen_steadily_switches_the_hold():
    dec = HoldDecoder(k=2, release=5)
    events = _feed(dec, ["reward"] * 3 + ["punishment"] * 2)
    assert [(e.gesture, e.frame) for e in events] == [("reward", 1), ("punishment", 4)]
    assert dec.current_hold == ("punishment", 0.4)


def test_current_hold_is_none_without_a_hold():
    dec = HoldDecoder()
    _feed(dec, ["none"] * 5)
    assert dec.current_hold is None


def test_k_must_be_positive():
    with pytest.raises(ValueError, match="'k' parameter of HoldDecoder"):
        HoldDecoder(k=0)
