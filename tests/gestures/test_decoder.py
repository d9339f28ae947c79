import pytest

from handcoach.gestures import GestureEvent, HoldDecoder, TrackHolds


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


def _feed_tracks(holds, frames, fps=10.0):
    """frames: per frame a list of (track_id, label); every score is 1."""
    out = []
    for i, obs in enumerate(frames):
        ev = holds.update(i / fps, [(tid, g, 1.0) for tid, g in obs])
        if ev is not None:
            out.append((ev.gesture, ev.frame))
    return out


def test_another_mover_scoring_higher_does_not_break_the_hands_run():
    # the best-track decoder would see reward, punishment, reward, ...: never 3 in a row
    frames = [[(0, "reward"), (1, "punishment" if i % 2 else "none")] for i in range(4)]
    assert _feed_tracks(TrackHolds(k=3), frames) == [("reward", 2)]


def test_one_gesture_held_on_two_tracks_is_one_event():
    frames = [[(0, "neutral")]] * 3 + [[(0, "neutral"), (1, "neutral")]] * 3
    holds = TrackHolds(k=2)
    assert _feed_tracks(holds, frames) == [("neutral", 1)]
    assert holds.current_hold == ("neutral", 0.1)   # the hold that was announced
    holds.update(0.6, [(1, "neutral", 1.0)])       # track 0 gone: track 1 still holds it
    assert holds.current_hold == ("neutral", 0.4)


def test_a_track_that_is_dropped_ends_its_hold():
    holds = TrackHolds(k=2)
    assert _feed_tracks(holds, [[(3, "negative")]] * 2 + [[]] + [[(3, "negative")]] * 2) == [
        ("negative", 1), ("negative", 4)]
    holds.update(0.5, [(4, "none", 0.0)])
    assert holds.current_hold is None


def test_track_holds_checks_its_parameters():
    with pytest.raises(ValueError, match="'k' parameter of HoldDecoder"):
        TrackHolds(k=0)


def _feed_scores(dec, frames, fps=10.0):
    """frames: (named gesture, score) per frame, for a steady decoder."""
    return [ev for i, (g, s) in enumerate(frames) if (ev := dec.update(i / fps, g, s)) is not None]


def test_steady_holds_a_gesture_whose_scores_hover_about_the_threshold():
    # every other frame below 0.5: never k frames above it in a row, but a mean above it
    frames = [("positive", 0.7 if i % 2 else 0.4) for i in range(8)]
    assert _feed_scores(HoldDecoder(k=4, steady=False), [(g if s >= 0.5 else "none", s) for g, s in frames]) == []
    events = _feed_scores(HoldDecoder(k=4, steady=True, threshold=0.5), frames)
    assert [(e.gesture, e.frame) for e in events] == [("positive", 3)]
    assert events[0].score == pytest.approx(0.55)


def test_steady_needs_k_frames_of_one_name_and_a_mean_at_the_threshold():
    dec = HoldDecoder(k=3, steady=True, threshold=0.5)
    # high scores but the name flickers: no hold
    assert _feed_scores(dec, [("reward", 2.0), ("punishment", 2.0)] * 3) == []
    # one name, mean below the threshold: no hold
    assert _feed_scores(HoldDecoder(k=3, steady=True, threshold=0.5), [("reward", 0.4)] * 6) == []
    # "none" is never held, whatever its score
    assert _feed_scores(HoldDecoder(k=3, steady=True, threshold=0.5), [("none", 3.0)] * 6) == []


def test_steady_hold_ends_when_the_mean_drops_for_release_frames():
    dec = HoldDecoder(k=2, release=2, steady=True, threshold=0.5)
    frames = [("neutral", 1.0)] * 3 + [("neutral", 0.0)] * 3 + [("neutral", 1.0)] * 2
    # frame 3's pair (1, 0) still reaches 0.5; frames 4 and 5 do not: the hold ends on 5, and
    # frame 6's pair (0, 1) starts the next
    assert [e.frame for e in _feed_scores(dec, frames)] == [1, 6]


def test_steady_tracks_decode_each_track_alone():
    holds = TrackHolds(k=3, steady=True, threshold=0.5)
    out = []
    for i in range(4):
        # the hand (track 0) hovers about the threshold; a mover (track 1) flickers
        obs = [(0, "reward", 0.6 if i % 2 else 0.45), (1, "positive" if i % 2 else "negative", 1.5)]
        ev = holds.update(i / 10, obs)
        if ev is not None:
            out.append((ev.gesture, ev.frame))
    assert out == [("reward", 2)]


def test_threshold_must_be_finite():
    with pytest.raises(ValueError, match="'threshold' parameter of HoldDecoder"):
        HoldDecoder(steady=True, threshold=float("nan"))
    with pytest.raises(ValueError, match="'steady' parameter of HoldDecoder"):
        TrackHolds(steady="yes")


def test_score_smoother_weights_the_last_scores_and_forgets_a_track_that_goes():
    import numpy as np

    from handcoach.gestures import ScoreSmoother

    sm = ScoreSmoother(alpha=0.75)
    a, b = np.array([8.0, -8.0]), np.array([0.0, 4.0])
    np.testing.assert_array_equal(sm.update({1: a})[1], a)  # a new track: its scores as they are
    np.testing.assert_allclose(sm.update({1: b})[1], 0.75 * a + 0.25 * b)
    assert set(sm.update({2: b})) == {2}
    np.testing.assert_array_equal(sm.update({1: b, 2: a})[1], b)  # track 1 came back: afresh
    sm.reset()
    np.testing.assert_array_equal(sm.update({2: b})[2], b)
    off = ScoreSmoother()
    scores = {1: a}
    assert off.update(scores) is scores and off.update({1: b})[1] is b
    for bad in (1.0, -0.1, float("nan"), True, "0.5"):
        with pytest.raises(ValueError, match="'alpha' parameter of ScoreSmoother must be a number in \\[0, 1\\)"):
            ScoreSmoother(alpha=bad)


def test_a_retimed_decoder_keeps_its_run_and_holds_after_the_new_k():
    dec = HoldDecoder(k=4, release=3)
    assert [dec.update(i / 10, "reward", 1.0) for i in range(2)] == [None, None]
    dec.retime(3, 2)  # two frames of the run seen already: the third starts the hold
    ev = dec.update(0.2, "reward", 1.0)
    assert ev is not None and ev.frame == 2 and dec.current_hold == ("reward", 0.2)
    with pytest.raises(ValueError, match="'k' parameter of HoldDecoder"):
        dec.retime(0, 2)


def test_track_holds_retime_every_track_and_the_tracks_to_come():
    holds = TrackHolds(k=4, release=3)
    holds.update(0.0, [(0, "reward", 1.0)])
    holds.retime(2, 1)
    assert holds.update(0.1, [(0, "reward", 1.0), (1, "none", 0.0)]) is not None  # track 0's run of 2
    assert holds.update(0.2, [(0, "reward", 1.0), (1, "positive", 1.0)]) is None
    assert holds.update(0.3, [(0, "reward", 1.0), (1, "positive", 1.0)]).gesture == "positive"  # a new track's k is 2


def test_other_tracks_hold_later_while_the_last_events_track_is_tracked():
    # the hand (track 0) holds reward; a mover (track 1) reads punishment from frame 3 on
    frames = [[(0, "reward")]] * 3 + [[(0, "reward"), (1, "punishment")]] * 5
    assert _feed_tracks(TrackHolds(k=2, other_k=4), frames) == [("reward", 1), ("punishment", 6)]
    assert _feed_tracks(TrackHolds(k=2), frames) == [("reward", 1), ("punishment", 4)]


def test_the_last_events_track_itself_and_every_track_once_it_is_gone_hold_after_k():
    holds = TrackHolds(k=2, release=1, other_k=5)
    frames = ([[(0, "reward"), (1, "none")]] * 2 + [[(0, "punishment"), (1, "none")]] * 2  # the hand switches
              + [[(1, "positive")]] * 2)                                                   # track 0 gone
    assert _feed_tracks(holds, frames) == [("reward", 1), ("punishment", 3), ("positive", 5)]


def test_other_k_must_be_a_whole_number_of_frames_at_least_k_and_not_steady():
    for bad in (1, 2.5, True, "6"):
        with pytest.raises(ValueError, match="'other_k' parameter of TrackHolds must be None or a whole number "
                                             "of frames >= k \\(2\\)"):
            TrackHolds(k=2, other_k=bad)
    with pytest.raises(ValueError, match="'other_k' parameter of TrackHolds needs steady=False"):
        TrackHolds(k=2, other_k=4, steady=True)
    with pytest.raises(ValueError, match="a steady decoder holds after its own k frames"):
        HoldDecoder(k=2, steady=True).update(0.0, "reward", 1.0, k=4)


def test_track_holds_retime_other_k_too():
    holds = TrackHolds(k=8, other_k=12)
    holds.retime(4, 2, 6)
    assert (holds.k, holds.release, holds.other_k) == (4, 2, 6)
    holds.retime(5, 3)  # None: kept
    assert (holds.k, holds.other_k) == (5, 6)
    for args in ((8, 3, 4), (8, 3)):  # below k, given or kept
        with pytest.raises(ValueError, match="'other_k' parameter of TrackHolds must be None or a whole number "
                                             r"of frames >= k \(8\)"):
            holds.retime(*args)
    assert (holds.k, holds.other_k) == (5, 6)  # a refused retime changes nothing
