import json

import numpy as np
import pytest

from handcoach.cli import main


def test_train_then_evaluate_from_the_command_line(synth_clips, tmp_path, capsys):
    model = tmp_path / "model"
    assert main(["train-gestures", str(synth_clips), "-o", str(model), "--folds", "2", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "cross-validation (2 folds grouped by clip)" in out and "chosen: C=" in out
    assert model.is_file() and not (tmp_path / "model.work").exists()  # its work folder is gone
    report = tmp_path / "report"
    assert main(["evaluate-gestures", str(model), str(synth_clips), "--report", str(report), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "mean detection rate" in out and "false alarms" in out and "frames/s" in out
    assert json.loads((report / "report.json").read_text())["clips"] == 5


def test_train_gestures_steady_writes_a_steady_decoder_cross_validated_over_the_wider_grid(synth_clips, tmp_path, capsys):
    from handcoach.gestures import load_model
    from handcoach.gestures.pipeline import STEADY_DECODER

    model = tmp_path / "model"
    assert main(["train-gestures", str(synth_clips), "-o", str(model), "--folds", "2", "--quiet",
                 "--steady"]) == 0
    out = capsys.readouterr().out
    assert "threshold=0.75" in out  # the grid reaches the higher thresholds a run's mean needs
    assert load_model(model).config.decoder == STEADY_DECODER


def test_an_empty_clip_folder_is_a_one_line_error(tmp_path, capsys):
    (tmp_path / "clips").mkdir()
    assert main(["train-gestures", str(tmp_path / "clips"), "-o", str(tmp_path / "m")]) == 2
    err = capsys.readouterr().err
    assert "train-gestures: error:" in err and "no clips" in err
    assert not (tmp_path / "m").exists()


def test_evaluating_with_a_file_that_is_not_a_model_names_it(synth_clips, tmp_path, capsys):
    junk = tmp_path / "junk.bin"
    junk.write_bytes(b"\x00\x01 not a model")
    assert main(["evaluate-gestures", str(junk), str(synth_clips), "--report", str(tmp_path / "r")]) == 2
    assert "junk.bin: not a handcoach gesture model" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


def test_a_corrupt_video_in_the_folder_is_named(synth_clips, tmp_path, capsys):
    import shutil

    folder = tmp_path / "clips"
    shutil.copytree(synth_clips, folder)
    (folder / "c1.mkv").write_bytes(b"garbage")
    assert main(["train-gestures", str(folder), "-o", str(tmp_path / "m")]) == 2
    assert "c1.mkv" in capsys.readouterr().err
    assert not (tmp_path / "m").exists()


def test_a_negative_jitter_is_a_one_line_error(synth_clips, tmp_path, capsys):
    assert main(["train-gestures", str(synth_clips), "-o", str(tmp_path / "m"), "--jitter", "-1"]) == 2
    err = capsys.readouterr().err
    assert "--jitter must be >= 0" in err and "Got -1" in err
    assert not (tmp_path / "m").exists()


def test_a_negative_hog_cell_is_a_one_line_error(synth_clips, tmp_path, capsys):
    assert main(["train-gestures", str(synth_clips), "-o", str(tmp_path / "m"), "--hog-cell", "-1"]) == 2
    err = capsys.readouterr().err
    assert "--hog-cell must be >= 0" in err and "Got -1" in err
    assert not (tmp_path / "m").exists()


def _evaluate_and_save(synth_model, synth_clips, tmp_path, capsys, *options):
    """Save ``synth_model``, run evaluate-gestures on it with ``options`` and ``--save-model``:
    (MODEL's path, its bytes before, the saved model's path, what was printed)."""
    from handcoach.gestures import save_model

    model = save_model(synth_model, tmp_path / "model")
    before = model.read_bytes()
    out = tmp_path / "model_saved"
    assert main(["evaluate-gestures", str(model), str(synth_clips), "--report", str(tmp_path / "r"),
                 *options, "--save-model", str(out), "--quiet"]) == 0
    return model, before, out, capsys.readouterr().out


def test_evaluating_at_another_threshold_can_save_that_model_and_keeps_the_original(synth_clips, synth_model,
                                                                                    tmp_path, capsys):
    from handcoach.gestures import load_model

    model, before, out, printed = _evaluate_and_save(synth_model, synth_clips, tmp_path, capsys,
                                                     "--threshold", "1.25")
    assert "running at the 'none' threshold 1.25" in printed and f"wrote {out}" in printed
    strict = load_model(out)
    assert strict.classifier.threshold == 1.25
    assert strict.info["threshold_set"]["was"] == float(synth_model.classifier.threshold)
    assert json.loads((tmp_path / "r" / "report.json").read_text())["model"]["threshold"] == 1.25
    assert model.read_bytes() == before  # MODEL itself is untouched
    np_coef = strict.classifier.coef_ - synth_model.classifier.coef_
    assert not np_coef.any()  # only the threshold changed


def test_evaluate_gestures_k_and_release_run_and_save_another_hold_decoder(synth_clips, synth_model,
                                                                           tmp_path, capsys):
    from handcoach.gestures import load_model

    model, before, out, printed = _evaluate_and_save(synth_model, synth_clips, tmp_path, capsys,
                                                     "--k", "6", "--release", "5")
    assert "k = 6 (the model's: 4)" in printed and "release = 5 (the model's: 3)" in printed
    assert f"wrote {out} (the model with k 6, release 5)" in printed
    k6 = load_model(out)
    assert k6.config.decoder == {**synth_model.config.decoder, "k": 6, "release": 5}
    assert k6.info["decoder_set"]["was"] == {"k": 4, "release": 3}
    assert k6.classifier.threshold == synth_model.classifier.threshold
    assert model.read_bytes() == before
    r = json.loads((tmp_path / "r" / "report.json").read_text())
    assert {p["k"] for p in r["operating_points"]} == {6}
    assert 4 in {p["k"] for p in r["hold_points"]}  # the model's old k is one of the other curves
    for bad in (["--k", "0"], ["--release", "-2"]):
        assert main(["evaluate-gestures", str(model), str(synth_clips), "--report", str(tmp_path / "r2")]
                    + bad) == 2
        assert f"{bad[0]} must be a whole number of frames >= 1. Got {bad[1]}" in capsys.readouterr().err
    assert not (tmp_path / "r2").exists()


def test_evaluate_gestures_other_track_k_runs_and_saves_it_and_is_checked(synth_clips, synth_model, tmp_path,
                                                                         capsys):
    import dataclasses

    from handcoach.gestures import load_model, save_model

    model, before, out, printed = _evaluate_and_save(synth_model, synth_clips, tmp_path, capsys,
                                                     "--other-track-k", "6")
    assert "other tracks' holds after 6 frames" in printed and "(the model's: k on every track)" in printed
    assert f"wrote {out} (the model with other tracks' holds after 6 frames)" in printed
    held = load_model(out)
    assert held.config.other_track_k == 6 and held.config.decoder == synth_model.config.decoder
    assert held.info["decoder_set"]["other_track_k"] == 6 and held.info["decoder_set"]["was"] == {"other_track_k": None}
    assert model.read_bytes() == before
    report = str(tmp_path / "r2")
    assert main(["evaluate-gestures", str(model), str(synth_clips), "--report", report,
                 "--other-track-k", "3"]) == 2  # below the model's k = 4
    assert "--other-track-k must be a whole number of frames >= the hold's k (4). Got 3" in capsys.readouterr().err
    assert main(["evaluate-gestures", str(out), str(synth_clips), "--report", str(tmp_path / "r8"), "--k", "8",
                 "--save-model", str(tmp_path / "k8"), "--quiet"]) == 0
    assert "other tracks' holds after 12 frames (the model's 6 scaled with k)" in capsys.readouterr().out
    assert load_model(tmp_path / "k8").config.other_track_k == 12
    one = save_model(dataclasses.replace(synth_model, config=dataclasses.replace(
        synth_model.config, per_track_holds=False)), tmp_path / "one")
    assert main(["evaluate-gestures", str(one), str(synth_clips), "--report", report, "--other-track-k", "6"]) == 2
    assert "decodes the best track only" in capsys.readouterr().err
    assert not (tmp_path / "r2").exists()


def test_evaluate_gestures_localiser_feedback_runs_and_saves_it_and_needs_a_localiser(synth_clips, synth_model,
                                                                                     tmp_path, capsys):
    import dataclasses

    from handcoach.gestures import load_model
    from test_localiser import _constant_localiser

    with_loc = dataclasses.replace(synth_model, localiser=_constant_localiser([0.1, 0.0, 0.0, 0.0]))
    model, before, out, printed = _evaluate_and_save(with_loc, synth_clips, tmp_path, capsys,
                                                     "--localiser-feedback")
    assert "fused into the tracks' Kalman filters" in printed and "the localiser's boxes fed back" in printed
    assert load_model(out).localiser.feedback is True and load_model(model).localiser.feedback is False
    assert model.read_bytes() == before
    plain = tmp_path / "plain"
    from handcoach.gestures import save_model

    save_model(synth_model, plain)
    assert main(["evaluate-gestures", str(plain), str(synth_clips), "--report", str(tmp_path / "r2"),
                 "--localiser-feedback"]) == 2
    assert f"--localiser-feedback: {plain} has no box localiser" in capsys.readouterr().err
    assert not (tmp_path / "r2").exists()


def test_evaluate_gestures_dark_threshold_runs_and_saves_it_and_names_a_bad_value(synth_clips, synth_model,
                                                                                 tmp_path, capsys):
    from handcoach.gestures import GestureRecognizer, load_model

    model, before, out, printed = _evaluate_and_save(synth_model, synth_clips, tmp_path, capsys,
                                                     "--dark-threshold", "12")
    assert "motion threshold down to 12 grey levels" in printed and "dark threshold 12" in printed
    dark = load_model(out)
    assert "dark_threshold" not in synth_model.config.motion  # not the default
    assert dark.config.motion == {**synth_model.config.motion, "dark_threshold": 12.0}
    assert GestureRecognizer(dark).finder.motion.dark_threshold == 12.0
    assert load_model(model).config.motion == synth_model.config.motion and model.read_bytes() == before
    assert main(["evaluate-gestures", str(model), str(synth_clips), "--report", str(tmp_path / "r2"),
                 "--dark-threshold", "40"]) == 2  # above the threshold of 22 it falls from
    assert "'dark_threshold' parameter of MotionROI" in capsys.readouterr().err
    assert not (tmp_path / "r2").exists()


def test_evaluate_gestures_mirror_reads_runs_and_saves_them(synth_clips, synth_model, tmp_path, capsys):
    from handcoach.gestures import load_model

    model, before, out, printed = _evaluate_and_save(synth_model, synth_clips, tmp_path, capsys, "--mirror-reads")
    assert "read as it is and mirrored" in printed and "mirrored reads" in printed
    assert load_model(out).config.mirror_reads and not load_model(model).config.mirror_reads
    assert model.read_bytes() == before
    once = json.loads((tmp_path / "r" / "report.json").read_text())
    assert main(["evaluate-gestures", str(model), str(synth_clips), "--report", str(tmp_path / "r1"), "--quiet"]) == 0
    # the same tracks, read otherwise: the frames' scores (and so the operating points) differ
    assert json.loads((tmp_path / "r1" / "report.json").read_text())["operating_points"] != once["operating_points"]


def test_evaluate_gestures_smooth_runs_and_saves_it_and_names_a_bad_value(synth_clips, synth_model, tmp_path,
                                                                           capsys):
    from handcoach.gestures import load_model

    model, before, out, printed = _evaluate_and_save(synth_model, synth_clips, tmp_path, capsys, "--smooth", "0.7")
    assert "smoothed over its frames (weight 0.7 of the last; the model's: 0)" in printed
    assert "scores smoothed by 0.7" in printed
    assert load_model(out).config.smooth == 0.7 and load_model(model).config.smooth == 0.0
    assert model.read_bytes() == before
    smoothed = json.loads((tmp_path / "r" / "report.json").read_text())
    assert main(["evaluate-gestures", str(model), str(synth_clips), "--report", str(tmp_path / "r1"), "--quiet"]) == 0
    # the same clips read with their scores smoothed: other operating points
    assert json.loads((tmp_path / "r1" / "report.json").read_text())["operating_points"] != smoothed["operating_points"]
    for bad in ("1", "-0.2", "nan"):
        assert main(["evaluate-gestures", str(model), str(synth_clips), "--report", str(tmp_path / "r2"),
                     "--smooth", bad]) == 2
        assert "--smooth must be a number in [0, 1)" in capsys.readouterr().err
    assert not (tmp_path / "r2").exists()


def test_train_gestures_mirror_reads_is_saved_in_the_model(synth_clips, tmp_path):
    from handcoach.gestures import load_model

    model = tmp_path / "model"
    assert main(["train-gestures", str(synth_clips), "-o", str(model), "--folds", "2", "--quiet",
                 "--mirror-reads"]) == 0
    assert load_model(model).config.mirror_reads is True


def test_save_model_needs_a_threshold_and_a_new_file(synth_clips, synth_model, tmp_path, capsys):
    from handcoach.gestures import save_model

    model = save_model(synth_model, tmp_path / "model")
    assert main(["evaluate-gestures", str(model), str(synth_clips), "--report", str(tmp_path / "r"),
                 "--save-model", str(tmp_path / "m2")]) == 2
    assert "give --threshold" in capsys.readouterr().err
    assert main(["evaluate-gestures", str(model), str(synth_clips), "--report", str(tmp_path / "r"),
                 "--threshold", "1", "--save-model", str(model)]) == 2
    assert "is MODEL itself" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


def test_train_gestures_ternary_writes_a_model_of_ternary_patterns(synth_clips, tmp_path, capsys):
    from handcoach.gestures import load_model

    model = tmp_path / "model"
    assert main(["train-gestures", str(synth_clips), "-o", str(model), "--folds", "2", "--quiet",
                 "--ternary", "3"]) == 0
    m = load_model(model)
    assert m.descriptor.ternary == 3.0
    assert m.classifier.coef_.shape[1] == m.descriptor.n_output_features  # upper and lower codes
    report = tmp_path / "report"
    assert main(["evaluate-gestures", str(model), str(synth_clips), "--report", str(report), "--quiet"]) == 0


def test_train_gestures_no_light_gain_is_saved_in_the_model_and_used_by_its_recogniser(synth_clips, tmp_path):
    from handcoach.gestures import GestureRecognizer, load_model

    model = tmp_path / "model"
    assert main(["train-gestures", str(synth_clips), "-o", str(model), "--folds", "2", "--quiet",
                 "--no-light-gain"]) == 0
    m = load_model(model)
    assert m.config.motion == {"gain": False}
    assert GestureRecognizer(m).finder.motion.gain is False
    report = tmp_path / "report"
    assert main(["evaluate-gestures", str(model), str(synth_clips), "--report", str(report), "--quiet"]) == 0


def test_train_gestures_dark_threshold_is_saved_in_the_model_and_a_bad_one_writes_nothing(synth_clips, tmp_path,
                                                                                         capsys):
    from handcoach.gestures import GestureRecognizer, load_model

    model = tmp_path / "model"
    assert main(["train-gestures", str(synth_clips), "-o", str(model), "--folds", "2", "--quiet",
                 "--dark-threshold", "12"]) == 0
    m = load_model(model)
    assert m.config.motion == {"gain": True, "dark_threshold": 12.0}
    assert GestureRecognizer(m).finder.motion.dark_threshold == 12.0
    assert main(["train-gestures", str(synth_clips), "-o", str(tmp_path / "m2"), "--dark-threshold", "-1"]) == 2
    assert "'dark_threshold' parameter of MotionROI" in capsys.readouterr().err
    assert not (tmp_path / "m2").exists()


def test_a_ternary_threshold_out_of_range_is_a_one_line_error(synth_clips, tmp_path, capsys):
    assert main(["train-gestures", str(synth_clips), "-o", str(tmp_path / "m"), "--ternary", "-2"]) == 2
    err = capsys.readouterr().err
    assert "--ternary must be in [0, 256)" in err and "Got -2" in err
    assert not (tmp_path / "m").exists()


def test_train_gestures_cnn_without_pytorch_says_how_to_install_it_and_writes_nothing(synth_clips, tmp_path,
                                                                                      capsys, no_torch):
    model = tmp_path / "model"
    assert main(["train-gestures", str(synth_clips), "-o", str(model), "--quiet", "--classifier", "cnn"]) == 2
    assert "needs PyTorch" in capsys.readouterr().err
    assert not model.exists()


def test_train_gestures_localiser_without_pytorch_says_how_to_install_it_and_writes_nothing(synth_clips, tmp_path,
                                                                                            capsys, no_torch):
    model = tmp_path / "model"
    assert main(["train-gestures", str(synth_clips), "-o", str(model), "--quiet", "--localiser"]) == 2
    assert "--localiser needs PyTorch" in capsys.readouterr().err
    assert not model.exists()


def test_train_gestures_localiser_epochs_is_refused_without_the_localiser(synth_clips, tmp_path, capsys):
    assert main(["train-gestures", str(synth_clips), "-o", str(tmp_path / "m"), "--localiser-epochs", "3"]) == 2
    assert "--localiser-epochs is a setting of --localiser" in capsys.readouterr().err


def test_train_gestures_localiser_from_cuts_through_another_models_localiser_and_keeps_it(synth_clips, synth_model,
                                                                                          tmp_path, capsys):
    import dataclasses

    from handcoach.gestures import load_model, save_model
    from test_localiser import _constant_localiser

    loc = _constant_localiser([0.1, 0.0, np.log(0.9), np.log(0.9)], view="grey")
    source = save_model(dataclasses.replace(synth_model, localiser=loc), tmp_path / "source")
    model = tmp_path / "model"
    assert main(["train-gestures", str(synth_clips), "-o", str(model), "--quiet", "--localiser-from", str(source),
                 "--threshold", "0", "--C", "0.1"]) == 0
    back = load_model(model).localiser
    assert back.view == "grey"
    for k, v in loc.weights.items():
        np.testing.assert_array_equal(back.weights[k], v)
    # another hold decoder cuts the same windows: accepted
    assert main(["train-gestures", str(synth_clips), "-o", str(tmp_path / "k6"), "--quiet", "--localiser-from",
                 str(source), "--k", "6", "--threshold", "0", "--C", "0.1"]) == 0
    assert load_model(tmp_path / "k6").localiser.view == "grey"
    capsys.readouterr()
    # fitted with other stage settings: named, nothing written
    other = tmp_path / "other"
    assert main(["train-gestures", str(synth_clips), "-o", str(other), "--quiet", "--localiser-from", str(source),
                 "--dark-threshold", "12", "--threshold", "0", "--C", "0.1"]) == 2
    err = capsys.readouterr().err
    assert "other recogniser settings (motion" in err and "--dark-threshold" in err
    assert not other.exists()
    plain = save_model(synth_model, tmp_path / "plain")
    assert main(["train-gestures", str(synth_clips), "-o", str(other), "--localiser-from", str(plain)]) == 2
    assert f"{plain} has no box localiser" in capsys.readouterr().err
    assert main(["train-gestures", str(synth_clips), "-o", str(other), "--localiser-from", str(source),
                 "--localiser"]) == 2
    assert "give one of them" in capsys.readouterr().err
    assert not other.exists()


def test_train_gestures_localiser_writes_a_model_that_carries_it(synth_clips, tmp_path, capsys):
    pytest.importorskip("torch")
    model = tmp_path / "model"
    assert main(["train-gestures", str(synth_clips), "-o", str(model), "--quiet", "--localiser",
                 "--localiser-epochs", "2", "--threshold", "0", "--C", "0.1"]) == 0
    assert "localiser:" in capsys.readouterr().out
    from handcoach.gestures import load_model

    loc = load_model(model).localiser
    assert loc is not None and loc.info["epochs"] == 2 and loc.info["examples"] > 100


def test_localiser_for_adds_a_localiser_to_a_model_and_keeps_its_classifier(synth_clips, synth_model, tmp_path, capsys):
    pytest.importorskip("torch")
    import numpy as np

    from handcoach.gestures import load_model, save_model
    from handcoach.gestures.localiser import CHANNELS

    base = save_model(synth_model, tmp_path / "base")
    out = tmp_path / "with_loc"
    assert main(["train-gestures", str(synth_clips), "-o", str(out), "--quiet", "--localiser-for", str(base),
                 "--localiser-epochs", "2"]) == 0
    assert f"wrote {out} ({base} with a localiser)" in capsys.readouterr().out
    model = load_model(out)
    assert model.localiser is not None and model.localiser.info["epochs"] == 2
    assert model.localiser.channels == CHANNELS == (8, 16, 32)
    np.testing.assert_array_equal(model.classifier.coef_, synth_model.classifier.coef_)
    assert load_model(base).localiser is None


def test_localiser_for_cuts_on_several_workers_and_keeps_the_examples_in_the_work_folder(synth_clips, synth_model,
                                                                                      tmp_path, capsys):
    pytest.importorskip("torch")
    from handcoach.gestures import save_model

    base = save_model(synth_model, tmp_path / "base")
    work = tmp_path / "w"
    args = ["train-gestures", str(synth_clips), "--quiet", "--localiser-for", str(base), "--localiser-epochs", "1",
            "--work", str(work), "--workers", "2"]
    assert main(args + ["-o", str(tmp_path / "a")]) == 0
    entries = sorted((work / "contexts").glob("*.npz"))
    assert len(entries) >= 2
    capsys.readouterr()
    # the same fit again: no clip is cut again
    assert main(args + ["-o", str(tmp_path / "b")]) == 0
    assert f"the windows of {len(entries)} of {len(entries)} clips were cut before; cutting 0" in capsys.readouterr().out
    assert sorted((work / "contexts").glob("*.npz")) == entries

def test_localiser_channels_that_are_malformed_or_without_a_new_fit_are_refused(synth_clips, synth_model, tmp_path,
                                                                               capsys):
    from handcoach.gestures import save_model

    base = save_model(synth_model, tmp_path / "base")
    out = tmp_path / "small"
    for bad in ("8,16", "8,0,32", "a,b,c"):
        with pytest.raises(SystemExit):
            main(["train-gestures", str(synth_clips), "-o", str(out), "--localiser-for", str(base),
                  "--localiser-channels", bad])
        assert "expected three ints >= 1" in capsys.readouterr().err
    assert main(["train-gestures", str(synth_clips), "-o", str(out), "--localiser-channels", "8,16,32"]) == 2
    assert "--localiser-channels is a setting of --localiser" in capsys.readouterr().err
    assert main(["train-gestures", str(synth_clips), "-o", str(out), "--localiser-from", str(base),
                 "--localiser-channels", "8,16,32"]) == 2
    assert "settings of a new fit; --localiser-from reuses a fitted localiser" in capsys.readouterr().err
    assert not out.exists()


def test_localiser_channels_fits_a_localiser_of_those_filters(synth_clips, synth_model, tmp_path):
    pytest.importorskip("torch")
    from handcoach.gestures import load_model, save_model

    base = save_model(synth_model, tmp_path / "base")
    out = tmp_path / "small"
    assert main(["train-gestures", str(synth_clips), "-o", str(out), "--quiet", "--localiser-for", str(base),
                 "--localiser-epochs", "1", "--localiser-channels", "4,8,8"]) == 0
    loc = load_model(out).localiser
    assert loc.channels == (4, 8, 8)
    assert loc.weights["conv1.w"].shape == (4, 2 * 5 * 5) and loc.weights["dense.w"].shape == (8 * 6 * 6, 128)


def test_localiser_for_refuses_the_settings_of_a_whole_training_and_needs_pytorch(synth_clips, synth_model, tmp_path,
                                                                                  capsys, no_torch):
    from handcoach.gestures import save_model

    base = save_model(synth_model, tmp_path / "base")
    out = tmp_path / "out"
    assert main(["train-gestures", str(synth_clips), "-o", str(out), "--localiser-for", str(base),
                 "--classifier", "cnn"]) == 2
    assert "--localiser-for trains a localiser only" in capsys.readouterr().err
    assert main(["train-gestures", str(synth_clips), "-o", str(out), "--localiser-for", str(base),
                 "--workers", "0"]) == 2
    assert "--workers must be >= 1. Got 0" in capsys.readouterr().err
    (tmp_path / "file").write_text("x")
    assert main(["train-gestures", str(synth_clips), "-o", str(out), "--localiser-for", str(base),
                 "--work", str(tmp_path / "file")]) == 2
    assert "file: is a file; --work takes a folder" in capsys.readouterr().err
    assert main(["train-gestures", str(synth_clips), "-o", str(out), "--localiser-for", str(base)]) == 2
    assert "--localiser-for needs PyTorch" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize("option", [["--epochs", "3"], ["--no-mirror"]])
def test_train_gestures_cnn_settings_are_refused_without_the_cnn(option, synth_clips, tmp_path, capsys):
    assert main(["train-gestures", str(synth_clips), "-o", str(tmp_path / "m"), *option]) == 2
    assert f"{option[0]} is a setting of --classifier cnn" in capsys.readouterr().err
    assert not (tmp_path / "m").exists()


def test_train_gestures_cnn_writes_a_cnn_model_that_evaluate_gestures_runs(synth_clips, tmp_path, capsys):
    import pytest

    pytest.importorskip("torch")
    from handcoach.gestures import load_model
    from handcoach.gestures.cnn import WindowCNN

    model = tmp_path / "model"
    assert main(["train-gestures", str(synth_clips), "-o", str(model), "--folds", "2", "--quiet",
                 "--classifier", "cnn", "--epochs", "3", "--no-mirror"]) == 0
    out = capsys.readouterr().out
    assert "chosen: threshold=" in out and "C=" not in out
    m = load_model(model)
    assert isinstance(m.classifier, WindowCNN) and m.classifier.epochs == 3 and m.classifier.mirror is False
    report = tmp_path / "report"
    assert main(["evaluate-gestures", str(model), str(synth_clips), "--report", str(report), "--quiet"]) == 0
    r = json.loads((report / "report.json").read_text())
    assert r["model"]["classifier"] == "cnn"
    assert [p["threshold"] for p in r["operating_points"]][-1] == 14.0  # the CNN's logit scale


def test_evaluating_several_folders_gives_one_pooled_report_with_each_folders_figures(synth_clips, synth_model,
                                                                                    tmp_path, capsys):
    import csv
    import shutil

    from handcoach.gestures import save_model

    model = save_model(synth_model, tmp_path / "model")
    folders = {"a": ("c0", "c1", "empty"), "b": ("c2", "c0")}  # both hold a c0: names collide
    for name, stems in folders.items():
        (tmp_path / name).mkdir()
        for stem in stems:
            for f in synth_clips.glob(stem + ".*"):
                shutil.copy(f, tmp_path / name / f.name)
    single = {}
    for name in folders:
        assert main(["evaluate-gestures", str(model), str(tmp_path / name), "--report",
                     str(tmp_path / f"r{name}"), "--quiet"]) == 0
        single[name] = json.loads((tmp_path / f"r{name}" / "report.json").read_text())
    capsys.readouterr()
    assert main(["evaluate-gestures", str(model), str(tmp_path / "a"), str(tmp_path / "b"), "--report",
                 str(tmp_path / "pooled"), "--quiet"]) == 0
    printed = capsys.readouterr().out
    pooled = json.loads((tmp_path / "pooled" / "report.json").read_text())
    assert pooled["clips"] == 5
    for key in ("segments", "false_alarms", "frames"):
        assert pooled[key] == single["a"][key] + single["b"][key]
    assert pooled["minutes"] == pytest.approx(single["a"]["minutes"] + single["b"]["minutes"])
    for name in folders:
        assert pooled["conditions"]["folder"][str(tmp_path / name)]["segments"] == single[name]["segments"]
        assert f"folder={tmp_path / name}: {len(folders[name])} clips" in printed
    with open(tmp_path / "pooled" / "events.csv") as fh:
        named = {row["clip"] for row in csv.DictReader(fh)}
    assert {"a/c0", "b/c0"} <= named  # each clip's events under a name of its own


def test_train_gestures_at_a_given_threshold_fits_once_without_cross_validation(synth_clips, tmp_path, capsys):
    from handcoach.gestures import load_model

    model = tmp_path / "model"
    assert main(["train-gestures", str(synth_clips), "-o", str(model), "--threshold", "0.25", "--C", "0.03",
                 "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "no cross-validation (asked for none): one fit at C=0.03 threshold=0.25" in out
    assert "folds grouped by clip" not in out and "chosen:" not in out
    m = load_model(model)
    assert m.classifier.threshold == 0.25 and m.classifier.C == 0.03 and m.info["cv"] == []


@pytest.mark.parametrize("argv, message", [
    (["--threshold", "0.25"], "give --C too"),
    (["--C", "0.03"], "--C is used with --threshold only"),
    (["--threshold", "nan", "--C", "0.03"], "--threshold must be a finite number"),
    (["--threshold", "0.25", "--C", "0"], "--C must be a number > 0"),
    (["--threshold", "0.25", "--C", "0.03", "--folds", "3"], "--folds sets the cross-validation that --threshold skips"),
    (["--folds", "1"], "--folds must be >= 2"),
])
def test_train_gestures_threshold_and_c_mistakes_are_one_line_errors(argv, message, synth_clips, tmp_path, capsys):
    model = tmp_path / "model"
    assert main(["train-gestures", str(synth_clips), "-o", str(model), "--quiet", *argv]) == 2
    assert message in capsys.readouterr().err and not model.exists()


def test_train_gestures_with_a_work_folder_cuts_each_clip_once_for_the_runs_that_follow(synth_clips, tmp_path,
                                                                                      capsys):
    from handcoach.gestures import load_model

    work = tmp_path / "w"
    argv = ["train-gestures", str(synth_clips), "--threshold", "0.25", "--C", "0.03", "--quiet",
            "--work", str(work)]
    assert main(argv + ["-o", str(tmp_path / "m1"), "--workers", "2"]) == 0
    first = capsys.readouterr().out
    assert f"kept the cut windows in {work / 'windows'}" in first and "cut before" not in first
    assert len(list((work / "windows").glob("*.npz"))) == 5
    assert main(argv + ["-o", str(tmp_path / "m2")]) == 0
    second = capsys.readouterr().out
    assert "reusing the windows" in second and "the windows of 5 of 5 clips were cut before; cutting 0" in second
    a, b = load_model(tmp_path / "m1"), load_model(tmp_path / "m2")
    assert a.info["windows"] == b.info["windows"]
    assert (a.classifier.coef_ == b.classifier.coef_).all()
    assert main(argv + ["-o", str(tmp_path / "m3"), "--workers", "0"]) == 2
    assert "--workers must be >= 1. Got 0 instead." in capsys.readouterr().err
    assert not (tmp_path / "m3").exists()


def test_box_choice_with_the_cnn_is_a_one_line_error(synth_clips, tmp_path, capsys):
    assert main(["train-gestures", str(synth_clips), "-o", str(tmp_path / "m"), "--box-choice",
                 "--classifier", "cnn"]) == 2
    assert "--box-choice" in capsys.readouterr().err
    assert not (tmp_path / "m").exists()


def test_cnn_channels_are_a_setting_of_a_cnn_and_malformed_ones_are_refused(synth_clips, tmp_path, capsys):
    out = tmp_path / "m"
    assert main(["train-gestures", str(synth_clips), "-o", str(out), "--channels", "8,16,32"]) == 2
    assert "--channels is a setting of --classifier cnn" in capsys.readouterr().err
    for bad in ("8,16", "8,0,32"):
        with pytest.raises(SystemExit):
            main(["train-gestures", str(synth_clips), "-o", str(out), "--classifier", "cnn", "--channels", bad])
        assert "expected three ints >= 1" in capsys.readouterr().err
    assert not out.exists()


def test_cnn_channels_reach_the_network(synth_clips, tmp_path):
    pytest.importorskip("torch")
    from handcoach.gestures import load_model

    out = tmp_path / "small"
    assert main(["train-gestures", str(synth_clips), "-o", str(out), "--quiet", "--classifier", "cnn", "--epochs", "1",
                 "--threshold", "0", "--channels", "4,8,8"]) == 0
    clf = load_model(out).classifier
    assert clf.channels == (4, 8, 8)
    assert clf.weights_["conv1.w"].shape == (4, 2 * 5 * 5) and clf.weights_["conv3.w"].shape == (8, 8 * 3 * 3)


def test_evaluate_gestures_says_how_it_retimes_the_decoder_for_clips_at_another_rate(tmp_path, synth_model, capsys):
    import synth

    from handcoach.gestures import save_model

    folder = tmp_path / "clips15"
    synth.write_clip(folder / "c.mkv", ["positive"], seed=2, n_hold=10, fps=15.0)
    from dataclasses import replace

    k8 = replace(synth_model, config=replace(synth_model.config, decoder={"k": 8, "release": 3}))
    model = save_model(k8, tmp_path / "m")  # trained on 30 fps clips
    assert main(["evaluate-gestures", str(model), str(folder), "--report", str(tmp_path / "r"), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert ("clips at 15 frames/s: the hold decoder runs with k = 4 (the model's 8 at 30 frames/s), release 2 (3): "
            "the same durations") in out
    k4 = save_model(synth_model, tmp_path / "m4")  # k = 4: at 15 fps a hold still needs 4 frames
    assert main(["evaluate-gestures", str(k4), str(folder), "--report", str(tmp_path / "r4"), "--quiet"]) == 0
    assert "runs with k = 4 (the model's 4 at 30 frames/s), release 2 (3) (a hold needs 4 frames at least)" \
        in capsys.readouterr().out
    synth.write_clip(tmp_path / "clips30" / "c.mkv", ["positive"], seed=2, n_hold=10, fps=30.0)
    assert main(["evaluate-gestures", str(model), str(tmp_path / "clips30"), "--report", str(tmp_path / "r30"),
                 "--quiet"]) == 0
    assert "hold decoder runs with" not in capsys.readouterr().out  # at the model's own rate: nothing changes


def test_init_from_an_svm_model_is_refused_by_name(synth_clips, synth_model, tmp_path, capsys):
    from handcoach.gestures import save_model

    svm = save_model(synth_model, tmp_path / "svm")
    assert main(["train-gestures", str(synth_clips), "-o", str(tmp_path / "m"), "--init-from", str(svm)]) == 2
    err = capsys.readouterr().err
    assert f"--init-from: {svm} is a GestureSVMs model" in err and "CNN model" in err
    assert not (tmp_path / "m").exists()


@pytest.mark.parametrize("flags, named", [
    (["--dark-threshold", "5"], "--dark-threshold"),
    (["--no-light-gain"], "--no-light-gain"),
    (["--mirror-reads"], "--mirror-reads"),
    (["--channels", "8,16,32"], "keeps its size"),
])
def test_init_from_refuses_settings_that_would_cut_or_size_it_otherwise(flags, named, synth_clips, tmp_path, capsys):
    assert main(["train-gestures", str(synth_clips), "-o", str(tmp_path / "m"), "--init-from", "builtin:cnn200",
                 *flags]) == 2
    assert named in capsys.readouterr().err
    assert not (tmp_path / "m").exists()


def test_init_from_without_pytorch_says_how_to_install_it_and_writes_nothing(synth_clips, tmp_path, capsys, no_torch):
    assert main(["train-gestures", str(synth_clips), "-o", str(tmp_path / "m"), "--init-from", "builtin:cnn200"]) == 2
    assert "needs PyTorch" in capsys.readouterr().err
    assert not (tmp_path / "m").exists()


def test_a_fine_tuned_model_keeps_its_starts_settings_and_says_where_it_came_from(synth_clips, tmp_path, capsys):
    pytest.importorskip("torch")
    from handcoach.gestures import load_model

    model = tmp_path / "tuned"
    assert main(["train-gestures", str(synth_clips), "-o", str(model), "--init-from", "builtin:cnn200",
                 "--epochs", "1", "--quiet"]) == 0
    start, tuned = load_model("builtin:cnn200"), load_model(model)
    assert tuned.config == start.config  # its decoder, smoothing and rate too
    assert tuned.classifier.threshold == start.classifier.threshold
    assert tuned.classifier.channels == start.classifier.channels
    assert tuned.localiser.weights.keys() == start.localiser.weights.keys()
    for k, v in start.localiser.weights.items():
        np.testing.assert_array_equal(tuned.localiser.weights[k], v)
    assert not np.array_equal(tuned.classifier.weights_["out.w"], start.classifier.weights_["out.w"])
    came = tuned.info["fine_tuned_from"]
    assert came["model"] == "builtin:cnn200" and came["made_by"] == start.info["made_by"]
    assert tuned.info["train_config"]["cnn"]["epochs"] == 1
    assert tuned.info["train_config"]["cnn"]["learning_rate"] == 1e-3
