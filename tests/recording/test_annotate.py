import json

import pytest

from handcoach.datasets import Annotation, Box, ClipError, Segment, load_annotation
from handcoach.gestures.annotate import Annotator, parse_keys
from handcoach.gestures.annotate_ui import run_keys


def _press(annotator, keys):
    for key in parse_keys(keys):
        annotator.press(key)
    return annotator


def _segs(annotator):
    return [(s.start, s.end, s.gesture) for s in annotator.segments]


def _fixed_box(start, end):
    return (10, 20, 30, 40)


def test_a_gesture_key_starts_a_segment_and_e_ends_it_on_the_current_frame():
    a = _press(Annotator(100, 10.0, (160, 120), propose_box=_fixed_box), "right*5 1 right*9 e")
    assert _segs(a) == [(5, 15, "positive")]
    assert a.segments[0].box == (10, 20, 30, 40) and a.segments[0].box_source == "tracker"
    assert a.open is None and a.dirty


def test_a_gesture_key_while_a_segment_is_open_closes_it_and_starts_the_next():
    a = _press(Annotator(100, 10.0, (160, 120)), "2 right*10 4 right*5 e")
    assert _segs(a) == [(0, 10, "negative"), (10, 16, "punishment")]


def _two_segments():
    # positive 10..20 and reward 31..36 (frames, inclusive)
    return _press(Annotator(100, 10.0, (160, 120)), "right*10 1 right*10 e right*11 3 right*5 e")


def test_edits_that_would_overlap_are_refused_with_a_message_naming_the_segment():
    a = _two_segments()
    assert _segs(a) == [(10, 21, "positive"), (31, 37, "reward")]
    a.frame = 5
    _press(a, "5 right*27 e")  # neutral 5..32 would cover both
    assert a.message == ("neutral 5..32 would overlap segment 0 (positive 10..20); not changed.")
    assert a.open == ("neutral", 5) and _segs(a)[0] == (10, 21, "positive")
    _press(a, "x")
    a.frame = 33
    a.press("[")  # inside reward: its start back to 33 is fine
    a.frame = 15
    a.press("]")  # inside positive: its end to 15 (inclusive)
    assert _segs(a) == [(10, 16, "positive"), (33, 37, "reward")]
    a.frame = 40
    a.press("]")  # outside: the previous segment's (reward's) end to 40
    a.frame = 25
    a.press("[")  # outside: the next segment's (reward's) start to 25
    assert _segs(a) == [(10, 16, "positive"), (25, 41, "reward")]
    a.frame = 30
    a.press("]")  # inside reward: shrink its end to 30
    a.frame = 35
    a.press("]")  # outside again: reward grows back to 35
    a.frame = 12
    a.press("]")  # inside positive: end at 12
    assert _segs(a) == [(10, 13, "positive"), (25, 36, "reward")]


def test_edges_move_to_the_cursor_and_an_end_running_into_a_neighbour_is_refused():
    a = _two_segments()
    a.frame = 33
    a.press("[")
    a.frame = 25
    a.press("]")  # outside: positive's end to 25: fine
    assert _segs(a) == [(10, 26, "positive"), (33, 37, "reward")]
    a.frame = 20
    a.press("1")  # inside positive with the same gesture: nothing changes
    a.frame = 30
    a.press("]")  # positive's end to 30, still clear of reward
    a.frame = 32
    a.press("[")  # reward's start to 32
    assert _segs(a) == [(10, 31, "positive"), (32, 37, "reward")]
    a.frame = 5
    a.press("[")  # positive's start to 5
    a.frame = 40
    a.press("]")  # reward's end to 40
    assert _segs(a) == [(5, 31, "positive"), (32, 41, "reward")]
    a.frame = 31
    a.press("]")  # frame 31 is free: positive's end to 31 touches reward without overlapping
    assert _segs(a)[0] == (5, 32, "positive")
    a.frame = 3
    a.press("2")
    a.frame = 6
    a.press("e")  # negative 3..6 runs into positive 5..31
    assert a.message == "negative 3..6 would overlap segment 0 (positive 5..31); not changed."
    assert _segs(a) == [(5, 32, "positive"), (32, 41, "reward")]


def test_a_gesture_key_on_a_segment_relabels_it_and_x_deletes_and_u_undoes():
    a = _press(Annotator(100, 10.0, (160, 120)), "right*10 1 right*10 e")
    _press(a, "< 4")
    assert _segs(a) == [(10, 21, "punishment")]
    _press(a, "x")
    assert _segs(a) == []
    _press(a, "u")
    assert _segs(a) == [(10, 21, "punishment")]
    _press(a, "u u u")
    assert _segs(a) == [] and a.open is None
    assert a.message == "undone." or a.message == "nothing to undo."


def test_box_nudges_move_and_resize_the_segment_box_inside_the_frame():
    a = _press(Annotator(100, 10.0, (160, 120), propose_box=_fixed_box), "1 right*9 e")
    _press(a, "< l l i")
    assert a.segments[0].box == (14, 18, 30, 40) and a.segments[0].box_source == "user"
    _press(a, "J J J")  # 30 px left: clamped at the frame's edge
    assert a.segments[0].box[0] == 0
    _press(a, "+")
    assert a.segments[0].box == (0, 16, 33, 44)
    a.set_box((150, 100, 40, 40))
    assert a.segments[0].box == (120, 80, 40, 40)


def test_save_validates_keeps_the_previous_file_as_bak_and_writes_per_frame_boxes(tmp_path):
    path = tmp_path / "clip.json"
    old = Annotation(1, 10.0, (160, 120), (Segment(50, 60, "neutral"),),
                     tuple(Box(i, 1, 2, 3, 4) for i in range(50, 60)), {"subject": "bob"})
    path.write_text(json.dumps(old.to_dict()))
    original = path.read_text()
    a = Annotator(100, 10.0, (160, 120), load_annotation(path), propose_box=_fixed_box, path=path)
    assert a.segments[0].box == (1, 2, 3, 4) and a.segments[0].box_source == "file"
    _press(a, "right*5 2 right*4 e s")
    assert a.message.startswith(f"saved {path}") and not a.dirty
    assert (tmp_path / "clip.json.bak").read_text() == original
    saved = load_annotation(path)
    assert [(s.start, s.end, s.gesture) for s in saved.segments] == [(5, 10, "negative"),
                                                                       (50, 60, "neutral")]
    assert [b.frame for b in saved.boxes] == list(range(5, 10)) + list(range(50, 60))
    assert saved.box_at(7) == Box(7, 10, 20, 30, 40) and saved.box_at(55) == Box(55, 1, 2, 3, 4)
    assert saved.meta["subject"] == "bob" and saved.meta["annotated_by"] == "handcoach annotate"
    _press(a, "right*45 x s")  # a second save: the .bak still holds the file from before
    assert (tmp_path / "clip.json.bak").read_text() == original
    assert len(load_annotation(path).segments) == 1


def test_an_open_segment_blocks_saving_and_quit_asks_twice_with_unsaved_changes(tmp_path):
    path = tmp_path / "clip.json"
    a = _press(Annotator(100, 10.0, (160, 120), path=path), "3 right*3 s")
    assert "still open: end it (e) or cancel it (x)" in a.message and not path.exists()
    _press(a, "q")
    assert not a.done and "unsaved changes" in a.message
    _press(a, "q")
    assert a.done and a.discarded


def test_run_keys_reports_messages_and_unsaved_changes(capsys):
    a = Annotator(20, 10.0, (160, 120))
    run_keys(a, parse_keys("1 right*3 e"))
    out = capsys.readouterr().out
    assert "positive starts at 0; e ends it." in out and "added positive 0..3." in out
    assert "the keys ended with unsaved changes (add s to save them)." in out


def test_parse_keys_reads_names_and_repeats_and_rejects_unknown_names():
    assert parse_keys("space comma > [ home end*2") == ["space", ",", ">", "[", "home", "end", "end"]
    with pytest.raises(ValueError, match="unknown key 'rihgt'"):
        parse_keys("rihgt*3")
    with pytest.raises(ValueError, match="bad repeat count in 'right\\*x'"):
        parse_keys("right*x")


def test_a_clip_without_frames_cannot_be_annotated():
    with pytest.raises(ValueError, match="the clip has no frames; nothing to annotate"):
        Annotator(0, 10.0, (160, 120))


def test_play_advances_one_frame_per_tick_and_stops_at_the_end():
    a = _press(Annotator(5, 10.0, (160, 120)), "space")
    for _ in range(10):
        a.tick()
    assert a.frame == 4 and not a.playing
