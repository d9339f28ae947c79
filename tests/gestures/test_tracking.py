import pytest

from handcoach.gestures import HandTracker


def _run(tracker, boxes, fps=30.0):
    return [tracker.update(b, i / fps) for i, b in enumerate(boxes)]


def test_a_new_track_is_reported_after_min_hits_measurements():
    out = _run(HandTracker(min_hits=2), [(10, 10, 20, 20), (10, 10, 20, 20)])
    assert out[0] is None
    assert out[1] == pytest.approx((10, 10, 20, 20))


def test_a_still_box_is_tracked_exactly():
    out = _run(HandTracker(), [(40, 30, 20, 30)] * 10)
    assert out[-1] == pytest.approx((40, 30, 20, 30))


def test_a_box_moving_at_constant_speed_is_followed_within_a_pixel():
    boxes = [(10 + 3 * i, 20, 20, 30) for i in range(20)]
    out = _run(HandTracker(), boxes)
    x, y, w, h = out[-1]
    assert abs(x - boxes[-1][0]) < 1.0 and abs(y - 20) < 1.0


def test_the_track_coasts_through_max_missed_frames_and_is_then_dropped():
    tr = HandTracker(max_missed=3)
    out = _run(tr, [(40, 30, 20, 30)] * 5 + [None] * 4)
    assert all(b is not None for b in out[5:8])       # three missing frames: still tracked
    assert out[7] == pytest.approx((40, 30, 20, 30), abs=0.5)
    assert out[8] is None and not tr.active           # the fourth: dropped


def test_a_far_away_measurement_restarts_the_track_on_it():
    tr = HandTracker(min_hits=1)
    _run(tr, [(10, 10, 20, 20)] * 5)
    assert tr.update((120, 80, 20, 20), 5 / 30) == pytest.approx((120, 80, 20, 20))


def test_measurements_are_column_vectors_for_filterpy_2():
    tr = HandTracker()
    _run(tr, [(10, 10, 20, 20)] * 3)
    assert tr._kf.x.shape == (8, 1) and tr._kf.z.shape == (4, 1)


def test_bad_parameters_are_named():
    with pytest.raises(ValueError, match="'max_missed' parameter of HandTracker"):
        HandTracker(max_missed=-1)


def test_a_second_measurement_pulls_the_box_towards_it_without_a_time_step():
    tr = HandTracker()
    _run(tr, [(40, 30, 20, 30)] * 5)
    before, hits, t = tr.box, tr.hits, tr._t
    tr.correct((50, 30, 20, 30))
    x = tr.box[0]
    assert before[0] < x < 50                      # between the two measurements
    assert (tr.hits, tr._t) == (hits, t)           # the same frame: no step, no hit
    assert tr.update((50, 30, 20, 30), 5 / 30)[0] > x  # and the next frame goes on from there


def test_a_second_measurement_without_a_track_does_nothing():
    tr = HandTracker()
    tr.correct((10, 10, 20, 20))
    assert tr.box is None and not tr.active
