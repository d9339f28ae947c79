"""handcoach demo, with its clips and model already in place (rendering and training are the
datasets' and gestures' tests): the camera-channel session and its replay from the video."""
import json
import shutil

from handcoach.cli import main


def test_demo_teaches_through_the_camera_channel_and_replays_it(tmp_path, gesture_model_path, capsys):
    out = tmp_path / "demo"
    (out / "clips").mkdir(parents=True)
    shutil.copy(gesture_model_path, out / "model")
    (out / "clips" / ".demo.json").write_text(json.dumps({"clips": 2, "seed": 0}))
    assert main(["demo", "--out", str(out), "--clips", "2", "--episodes", "2", "--max-steps", "40",
                 "--compare-episodes", "2"]) == 0
    text = capsys.readouterr().out
    assert "reusing" in text and "balanced to the 5,000-step cap" in text
    assert "steps balanced per episode:" in text and "camera channel:" in text
    assert "reproduced the session exactly" in text and "through the keyboard channel" in text
    assert (out / "teacher.mkv").is_file() and (out / "session" / "curve.png").is_file()
    assert (out / "replay" / "episodes.csv").read_text() == (out / "session" / "episodes.csv").read_text()


def test_demo_with_the_builtin_model_renders_and_trains_nothing_and_replays_it(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out), "--gestures", "builtin:cnn200", "--episodes", "1", "--max-steps",
                 "30", "--compare-episodes", "0"]) == 0
    text = capsys.readouterr().out
    assert "no clips rendered, no training: teaching through builtin:cnn200" in text
    assert "--gestures builtin:cnn200 --max-steps 30" in text  # the name, not this machine's install path
    assert "reproduced the session exactly" in text
    assert not (out / "clips").exists() and not (out / "model").exists()
    assert (out / "replay" / "episodes.csv").read_text() == (out / "session" / "episodes.csv").read_text()


def test_demo_with_a_file_that_is_not_a_model_stops_before_any_work(tmp_path, capsys):
    junk = tmp_path / "junk.npz"
    junk.write_text("not a model")
    assert main(["demo", "--out", str(tmp_path / "demo"), "--gestures", str(junk)]) == 2
    assert "junk.npz: not a handcoach gesture model" in capsys.readouterr().err
    assert not (tmp_path / "demo").exists()
