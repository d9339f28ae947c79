"""Frames and control steps in lockstep: which frame feeds which step, on which clock."""
import numpy as np
import pytest

from handcoach.gestures.frames import FramesEnded, FrameRecorder, VideoFrames, read_times, times_path
from handcoach.gestures.session_source import GestureSource
from handcoach.learning import FeedbackBus


class ListFrames:
    """frames_until over a fixed list of frame times (a video on its own clock)."""

    def __init__(self, times, end):
        self.times = list(times)
        self.end = end
        self.i = 0

    def frames_until(self, until):
        if until > self.end:
            raise FramesEnded("the video ended", self.end)
        out = []
        while self.i < len(self.times) and self.times[self.i] <= until:
            out.append((self.times[self.i], np.zeros((8, 8, 3), np.uint8)))
            self.i += 1
        return out


class ScriptedRecognizer:
    """Holds "positive" on the frames whose time is in `held` (no pixels looked at)."""

    def __init__(self, held):
        self.held = held
        self.seen = []
        self.current_hold = None

    def process(self, frame, t):
        self.seen.append(t)
        self.current_hold = ("positive", t) if any(a <= t < b for a, b in self.held) else None
        return []


def test_each_step_sees_the_frames_up_to_its_end_and_publishes_them_at_frame_times():
    fps, dt = 30.0, 0.02
    times = [i / fps for i in range(12)]
    rec = ScriptedRecognizer(held=[(0.0, 1.0)])
    bus = FeedbackBus()
    src = GestureSource(ListFrames(times, end=12 / fps), rec, bus, dt)
    src.start_episode(1, None, 0.0)
    assert rec.seen == [0.0] and bus.pending() == 0     # frame 0 is the reset: seen, not published
    per_step = []
    for k in range(5):
        t = k * dt
        src.step(t, None, None)
        per_step.append([round(fb.t * fps) for fb in bus.take(t + dt)])
    # steps end at 0.02, 0.04, 0.06, 0.08, 0.10: frames 1/30, 2/30, 3/30 fall in steps 1, 3, 4
    assert per_step == [[], [1], [], [2], [3]]


def test_frames_of_the_reset_between_episodes_publish_nothing():
    fps, dt = 10.0, 0.1
    rec = ScriptedRecognizer(held=[(0.0, 10.0)])
    bus = FeedbackBus()
    src = GestureSource(ListFrames([i / fps for i in range(40)], end=4.0), rec, bus, dt)
    src.start_episode(1, None, 0.0)
    src.step(0.0, None, None)
    assert [fb.t for fb in bus.take(0.1)] == [0.1]
    src.start_episode(2, None, 1.05)        # frames 0.2 .. 1.0 are the reset
    assert bus.pending() == 0 and rec.seen[-1] == 1.0
    src.step(1.05, None, None)
    assert [fb.t for fb in bus.take(1.15)] == [1.1]


def test_a_step_beyond_the_end_of_the_video_stops_the_session():
    src = GestureSource(ListFrames([0.0, 0.5], end=1.0), ScriptedRecognizer([]), FeedbackBus(), 0.5)
    src.start_episode(1, None, 0.0)
    src.step(0.0, None, None)
    with pytest.raises(FramesEnded, match="ended"):
        src.step(0.6, None, None)      # the step would end at 1.1 s


def test_video_frames_run_on_the_video_clock_and_loop_on(teacher_clip):
    frames = VideoFrames(teacher_clip)
    n, fps = frames.n_frames, frames.fps
    first = frames.frames_until(0.1)
    assert [t for t, _ in first] == [0.0, 1 / fps, 2 / fps, 3 / fps]
    rest = frames.frames_until(n / fps)
    assert len(first) + len(rest) == n
    assert frames.frames_until(n / fps) == []          # over means over: it does not start again
    with pytest.raises(FramesEnded):
        frames.frames_until(n / fps + 0.01)
    looped = VideoFrames(teacher_clip, loop=True)
    got = looped.frames_until(n / fps + 1.5 / fps)
    assert len(got) == n + 2 and got[n][0] == pytest.approx(n / fps)


def test_recorded_frame_times_replace_the_nominal_clock(tmp_path, teacher_clip):
    src = VideoFrames(teacher_clip)
    rec = FrameRecorder(tmp_path / "rec.mkv", fps=30.0)
    times = [0.013, 0.051, 0.09]
    for t, (_, frame) in zip(times, src.frames_until(1.0)):
        rec.write(t, frame)
    rec.covered = 0.1
    rec.close()
    assert read_times(times_path(tmp_path / "rec.mkv")) == (pytest.approx(np.array(times)), 0.1)
    again = VideoFrames(tmp_path / "rec.mkv")
    assert [t for t, _ in again.frames_until(0.1)] == times
    with pytest.raises(FramesEnded):
        again.frames_until(0.11)


def test_a_times_file_that_does_not_fit_its_video_is_an_error_naming_it(tmp_path, teacher_clip):
    import shutil

    video = tmp_path / "v.mkv"
    shutil.copy(teacher_clip, video)
    times_path(video).write_text("frame,t\n0,0.0\n1,0.5\n")
    with pytest.raises(ValueError, match=r"v\.times\.csv: 2 frame times"):
        VideoFrames(video)
    times_path(video).write_text("frame,t\n0,0.5\n1,0.2\n")
    with pytest.raises(ValueError, match=r"line 3: .*non-decreasing"):
        VideoFrames(video)
