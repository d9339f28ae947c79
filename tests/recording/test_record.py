import io
import json

import numpy as np
import pytest
from persons import SCHEDULE

from handcoach.cli import main
from handcoach.datasets import ClipError, list_clips, open_clip
from handcoach.gestures.prompters import TerminalPrompter
from handcoach.gestures.recording import Camera, ScheduleConfig, open_camera, record_clip


def _errors(got, truth):
    assert [s.gesture for s in got] == [s.gesture for s in truth]
    return [(g.start - t.start, g.end - t.end) for g, t in zip(got, truth)]


def test_guided_annotation_matches_the_rendered_holds_within_three_frames(person_video, tmp_path):
    out = io.StringIO()
    result = record_clip(open_camera(str(person_video.path)), tmp_path / "me-01.mkv", SCHEDULE,
                         TerminalPrompter(out), meta={"subject": "me", "place": "test"})
    errors = _errors(result.annotation.segments, person_video.annotation.segments)
    assert max(abs(e) for pair in errors for e in pair) <= 3, errors
    assert [s.source for s in result.segments] == ["held"] * 3
    assert "HOLD POSITIVE" in out.getvalue() and "rest: lower your hand" in out.getvalue()
    (clip,) = list_clips(tmp_path)  # the datasets' validator accepts the folder
    assert clip.n_frames == person_video.n_frames
    assert np.array_equal(clip.read(), person_video.read())  # lossless
    meta = clip.annotation.meta
    assert meta["subject"] == "me" and meta["camera"]["kind"] == "file"
    assert meta["segments_from"] == ["held"] * 3 and meta["stopped_early"] is None
    assert [p["gesture"] for p in meta["schedule"]["prompts"]] == ["positive", "negative", "reward"]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temp file left


def test_record_clips_command_writes_a_clip_that_check_clips_accepts(person_video, tmp_path, capsys):
    out = tmp_path / "clips"
    code = main(["record-clips", str(out), "--camera", str(person_video.path), "--subject",
                 "alice", "--gestures", "positive,negative,reward", "--repeats", "1",
                 "--lead", "1", "--ready", "1", "--hold", "1.5", "--rest", "1", "--no-window"])
    assert code == 0
    assert sorted(p.name for p in out.iterdir()) == ["alice-01.json", "alice-01.mkv"]
    printed = capsys.readouterr().out
    assert "3 segments: 3 found held" in printed
    assert main(["check-clips", str(out)]) == 0
    ann = json.loads((out / "alice-01.json").read_text())
    assert ann["meta"]["subject"] == "alice"


def test_a_camera_that_stops_mid_recording_keeps_a_valid_shorter_clip(person_video, tmp_path):
    longer = ScheduleConfig(gestures=SCHEDULE.gestures, repeats=2, lead_s=1.0, ready_s=1.0,
                            hold_s=1.5, rest_s=1.0)
    logs = []
    result = record_clip(open_camera(str(person_video.path)), tmp_path / "me-01.mkv", longer,
                         TerminalPrompter(io.StringIO()), log=logs.append)
    assert result.stopped.startswith("the camera stopped at 11.4 s of 22.0 s")
    assert "kept the 172 frames recorded" in logs[0]
    clip = open_clip(tmp_path / "me-01.mkv")
    assert clip.n_frames == 172 and len(clip.annotation.segments) == 3
    assert clip.annotation.meta["stopped_early"] == result.stopped


class _StopAt:
    def __init__(self, t, how):
        self.t, self.how = t, how

    def show(self, frame, t, phase, box):
        if t >= self.t:
            if self.how == "interrupt":
                raise KeyboardInterrupt
            return False
        return True


@pytest.mark.parametrize("how, reason", [("interrupt", "interrupted (Ctrl-C)"),
                                         ("quit", "stopped by the user at 5.0 s")])
def test_stopping_early_keeps_what_was_recorded(person_video, tmp_path, how, reason):
    result = record_clip(open_camera(str(person_video.path)), tmp_path / "a.mkv", SCHEDULE,
                         _StopAt(5.0, how), log=lambda s: None)
    assert result.stopped == reason
    clip = open_clip(tmp_path / "a.mkv")
    assert clip.n_frames in (75, 76)
    assert [s.gesture for s in clip.annotation.segments] == ["positive"]


def test_a_camera_that_does_not_open_is_a_clear_error_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "clips"
    assert main(["record-clips", str(out), "--camera", "9", "--no-window"]) == 2
    err = capsys.readouterr().err
    assert "record-clips: error: --camera 9: camera 9 does not open" in err
    assert not out.exists()
    not_video = tmp_path / "notes.txt"
    not_video.write_text("hello")
    assert main(["record-clips", str(out), "--camera", str(not_video)]) == 2
    assert "cannot be opened" in capsys.readouterr().err


class _NoFrames:
    def isOpened(self):
        return True

    def read(self):
        return False, None

    def release(self):
        pass


def test_a_camera_that_gives_no_frame_leaves_nothing_behind(tmp_path):
    camera = Camera(_NoFrames(), "0", is_file=False, fps=30.0)
    with pytest.raises(ClipError, match="camera 0 gave no frame; nothing recorded"):
        record_clip(camera, tmp_path / "a.mkv", SCHEDULE, TerminalPrompter(io.StringIO()))
    assert list(tmp_path.iterdir()) == []


def test_clip_names_never_overwrite_earlier_recordings(tmp_path):
    from handcoach.gestures.recording import next_clip_path

    (tmp_path / "bob-01.mkv").write_bytes(b"")
    (tmp_path / "bob-02.json").write_text("{}")
    assert next_clip_path(tmp_path, "bob").name == "bob-03.mkv"
    assert next_clip_path(tmp_path, "a b/c").name == "a_b_c-01.mkv"


def test_several_clips_follow_each_other_until_the_camera_ends(person_video, tmp_path, capsys):
    # one gesture per clip: 4.5 s each; the 11.5 s video gives two whole clips and a shorter one
    code = main(["record-clips", str(tmp_path), "--camera", str(person_video.path), "--subject",
                 "eve", "--gestures", "positive", "--repeats", "1", "--lead", "1", "--ready", "1",
                 "--hold", "1.5", "--rest", "1", "--clips", "5", "--no-window"])
    assert code == 0
    clips = list_clips(tmp_path)
    assert [c.name for c in clips] == ["eve-01", "eve-02", "eve-03"]
    assert [c.n_frames for c in clips] == [68, 68, 36]
    assert "the camera stopped at 2.3 s of 4.5 s" in capsys.readouterr().out
