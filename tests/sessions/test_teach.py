"""handcoach teach from a video file and from a (stand-in) live camera; bad input."""
import json

import numpy as np
import pytest

from handcoach.cli import main


def _rows(folder):
    return (folder / "episodes.csv").read_text().splitlines()


def _events(folder):
    return [json.loads(ln) for ln in (folder / "events.jsonl").read_text().splitlines()]


def test_teach_from_a_video_writes_a_session_on_the_video_clock(tmp_path, teacher_clip, gesture_model_path, capsys):
    from handcoach.datasets import open_video

    out = tmp_path / "s"
    rc = main(["teach", "--video", str(teacher_clip), "--gestures", str(gesture_model_path),
               "--out", str(out), "--max-steps", "40", "--quiet"])
    text = capsys.readouterr().out
    assert rc == 0
    for name in ("config.json", "events.jsonl", "episodes.csv", "curve.png", "summary.json"):
        assert (out / name).is_file(), name
    assert "session stopped: the video ended" in text and "frames seen" in text
    clip = open_video(teacher_clip)
    rows = _rows(out)[1:]
    assert len(rows) >= 2
    # the session ends with the video: the last finished episode ends before it does
    assert float(rows[-1].split(",")[-1]) <= clip.n_frames / clip.fps
    events = _events(out)
    assert events and {e["source"] for e in events} == {"gestures"}
    # recogniser events reach the bus at their frame times, taken by the step they fall in
    for e in events:
        assert e["t"] * clip.fps == pytest.approx(round(e["t"] * clip.fps), abs=1e-6)
        if e["episode"] <= len(rows):  # (the unfinished last episode has events but no row)
            since = e["t"] - float(rows[e["episode"] - 1].split(",")[-2])
            assert e["step"] * 0.02 - 1e-9 < since <= (e["step"] + 1) * 0.02 + 1e-9
    config = json.loads((out / "config.json").read_text())["config"]
    assert config["source"] == "video" and config["source_params"]["frames"] == clip.n_frames
    # and the session replays from its own log
    assert main(["replay", str(out), "--quiet"]) == 0


def test_teach_video_replays_a_recorded_camera_session_exactly(tmp_path, teacher_clip, gesture_model_path, capsys):
    """--camera with a video file standing in (played in real time on the wall clock);
    --save-video records what the session saw; teach --video on it gives the same session.
    The stand-in ends like a camera that disappears: the finished episodes are kept."""
    from handcoach.gestures.frames import FrameRecorder, VideoFrames

    short = FrameRecorder(tmp_path / "short.mkv", fps=30.0, times=False)  # 2.5 s of the clip
    for t, frame in VideoFrames(teacher_clip).frames_until(74 / 30):
        short.write(t, frame)
    short.close()
    live, again, rec = tmp_path / "live", tmp_path / "again", tmp_path / "rec.mkv"
    common = ["--gestures", str(gesture_model_path), "--max-steps", "25", "--seed", "3", "--quiet"]
    assert main(["teach", "--camera", str(short.path), "--save-video", str(rec), "--out", str(live)] + common) == 0
    text = capsys.readouterr().out
    assert "stopped delivering frames" in text and "replay this session exactly" in text
    assert f"--video {rec} --gestures {gesture_model_path} --out NEW_DIR" in text  # a path stays a path
    assert rec.is_file() and (tmp_path / "rec.times.csv").is_file()
    assert len(_rows(live)) >= 2
    assert main(["teach", "--video", str(rec), "--out", str(again)] + common) == 0
    assert _rows(again) == _rows(live)
    assert _events(again) == _events(live)


def test_a_camera_that_does_not_open_is_a_clear_error(tmp_path, gesture_model_path, capsys):
    rc = main(["teach", "--camera", "57", "--gestures", str(gesture_model_path), "--out", str(tmp_path / "s")])
    assert rc == 2
    assert "camera 57: cannot open it" in capsys.readouterr().err
    assert not (tmp_path / "s").exists()


def test_a_camera_gone_mid_session_stops_it_cleanly_keeping_what_was_seen(gesture_model_path):
    """A capture that fails after some frames: frames_until hands out what came, then stops."""
    from handcoach.gestures.frames import CaptureFrames, FramesEnded
    from handcoach.learning.live import LiveClock

    class Flaky:
        def __init__(self, n):
            self.n = n

        def isOpened(self):
            return True

        def get(self, prop):
            return 0.0

        def read(self):
            if self.n == 0:
                return False, None
            self.n -= 1
            return True, np.zeros((16, 16, 3), np.uint8)

        def release(self):
            pass

    clock = LiveClock()
    frames = CaptureFrames(Flaky(5), clock=clock, pace_fps=100.0, name="camera 9")
    got = frames.frames_until(0.2)
    assert len(got) == 5 and all(t <= 0.2 for t, _ in got)
    with pytest.raises(FramesEnded, match="camera 9 stopped delivering frames"):
        frames.frames_until(0.3)
    frames.close()


def test_a_video_that_does_not_open_names_the_file(tmp_path, gesture_model_path, capsys):
    bad = tmp_path / "broken.mkv"
    bad.write_bytes(b"not a video at all")
    assert main(["teach", "--video", str(bad), "--gestures", str(gesture_model_path), "--out", str(tmp_path / "s")]) == 2
    err = capsys.readouterr().err
    assert "broken.mkv" in err and "cannot open the video" in err
    assert main(["teach", "--video", str(tmp_path / "nope.mkv"), "--gestures", str(gesture_model_path),
                 "--out", str(tmp_path / "s")]) == 2
    assert "not found" in capsys.readouterr().err


def test_a_model_that_is_not_a_model_is_a_clear_error(tmp_path, teacher_clip, capsys):
    fake = tmp_path / "model.npz"
    np.savez(fake, w=np.zeros(3))
    assert main(["teach", "--video", str(teacher_clip), "--gestures", str(fake), "--out", str(tmp_path / "s")]) == 2
    assert "not a handcoach gesture model" in capsys.readouterr().err


@pytest.mark.parametrize("argv, message", [
    (["--learner", "sarsa", "--keyboard"], "takes no feedback"),
    (["--video", "v.mkv"], "needs --gestures"),
    (["--keyboard", "--save-video", "x.mkv"], "records a live camera session"),
    (["--keyboard", "--loop"], "--loop applies to --video only"),
])
def test_teach_arguments_that_cannot_work_are_refused(tmp_path, argv, message, capsys):
    assert main(["teach", "--out", str(tmp_path / "s")] + argv) == 2
    assert message in capsys.readouterr().err
