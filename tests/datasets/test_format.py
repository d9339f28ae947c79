"""The clip format: every malformed input gets an error naming the file and the field."""
import json
import re

import cv2
import numpy as np
import pytest

from handcoach.datasets import (
    GESTURES,
    Annotation,
    Box,
    ClipError,
    Segment,
    list_clips,
    load_annotation,
    open_clip,
    open_video,
    save_annotation,
    write_clip,
)

W, H = 32, 24


def _ann(**over):
    data = {"version": 1, "fps": 10.0, "frame_size": [W, H],
            "segments": [{"start": 1, "end": 4, "gesture": "positive"}],
            "boxes": [[1, 2, 3, 10, 8]], "meta": {"subject": "t"}}
    data.update(over)
    return data


def _frames(n=6):
    return [np.full((H, W, 3), 10 * i, np.uint8) for i in range(n)]


def _write_folder(folder, n=6, numbers=None):
    folder.mkdir()
    for k, i in enumerate(numbers if numbers is not None else range(n)):
        cv2.imwrite(str(folder / f"{i:06d}.png"), np.full((H, W, 3), 10 * k, np.uint8))


@pytest.fixture
def clip_dir(tmp_path):
    """A folder with one valid 6-frame PNG clip 'a' (annotation written by the test)."""
    _write_folder(tmp_path / "a")
    return tmp_path


def _json(path, data):
    path.write_text(json.dumps(data) if not isinstance(data, str) else data)
    return path


def _error(fn, *args):
    with pytest.raises(ClipError) as info:
        fn(*args)
    return str(info.value)


# --- the annotation alone --------------------------------------------------------------------

def test_valid_annotation_round_trips_and_answers_gesture_and_box_queries(tmp_path):
    p = _json(tmp_path / "a.json", _ann())
    ann = load_annotation(p)
    assert ann.fps == 10.0 and ann.frame_size == (W, H)
    assert ann.segments == (Segment(1, 4, "positive"),)
    assert [ann.gesture_at(i) for i in range(6)] == [None, "positive", "positive", "positive",
                                                      None, None]
    assert ann.box_at(1) == Box(1, 2, 3, 10, 8) and ann.box_at(0) is None
    save_annotation(tmp_path / "b.json", ann)
    assert load_annotation(tmp_path / "b.json") == ann


def test_json_syntax_error_names_file_and_line(tmp_path):
    p = _json(tmp_path / "a.json", '{"version": 1,\n "fps": 30,\n "frame_size": [1, 2]\n,,}')
    msg = _error(load_annotation, p)
    assert str(p) in msg and "line 4" in msg


@pytest.mark.parametrize("missing", ["version", "fps", "frame_size", "segments"])
def test_missing_field_is_named(tmp_path, missing):
    data = _ann()
    del data[missing]
    p = _json(tmp_path / "a.json", data)
    msg = _error(load_annotation, p)
    assert msg.startswith(f"{p}: {missing}: missing field")


def test_unknown_version_is_refused(tmp_path):
    p = _json(tmp_path / "a.json", _ann(version=2))
    assert f"{p}: version: unknown version 2" in _error(load_annotation, p)


@pytest.mark.parametrize("fps", [0, -3, "30", None])
def test_fps_must_be_positive_number(tmp_path, fps):
    p = _json(tmp_path / "a.json", _ann(fps=fps))
    assert f"{p}: fps: must be a number > 0. Got {fps!r}" in _error(load_annotation, p)


def test_unknown_gesture_is_named_with_a_suggestion(tmp_path):
    p = _json(tmp_path / "a.json", _ann(segments=[{"start": 0, "end": 2, "gesture": "postive"}]))
    msg = _error(load_annotation, p)
    assert f"{p}: segments[0].gesture: unknown gesture 'postive'" in msg
    assert "Did you mean 'positive'?" in msg


@pytest.mark.parametrize("start,end", [(5, 5), (5, 3)])
def test_segment_end_not_after_start_is_refused(tmp_path, start, end):
    p = _json(tmp_path / "a.json", _ann(segments=[{"start": start, "end": end,
                                                   "gesture": "reward"}]))
    assert f"{p}: segments[0].end: ({end}) must be after start ({start})" in _error(
        load_annotation, p)


def test_overlapping_segments_are_refused(tmp_path):
    segs = [{"start": 0, "end": 5, "gesture": "reward"},
            {"start": 4, "end": 8, "gesture": "neutral"}]
    p = _json(tmp_path / "a.json", _ann(segments=segs))
    msg = _error(load_annotation, p)
    assert f"{p}: segments[1]: frames 4..8 overlap segments[0]" in msg


def test_touching_segments_are_fine(tmp_path):
    segs = [{"start": 0, "end": 5, "gesture": "reward"},
            {"start": 5, "end": 8, "gesture": "neutral"}]
    ann = load_annotation(_json(tmp_path / "a.json", _ann(segments=segs)))
    assert ann.gesture_at(4) == "reward" and ann.gesture_at(5) == "neutral"


@pytest.mark.parametrize("box", [[1, -1, 0, 5, 5], [1, 30, 0, 5, 5], [1, 0, 20, 5, 5]])
def test_box_outside_the_frame_is_refused(tmp_path, box):
    p = _json(tmp_path / "a.json", _ann(boxes=[box]))
    assert f"{p}: boxes[0]: box" in _error(load_annotation, p)
    assert "outside the 32x24 frame" in _error(load_annotation, p)


def test_malformed_box_and_segment_types_are_refused(tmp_path):
    p = _json(tmp_path / "a.json", _ann(boxes=[[1, 2, 3]]))
    assert "boxes[0]: must be [frame, x, y, w, h]" in _error(load_annotation, p)
    p = _json(tmp_path / "b.json", _ann(segments=[{"start": 0.5, "end": 2, "gesture": "reward"}]))
    assert "segments[0].start: must be an integer >= 0" in _error(load_annotation, p)
    p = _json(tmp_path / "c.json", _ann(frame_size=[32]))
    assert "frame_size: must be [width, height]" in _error(load_annotation, p)


# --- the annotation against its clip ---------------------------------------------------------

def test_valid_frame_folder_clip_opens_and_yields_frames_lazily(clip_dir):
    _json(clip_dir / "a.json", _ann())
    clip = open_clip(clip_dir / "a")
    assert (clip.n_frames, clip.fps, clip.frame_size) == (6, 10.0, (W, H))
    it = clip.frames()
    i, t, frame = next(it)
    assert (i, t, frame.shape, frame.dtype) == (0, 0.0, (H, W, 3), np.uint8)
    assert [(i, t) for i, t, _ in it][-1] == (5, 0.5)
    assert open_clip(clip_dir / "a.json").path == clip.path


def test_frame_size_that_disagrees_with_the_video_is_refused(clip_dir):
    p = _json(clip_dir / "a.json", _ann(frame_size=[64, 48], boxes=[]))
    assert f"{p}: frame_size: [64, 48] disagrees with the clip's frames, which are 32x24" in \
        _error(open_clip, clip_dir / "a")


def test_segment_past_the_last_frame_is_refused(clip_dir):
    p = _json(clip_dir / "a.json", _ann(segments=[{"start": 2, "end": 7, "gesture": "neutral"}]))
    msg = _error(open_clip, clip_dir / "a")
    assert f"{p}: segments[0].end: (7) runs past the clip's last frame (5" in msg


def test_segment_ending_exactly_at_the_clip_end_is_fine(clip_dir):
    _json(clip_dir / "a.json", _ann(segments=[{"start": 2, "end": 6, "gesture": "neutral"}]))
    assert open_clip(clip_dir / "a").annotation.gesture_at(5) == "neutral"


def test_box_on_a_frame_that_does_not_exist_is_refused(clip_dir):
    p = _json(clip_dir / "a.json", _ann(boxes=[[6, 0, 0, 4, 4]]))
    assert f"{p}: boxes[0]: frame 6 does not exist; the clip has frames 0..5" in _error(
        open_clip, clip_dir / "a")


def test_missing_video_is_reported(tmp_path):
    assert f"{tmp_path / 'x.mp4'}: clip not found" in _error(open_clip, tmp_path / "x.mp4")


def test_unreadable_video_is_reported(tmp_path):
    (tmp_path / "x.mp4").write_bytes(b"this is not a video")
    _json(tmp_path / "x.json", _ann())
    assert f"{tmp_path / 'x.mp4'}: cannot open the video" in _error(open_clip, tmp_path / "x.mp4")


def test_unreadable_frame_image_is_reported(clip_dir):
    _json(clip_dir / "a.json", _ann())
    (clip_dir / "a" / "000000.png").write_bytes(b"not a png")
    assert f"{clip_dir / 'a' / '000000.png'}: cannot read the frame image" in _error(
        open_clip, clip_dir / "a")


def test_gap_in_frame_folder_numbering_is_reported(tmp_path):
    _write_folder(tmp_path / "a", numbers=[0, 1, 2, 4, 5, 6])
    _json(tmp_path / "a.json", _ann())
    msg = _error(open_clip, tmp_path / "a")
    assert f"{tmp_path / 'a'}: gap in the frame numbering: frame 3 is missing (next is " \
        "000004.png)" in msg


def test_annotation_without_a_clip_is_reported(tmp_path):
    p = _json(tmp_path / "lonely.json", _ann())
    assert f"{p}: annotation without a clip" in _error(open_clip, p)
    assert f"{p}: annotation without a clip" in _error(list_clips, tmp_path)


def test_clip_without_an_annotation_is_reported(clip_dir):
    msg = _error(open_clip, clip_dir / "a")
    assert f"{clip_dir / 'a'}: clip without an annotation: expected a.json" in msg
    assert "clip without an annotation" in _error(list_clips, clip_dir)


def test_list_clips_reports_every_problem_of_the_folder(clip_dir):
    _json(clip_dir / "a.json", _ann(fps=-1))
    _json(clip_dir / "b.json", _ann())
    with pytest.raises(ClipError) as info:
        list_clips(clip_dir)
    assert len(info.value.problems) == 2
    assert any("a.json: fps" in p for p in info.value.problems)
    assert any("b.json: annotation without a clip" in p for p in info.value.problems)


# --- writing ---------------------------------------------------------------------------------

def _annotation(n=6):
    return Annotation(1, 10.0, (W, H), (Segment(1, 4, "reward"),), (Box(1, 2, 3, 10, 8),),
                      {"k": 1})


@pytest.mark.parametrize("name", ["c.mkv", "c"])
def test_write_clip_round_trips_frames_exactly(tmp_path, name):
    frames = [np.random.default_rng(i).integers(0, 256, (H, W, 3), dtype=np.uint8)
              for i in range(6)]
    write_clip(tmp_path / name, frames, _annotation())
    (clip,) = list_clips(tmp_path)
    assert clip.annotation == _annotation() and clip.n_frames == 6
    np.testing.assert_array_equal(clip.read(), np.stack(frames))
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_write_clip_same_frames_give_same_bytes(tmp_path):
    write_clip(tmp_path / "a.mkv", _frames(), _annotation())
    write_clip(tmp_path / "b.mkv", _frames(), _annotation())
    assert (tmp_path / "a.mkv").read_bytes() == (tmp_path / "b.mkv").read_bytes()


def test_interrupted_write_leaves_no_clip(tmp_path):
    def frames():
        yield from _frames(3)
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        write_clip(tmp_path / "a.mkv", frames(), _annotation())
    assert list(tmp_path.iterdir()) == []


def test_write_clip_refuses_frames_that_do_not_cover_the_annotation(tmp_path):
    with pytest.raises(ClipError, match=re.escape("segments[0].end: (4) runs past")):
        write_clip(tmp_path / "a.mkv", _frames(3), _annotation())
    assert list(tmp_path.iterdir()) == []


def test_write_clip_refuses_frames_of_the_wrong_size(tmp_path):
    with pytest.raises(ValueError, match=r"frame 0 must be a \(24, 32, 3\) uint8"):
        write_clip(tmp_path / "a.mkv", [np.zeros((10, 10, 3), np.uint8)], _annotation())


def test_open_video_reads_a_bare_video_with_the_container_fps(tmp_path):
    write_clip(tmp_path / "a.mkv", _frames(), _annotation())
    clip = open_video(tmp_path / "a.mkv")
    assert clip.annotation is None and clip.n_frames == 6 and clip.fps == 10.0


def test_gestures_are_the_papers_five():
    assert GESTURES == ("positive", "negative", "reward", "punishment", "neutral")


def test_truncated_video_is_caught_when_its_frames_are_decoded(tmp_path):
    from handcoach.datasets import summarize_clips

    frames = [np.random.default_rng(i).integers(0, 256, (H, W, 3), dtype=np.uint8)
              for i in range(6)]
    write_clip(tmp_path / "a.mkv", frames, _annotation())
    data = (tmp_path / "a.mkv").read_bytes()
    (tmp_path / "a.mkv").write_bytes(data[: len(data) * 2 // 3])
    with pytest.raises(ClipError) as info:
        summarize_clips(tmp_path)
    assert str(tmp_path / "a.mkv") in str(info.value)
