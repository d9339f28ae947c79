"""The camera channel: the teacher's signal shown as a gesture, read back by the recogniser."""
import json

import pytest

from handcoach.gestures.camera_channel import CameraStudio, GestureTiming, signal_gesture
from handcoach.learning import FeedbackBus, Signal


def _studio(model, **kw):
    kw.setdefault("size", (160, 120))
    return CameraStudio(model, dt=0.02, subject=0, seed=1, **kw)


def test_signals_map_to_the_papers_gestures():
    assert signal_gesture(Signal("correction", 1)) == "positive"
    assert signal_gesture(Signal("correction", -1)) == "negative"
    assert signal_gesture(Signal("evaluation", 1)) == "reward"
    assert signal_gesture(Signal("evaluation", -1)) == "punishment"
    assert signal_gesture(Signal()) == "neutral"


def test_a_one_step_press_lasts_the_minimum_hold_change_included(gesture_model):
    studio = _studio(gesture_model, scene=False, effects=False)
    ch = studio.channel(FeedbackBus())
    t, dt = 0.0, 0.02
    for k in range(150):                       # 3 s: neutral, one step of "more", neutral
        sig = Signal("correction", 1) if k == 60 else Signal()
        ch.send(k * dt, sig)
    holds = studio.stream.holds
    assert [h.gesture for h in holds][:3] == ["neutral", "positive", "neutral"]
    first, pos, after = holds[:3]
    assert first.start == pytest.approx(0.5)               # the hand comes into view first
    assert pos.start - first.end == pytest.approx(GestureTiming().change_s)
    tm = GestureTiming()
    # formed in change_s, then posed until min_hold_s has passed since it began to form
    assert pos.end - first.end == pytest.approx(tm.min_hold_s, abs=1 / 30 + 1e-9)
    assert pos.end - pos.start >= tm.min_hold_s - tm.change_s - 1e-9
    assert after.start - pos.end == pytest.approx(GestureTiming().change_s)
    assert studio.frames == int(149 * dt * 30 + 0.02 * 30) + 1   # frames up to the last step's end


def test_a_long_press_is_shown_as_long_as_it_is_meant(gesture_model):
    studio = _studio(gesture_model, scene=False, effects=False)
    ch = studio.channel(FeedbackBus())
    for k in range(150):                       # "less" meant from 1 s to 2 s
        ch.send(k * 0.02, Signal("correction", -1) if 50 <= k < 100 else Signal())
    neg = [h for h in studio.stream.holds if h.gesture == "negative"]
    assert len(neg) == 1
    # posed from 1 s + change_s until the teacher lets go at 2 s (within a frame)
    assert neg[0].start == pytest.approx(1.0 + GestureTiming().change_s, abs=1 / 30 + 1e-9)
    assert neg[0].end == pytest.approx(2.0, abs=1 / 30 + 1e-9)


def test_the_credit_window_moves_by_the_channels_delay(gesture_model):
    studio = _studio(gesture_model)
    k = studio.recognizer.decoder.k
    assert studio.channel_delay_s() == pytest.approx(GestureTiming().change_s + k / 30)
    assert studio.credit_window() == (round(0.2 + studio.channel_delay_s(), 1),
                                      round(0.8 + studio.channel_delay_s(), 1))


def test_only_what_the_recogniser_saw_reaches_the_bus(gesture_model):
    studio = _studio(gesture_model)
    bus = FeedbackBus()
    ch = studio.channel(bus)
    got = []
    for k in range(200):                       # hold "more" from 1 s to 3 s
        t = k * 0.02
        ch.send(t, Signal("correction", 1) if 50 <= k < 150 else Signal())
        got += bus.take(t + 0.02)
    assert all(fb.source == "gestures" for fb in got)
    assert all(abs(fb.t * 30 - round(fb.t * 30)) < 1e-6 for fb in got)   # at frame times
    corrections = [fb for fb in got if fb.kind == "correction"]
    # what the hand showed: nearly all of them while "more" is held (a misread frame of this
    # small test model aside) ...
    held = [fb for fb in corrections if 1.0 <= fb.t <= 3.0 + 0.5]
    assert len(held) >= 0.9 * len(corrections) and len(held) > 20
    # ... and late, as a gesture is: none before the hand has changed its pose
    assert held[0].t > 1.0 + GestureTiming().change_s
    s = studio.stats()
    assert s["frames"] == 121 and s["render_s_per_s"] > 0 and s["recognise_s_per_s"] > 0


def test_simulate_through_the_camera_channel_replays_from_its_teacher_video(tmp_path, gesture_model, gesture_model_path, capsys):
    """The frames the camera channel showed, recorded, teach the same session via teach --video."""
    from handcoach.cli import main
    from handcoach.commands._camera import gesture_defaults, learner_vocabulary
    from handcoach.gestures.frames import FrameRecorder
    from handcoach.learning.session import Session, SessionConfig

    cfg = SessionConfig(env="cartpole", learner="coach", subject=2, episodes=2, seed=4,
                        channel="camera", max_steps=60)
    # teach --video's defaults for gestures: the channel's credit window, 0.8 s after the end
    cfg = gesture_defaults(cfg, gesture_model, 30.0)
    assert cfg.after_end_s == 0.8 and cfg.learner_params["delay"]["low"] > 0.2
    rec = FrameRecorder(tmp_path / "teacher.mkv", fps=30.0, times=False)
    # read with the learner's gestures, as simulate and teach --video read them: the recogniser
    # learns the hand's colour from what it reads, so another vocabulary is another stream
    studio = CameraStudio(gesture_model, dt=0.02, subject=2, seed=4, recorder=rec,
                          vocabulary=learner_vocabulary("coach"))
    Session(cfg, tmp_path / "live", channel_factory=studio.channel).run(progress=False)
    studio.close()
    assert main(["teach", "--video", str(tmp_path / "teacher.mkv"), "--gestures", str(gesture_model_path),
                 "--seed", "4", "--max-steps", "60", "--episodes", "2", "--out", str(tmp_path / "again"),
                 "--quiet"]) == 0
    live, again = tmp_path / "live", tmp_path / "again"
    assert (again / "episodes.csv").read_text() == (live / "episodes.csv").read_text()
    assert (again / "events.jsonl").read_text() == (live / "events.jsonl").read_text()


def test_simulate_command_takes_the_camera_channel(tmp_path, gesture_model_path, capsys):
    from handcoach.cli import main

    out = tmp_path / "s"
    assert main(["simulate", "--subject", "1", "--episodes", "2", "--max-steps", "40", "--channel", "camera",
                 "--gestures", str(gesture_model_path), "--out", str(out), "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "camera channel:" in text and "per simulated second" in text
    assert json.loads((out / "config.json").read_text())["config"]["channel"] == "camera"
    assert main(["simulate", "--channel", "camera", "--episodes", "1", "--out", str(tmp_path / "t")]) == 2
    assert "needs --gestures" in capsys.readouterr().err
