"""The gesture models that come with handcoach (``builtin:cnn800l``, ``cnn600l``, ``cnn600``, ``cnn400``, ``cnn200``): found by
name, read by numpy alone, and recognisers of renders they were not trained on."""
from pathlib import Path

import numpy as np
import pytest

from handcoach.cli import main
from handcoach.gestures import BUILTIN, builtin_models, evaluate, load_model, model_file
from handcoach.gestures.cnn import WindowCNN


@pytest.mark.parametrize("name", ["cnn800l", "cnn600l", "cnn600", "cnn400", "cnn200"])
def test_a_builtin_model_is_a_file_of_the_package_and_loads_by_name(name, no_torch):
    assert name in builtin_models()
    path = model_file(BUILTIN + name)
    assert path == builtin_models()[name] and path.is_file()
    assert path.parent.name == "models" and path.parent.parent.name == "gestures"
    with np.load(path, allow_pickle=False) as z:  # raises on any object array
        assert all(z[k].dtype != object for k in z.files)
    model = load_model(BUILTIN + name)  # PyTorch hidden: running it needs only numpy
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


def test_cnn400_is_cnn200s_network_fine_tuned_with_its_settings_kept():
    big, small = load_model("builtin:cnn400"), load_model("builtin:cnn200")
    assert big.config == small.config and big.classifier.threshold == small.classifier.threshold
    assert big.info["fine_tuned_from"]["model"] == "builtin:cnn200"
    assert len(big.info["clips"]) == 400 and big.info["made_by"][:len(small.info["made_by"])] == small.info["made_by"]
    for k, v in small.localiser.weights.items():  # the windows it learnt on were cut through this one
        np.testing.assert_array_equal(big.localiser.weights[k], v)


def test_cnn600_is_cnn400s_network_fine_tuned_holding_other_tracks_back():
    import dataclasses

    big, small = load_model("builtin:cnn600"), load_model("builtin:cnn400")
    assert big.config.other_track_k == 14 and small.config.other_track_k is None
    assert dataclasses.replace(big.config, other_track_k=None) == small.config
    assert big.classifier.threshold == small.classifier.threshold
    assert big.info["fine_tuned_from"]["model"] == "builtin:cnn400"
    assert len(big.info["clips"]) == 600 and big.info["made_by"][:len(small.info["made_by"])] == small.info["made_by"]
    for k, v in small.localiser.weights.items():
        np.testing.assert_array_equal(big.localiser.weights[k], v)


def test_cnn600l_is_cnn600s_network_fine_tuned_through_a_new_localiser_with_its_settings_kept():
    big, small = load_model("builtin:cnn600l"), load_model("builtin:cnn600")
    assert big.config == small.config and big.classifier.threshold == small.classifier.threshold
    assert big.info["made_by"][:len(small.info["made_by"])] == small.info["made_by"]
    assert len(big.info["clips"]) == 600 and big.info["fine_tuned_from"]["model"].startswith("loc600")
    assert big.localiser.info["examples"] > small.localiser.info["examples"]  # fitted on 600 clips, not 200
    assert any(not np.array_equal(big.localiser.weights[k], v) for k, v in small.localiser.weights.items())
    assert any(not np.array_equal(big.classifier.weights_[k], v) for k, v in small.classifier.weights_.items())


def test_cnn800l_is_cnn600ls_network_fine_tuned_on_200_more_clips_through_its_localiser():
    big, small = load_model("builtin:cnn800l"), load_model("builtin:cnn600l")
    assert big.config == small.config and big.classifier.threshold == small.classifier.threshold
    assert big.info["fine_tuned_from"]["model"] == "builtin:cnn600l"
    assert len(big.info["clips"]) == 800 and set(small.info["clips"]) < set(big.info["clips"])
    assert big.info["made_by"][:len(small.info["made_by"])] == small.info["made_by"]
    for k, v in small.localiser.weights.items():  # the windows it learnt on were cut through this one
        np.testing.assert_array_equal(big.localiser.weights[k], v)
    assert any(not np.array_equal(big.classifier.weights_[k], v) for k, v in small.classifier.weights_.items())


@pytest.mark.parametrize("name", ["cnn800l", "cnn600l", "cnn600", "cnn400", "cnn200"])
def test_a_builtin_model_detects_most_gestures_of_renders_it_was_not_trained_on(name, synthetic_clips, tmp_path):
    # The test clips are rendered from seeds of their own (tests/conftest.py), not those of the
    # models' training clips; on 245 such held-out segments cnn800l detected 91.4 % with 0.45
    # false alarms per minute, cnn600l 91.0 % with 0.36, cnn600 89.8 % with 0.54, cnn400 88.6 % with 1.35 and cnn200 86.9 % with 1.71
    # (docs/gestures.md, "The built-in models"). The floor here is far below that: it fails when the file, the format or the
    # pipeline stop fitting one another.
    report = evaluate(load_model(BUILTIN + name), synthetic_clips, tmp_path / "r", progress=False,
                      log=lambda *a: None)
    assert report["segments"] == 10
    assert report["mean_detection_rate"] >= 0.6
    assert report["false_alarms_per_minute"] <= 6.0
