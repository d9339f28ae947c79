"""The renders themselves: boxes from the mask, segments = frames drawn in the pose, seeds."""
import cv2
import numpy as np
import pytest

from handcoach.datasets import (
    GESTURES,
    Appearance,
    GestureStream,
    list_clips,
    render_clip,
    render_clips,
)
from handcoach.datasets.sprites import blend_poses, pose_joints


@pytest.fixture(scope="module")
def stream():
    s = GestureStream(seed=4, size=(160, 120), fps=30.0)
    s.show("positive", 0.6, 0.8)
    s.show("reward", 1.8, 0.6)       # a direct transition (gap 0.4 s < max_gap)
    s.show("neutral", 4.4, 0.5)      # the hand leaves and comes back first
    return s


def _times(fps=30.0, end=5.5):
    return [i / fps for i in range(int(end * fps))]


def test_box_is_the_bounding_box_of_the_rendered_hand_mask(stream):
    seen = 0
    for t in _times():
        out = stream.render(t, mask=True)
        if out.box is None:
            assert cv2.countNonZero(out.mask) < 4
            continue
        seen += 1
        assert cv2.boundingRect(out.mask) == out.box
    assert seen > 40


def test_held_frames_and_only_those_are_drawn_in_the_gesture_pose(stream):
    for t in _times():
        out = stream.render(t)
        held = stream.gesture_at(t)
        if held is not None:
            assert out.pose == held and out.gesture == held
        else:
            assert out.pose not in GESTURES and out.gesture is None


@pytest.mark.parametrize("gesture", GESTURES)
def test_a_gesture_repeated_straight_on_relaxes_the_hand_in_between(gesture):
    # Halfway between a pose and itself is the pose: the hand would go on showing the gesture
    # between two holds, and the clip would annotate two segments where its pixels hold one.
    s = GestureStream(seed=3, size=(96, 72), scene=False, effects=False)
    s.show(gesture, 0.6, 0.5)
    s.show(gesture, 1.5, 0.5)  # a direct transition (gap 0.4 s < max_gap)
    relaxed = pose_joints("relaxed", s.appearance.style)
    held = pose_joints(gesture, s.appearance.style)
    gap = [t for t in _times(end=2.2) if 1.1 < t < 1.5]
    assert gap
    for t in gap:
        out = s.render(t)
        assert out.pose == ("via", gesture, gesture) and out.gesture is None
        assert pose_joints(out.pose, s.appearance.style) == relaxed != held
    # between two different gestures it stays the halfway pose, taken towards relaxed
    other = "reward" if gesture != "reward" else "positive"
    assert pose_joints(("via", gesture, other)) == blend_poses(
        blend_poses(pose_joints(gesture), pose_joints(other), 0.5), pose_joints("relaxed"), 0.4)


def test_hand_is_fully_in_view_while_held_and_absent_far_from_holds(stream):
    w, h = stream.size
    for t in _times():
        out = stream.render(t)
        if stream.gesture_at(t) is not None:
            x, y, bw, bh = out.box
            assert x > 0 and y > 0 and x + bw < w and y + bh < h
    for t in (0.0, 3.3, 5.4):  # before the first approach, between leaving and returning
        assert stream.render(t).box is None and stream.render(t).pose is None


def test_frames_are_a_pure_function_of_time(stream):
    fresh = GestureStream(seed=4, size=(160, 120), fps=30.0)
    fresh.show("positive", 0.6, 0.8)
    fresh.show("reward", 1.8, 0.6)
    fresh.show("neutral", 4.4, 0.5)
    for t in (2.0, 1.0, 4.6, 1.0):  # any order, cached sprites or not
        np.testing.assert_array_equal(fresh.frame(t), stream.frame(t))


def test_show_refuses_unknown_gestures_and_overlaps(stream):
    with pytest.raises(ValueError, match="Unknown gesture 'thumbs-up'"):
        stream.show("thumbs-up", 10.0, 1.0)
    with pytest.raises(ValueError, match="overlaps the positive hold"):
        stream.show("negative", 1.0, 1.0)
    with pytest.raises(ValueError, match="duration"):
        stream.show("negative", 10.0, 0.0)


def test_stream_without_scene_or_effects_draws_the_hand_on_plain_grey():
    s = GestureStream(seed=1, size=(96, 72), scene=False, effects=False)
    assert (s.frame(0.0) == 128).all()
    s.show("punishment", 1.0, 1.0)
    out = s.render(1.5, mask=True)
    assert out.box is not None and (out.image[out.mask > 0] != 128).any()


def test_same_seed_writes_the_same_bytes_and_another_seed_does_not(tmp_path):
    kw = dict(size=(96, 72), gestures=["negative"], hold=(0.5, 0.6))
    a = render_clip(tmp_path / "a.mkv", 3, **kw)
    b = render_clip(tmp_path / "b.mkv", 3, **kw)
    c = render_clip(tmp_path / "c.mkv", 4, **kw)
    assert (tmp_path / "a.mkv").read_bytes() == (tmp_path / "b.mkv").read_bytes()
    assert (tmp_path / "a.json").read_bytes() == (tmp_path / "b.json").read_bytes()
    assert (tmp_path / "a.mkv").read_bytes() != (tmp_path / "c.mkv").read_bytes()
    assert a.annotation.segments[0].gesture == "negative" and c.n_frames > 0


def test_clip_boxes_cover_every_held_frame_and_lie_in_the_frame(synthetic_clips):
    for clip in synthetic_clips:
        ann = clip.annotation
        boxed = {b.frame for b in ann.boxes}
        for seg in ann.segments:
            assert set(range(seg.start, seg.end)) <= boxed, clip.path
        if ann.meta["no_hand"]:
            assert not ann.segments and not ann.boxes


def test_fixture_set_holds_every_gesture_twice(synthetic_clips):
    counts = {g: 0 for g in GESTURES}
    for clip in synthetic_clips:
        for seg in clip.annotation.segments:
            counts[seg.gesture] += 1
            assert 15 <= len(seg) <= 31  # 0.5-1.0 s at 30 fps
    assert counts == {g: 2 for g in GESTURES}
    assert len(synthetic_clips) == 6


def test_written_boxes_hug_the_pixels_the_hand_changed(synthetic_clips):
    # the same subject, room and camera without the hand: only hand and arm pixels differ
    clip = synthetic_clips[0]
    empty = GestureStream(seed=clip.annotation.meta["seed"], size=clip.frame_size)
    frames = clip.read()
    for seg in clip.annotation.segments:
        i = (seg.start + seg.end) // 2
        x, y, w, h = clip.annotation.box_at(i).as_xywh()
        changed = (frames[i] != empty.frame(i / clip.fps)).any(2)
        box = changed[y:y + h, x:x + w]
        assert box.mean() > 0.3
        # tight: hand pixels on every edge of the box (anti-aliased edges within a pixel)
        for edge in (box[:2].any(), box[-2:].any(), box[:, :2].any(), box[:, -2:].any()):
            assert edge


def test_render_clips_covers_every_gesture_and_places_no_hand_clips(tmp_path):
    clips = render_clips(tmp_path, 2, seed=1, no_hand=1, size=(64, 48), progress=False)
    assert len(list_clips(tmp_path)) == 2
    with_hand = [c for c in clips if c.annotation.segments]
    assert len(with_hand) == 1
    assert {s.gesture for s in with_hand[0].annotation.segments} == set(GESTURES)


def test_render_clips_refuses_bad_counts(tmp_path):
    with pytest.raises(ValueError, match="'no_hand' parameter must be an integer in 0..2"):
        render_clips(tmp_path, 2, no_hand=3)
    with pytest.raises(ValueError, match="'clips' parameter must be an integer >= 1"):
        render_clips(tmp_path, 0)


def test_appearances_span_the_skin_tones_and_both_hands():
    apps = [Appearance.sample(np.random.default_rng(i)) for i in range(200)]
    tones = [a.tone_index for a in apps]
    assert min(tones) < 1 and max(tones) > 8
    assert any(a.left for a in apps) and not all(a.left for a in apps)
    assert any(a.sleeve is None for a in apps) and any(a.sleeve is not None for a in apps)
    light = Appearance.sample(np.random.default_rng(0), tone=0).skin
    dark = Appearance.sample(np.random.default_rng(0), tone=9).skin
    assert sum(light) > 2 * sum(dark)


def test_set_end_extends_or_cuts_a_hold_and_refuses_overlaps():
    s = GestureStream(seed=2, size=(96, 72), scene=False, effects=False)
    a = s.show("positive", 1.0, 0.5)
    s.show("neutral", 3.0, 0.5)
    a2 = s.set_end(a, 2.0)
    assert a2.end == 2.0 and s.gesture_at(1.9) == "positive" and s.holds[0] is a2
    with pytest.raises(ValueError, match="would overlap the neutral hold"):
        s.set_end(a2, 3.5)
    with pytest.raises(ValueError, match="not scheduled"):
        s.set_end(a, 1.2)  # the old object was replaced
    with pytest.raises(ValueError, match="must be after the hold's start"):
        s.set_end(a2, 0.5)


@pytest.mark.parametrize("gesture,up", [("positive", True), ("negative", False),
                                        ("reward", True), ("punishment", False),
                                        ("neutral", True)])
def test_each_gesture_is_shown_the_right_way_up(gesture, up):
    # index (positive/negative), thumb (reward/punishment) or middle finger (neutral) points
    # up or down in the frame, whatever the subject, view or handedness
    for seed in range(4):
        s = GestureStream(seed=seed, size=(96, 72), scene=False, effects=False)
        hold = s.show(gesture, 1.0, 0.5)
        sprite = s.sprites.get(gesture, hold.view)
        direction = (sprite.key_angle + hold.angle + 180.0) % 360.0 - 180.0
        assert abs(direction - (90.0 if up else -90.0)) < 50.0, (seed, direction)
