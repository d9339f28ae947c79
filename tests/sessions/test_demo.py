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
