"""The gesture model that comes with handcoach (``builtin:cnn200``): found by name, read by numpy
alone, and a recogniser of renders it was not trained on."""
from pathlib import Path

import numpy as np
import pytest

from handcoach.cli import main
from handcoach.gestures import BUILTIN, builtin_models, evaluate, load_model, model_file
from handcoach.gestures.cnn import WindowCNN


def test_builtin_cnn200_is_a_file_of_the_package_and_loads_by_name(no_torch):
    assert "cnn200" in builtin_models()
    path = model_file(BUILTIN + "cnn200")
    assert path == builtin_models()["cnn200"] and path.is_file()
    assert path.parent.name == "models" and path.parent.parent.name == "gestures"
    with np.load(path, allow_pickle=False) as z:  # raises on any object array
        assert all(z[k].dtype != object for k in z.files)
    model = load_model("builtin:cnn200")  # PyTorch hidden: running it needs only numpy
    assert isinstance(model.classifier, WindowCNN) and model.localiser is not None
    # the decoder it was saved with: scores smoothed by 0.8, holds of 8 frames at threshold 4
    assert model.config.smooth == 0.8 and model.config.decoder["k"] == 8 and model.classifier.threshold == 4.0
    assert set(model.classifier.gestures_) == {"positive", "negative", "reward", "punishment", "neutral"}


def test_a_path_that_is_not_builtin_is_taken_as_it_is(tmp_path):
    assert model_file(tmp_path / "m.npz") == tmp_path / "m.npz"
    assert model_file("builtin-models/cnn200") == Path("builtin-models/cnn200")  # a folder name, not the prefix


def test_an_unknown_builtin_name_lists_the_models_handcoach_has():
    with pytest.raises(ValueError, match=r"builtin:cnn999: handcoach has no built-in gesture model .*builtin:cnn200"):
        load_model("builtin:cnn999")


def test_the_command_line_names_an_unknown_builtin_model_before_any_work(synthetic_clips_dir, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["evaluate-gestures", "builtin:cnn999", str(synthetic_clips_dir), "--report", str(tmp_path / "r")])
    assert exc.value.code == 2
    assert "builtin:cnn999: handcoach has no built-in gesture model" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()
    with pytest.raises(SystemExit):
        main(["teach", "--video", "v.mkv", "--gestures", "builtin:nope", "--out", str(tmp_path / "s")])
    assert "builtin:nope: handcoach has no built-in gesture model" in capsys.readouterr().err


def test_the_builtin_model_detects_most_gestures_of_renders_it_was_not_trained_on(synthetic_clips, tmp_path):
    # The test clips are rendered from seeds of their own (tests/conftest.py), not those of the
    # model's training clips; on 245 such held-out segments it detected 86.9 % with 1.7 false
    # alarms per minute (docs/gestures.md, "The built-in model"). The floor here is far below
    # that: it fails when the file, the format or the pipeline stop fitting one another.
    report = evaluate(load_model("builtin:cnn200"), synthetic_clips, tmp_path / "r", progress=False,
                      log=lambda *a: None)
    assert report["segments"] == 10
    assert report["mean_detection_rate"] >= 0.6
    assert report["false_alarms_per_minute"] <= 6.0
