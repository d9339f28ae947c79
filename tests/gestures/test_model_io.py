import json
import zipfile

import numpy as np
import pytest

from handcoach.gestures import MODEL_VERSION, GestureRecognizer, load_model, save_model


def test_a_saved_model_is_written_at_exactly_the_path_and_reloads_identically(synth_model, tmp_path):
    path = save_model(synth_model, tmp_path / "model")
    assert path == tmp_path / "model" and path.is_file()
    assert [p.name for p in tmp_path.iterdir()] == ["model"]  # no suffix added, no temp left
    m = load_model(path)
    np.testing.assert_array_equal(m.classifier.coef_, synth_model.classifier.coef_)
    assert m.config == synth_model.config
    X = np.random.default_rng(0).random((4, m.descriptor.n_output_features))
    np.testing.assert_array_equal(m.classifier.predict(X), synth_model.classifier.predict(X))


def test_the_model_file_holds_no_pickled_object(synth_model, tmp_path):
    path = save_model(synth_model, tmp_path / "m.npz")
    with np.load(path, allow_pickle=False) as z:  # would raise on any object array
        assert {"header", "coef", "intercept", "classes", "gestures"} <= set(z.files)
        assert all(z[k].dtype != object for k in z.files)


def test_a_file_that_is_not_a_model_gets_a_clear_error(tmp_path):
    bad = tmp_path / "notes.json"
    bad.write_text('{"hello": 1}')
    with pytest.raises(ValueError, match="notes.json: not a handcoach gesture model"):
        load_model(bad)
    other = tmp_path / "other.npz"
    np.savez(other, a=np.zeros(3))
    with pytest.raises(ValueError, match="other.npz: not a handcoach gesture model"):
        load_model(other)


def test_a_pickled_array_is_refused_not_unpickled(tmp_path):
    path = tmp_path / "evil.npz"
    np.savez(path, header=np.array([{"format": "x"}], dtype=object))
    with pytest.raises(ValueError, match="evil.npz: not a handcoach gesture model"):
        load_model(path)


def test_a_model_of_another_format_version_names_both_versions(synth_model, tmp_path):
    path = save_model(synth_model, tmp_path / "model")
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    header = json.loads(arrays["header"].tobytes())
    header["version"] = MODEL_VERSION + 1
    arrays["header"] = np.frombuffer(json.dumps(header).encode(), np.uint8)
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)
    with pytest.raises(ValueError, match=f"version {MODEL_VERSION + 1}.*reads version {MODEL_VERSION}"):
        load_model(path)


def test_a_missing_model_is_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError, match="nope"):
        load_model(tmp_path / "nope")


def _rewrite_arrays(path, edit):
    """The model file at ``path`` written again with ``edit(arrays)`` applied to its arrays."""
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    edit(arrays)
    with zipfile.ZipFile(path, "w") as zf:
        for k, v in arrays.items():
            with zf.open(k + ".npy", "w") as fh:
                np.lib.format.write_array(fh, v)


def test_damaged_weights_are_reported(synth_model, tmp_path):
    path = save_model(synth_model, tmp_path / "model")
    _rewrite_arrays(path, lambda a: a.update(coef=a["coef"][:, :5]))
    with pytest.raises(ValueError, match="damaged gesture model"):
        load_model(path)


def _rewrite_header(path, edit):
    def header(arrays):
        h = json.loads(arrays["header"].tobytes().decode("utf-8"))
        edit(h)
        arrays["header"] = np.frombuffer(json.dumps(h).encode("utf-8"), dtype=np.uint8)

    _rewrite_arrays(path, header)


def test_a_model_from_a_newer_handcoach_is_named_as_such_not_as_damaged(synth_model, tmp_path):
    path = save_model(synth_model, tmp_path / "model")

    def newer(header):
        header["handcoach_version"] = "99.0"
        header["descriptor"]["future_setting"] = 1

    _rewrite_header(path, newer)
    with pytest.raises(ValueError, match=r"written by handcoach 99\.0, which this handcoach .* cannot read") as err:
        load_model(path)
    assert "future_setting" in str(err.value) and "damaged" not in str(err.value)
    # the same unknown setting in a file of this very version: damaged
    _rewrite_header(path, lambda h: h.update(handcoach_version=__import__("handcoach").__version__))
    with pytest.raises(ValueError, match="damaged gesture model"):
        load_model(path)


def test_a_recogniser_takes_only_a_model():
    with pytest.raises(TypeError, match="GestureModel"):
        GestureRecognizer("model.npz")


def _drop_header_field(path, section, key):
    """Rewrite a saved model as a version without ``header[section][key]`` would have saved it."""
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    header = json.loads(arrays["header"].tobytes())
    del header[section][key]
    arrays["header"] = np.frombuffer(json.dumps(header).encode(), np.uint8)
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)


def test_a_model_saved_before_per_track_holds_keeps_decoding_the_best_track(synth_model, tmp_path):
    from handcoach.gestures import HoldDecoder, TrackHolds

    path = save_model(synth_model, tmp_path / "model")
    assert isinstance(GestureRecognizer(load_model(path)).decoder, TrackHolds)
    _drop_header_field(path, "config", "per_track_holds")
    old = load_model(path)
    assert old.config.per_track_holds is False
    assert type(GestureRecognizer(old).decoder) is HoldDecoder


def test_a_steady_model_decodes_at_its_own_threshold_and_the_default_frame_by_frame(synth_model, tmp_path):
    import dataclasses

    from handcoach.gestures.pipeline import STEADY_DECODER

    path = save_model(synth_model, tmp_path / "model")
    default = GestureRecognizer(load_model(path)).decoder
    assert not default.steady and default.k == 4
    steady = dataclasses.replace(synth_model, config=dataclasses.replace(
        synth_model.config, decoder=dict(STEADY_DECODER)))
    path = save_model(steady, tmp_path / "steady")
    dec = GestureRecognizer(load_model(path)).decoder
    assert dec.steady and dec.k == 6
    assert dec.threshold == pytest.approx(float(synth_model.classifier.threshold))


@pytest.mark.parametrize("setting, value, before", [("hog_cell", 8, 0), ("ternary", 3.0, 0.0)])
def test_a_model_with_a_descriptor_setting_reloads_identically_and_one_saved_before_it_reads_lbp_only(
        synth_model, tmp_path, setting, value, before):
    import copy
    import dataclasses

    from handcoach.gestures import LBPTransformer

    assert getattr(synth_model.descriptor, setting) == before  # train_model's default: LBP only
    side = synth_model.config.window_side
    desc = LBPTransformer(window_shape=(side, side), **{setting: value}).fit(np.zeros((1, side * side), np.uint8))
    clf = copy.deepcopy(synth_model.classifier)
    extra = desc.n_output_features - clf.coef_.shape[1]
    clf.coef_ = np.hstack([clf.coef_, np.random.default_rng(0).normal(size=(len(clf.coef_), extra))])
    clf._prepare()
    path = save_model(dataclasses.replace(synth_model, descriptor=desc, classifier=clf), tmp_path / setting)
    m = load_model(path)
    assert getattr(m.descriptor, setting) == value
    assert m.descriptor.n_output_features == desc.n_output_features
    w = np.random.default_rng(1).integers(0, 256, (side, side)).astype(np.uint8)
    np.testing.assert_array_equal(m.descriptor.describe(w), desc.describe(w))

    path = save_model(synth_model, tmp_path / "old")
    _drop_header_field(path, "descriptor", setting)
    old = load_model(path)
    assert getattr(old.descriptor, setting) == before
    assert old.descriptor.n_output_features == synth_model.classifier.coef_.shape[1]


def test_a_box_scorer_is_saved_and_read_back_and_a_damaged_one_is_named(synth_box_model, synth_model, tmp_path):
    path = save_model(synth_box_model, tmp_path / "model")
    back = load_model(path)
    np.testing.assert_array_equal(back.box_scorer, synth_box_model.box_scorer)
    assert load_model(save_model(synth_model, tmp_path / "plain")).box_scorer is None
    _rewrite_arrays(path, lambda a: a.update(box_scorer=a["box_scorer"][:-3]))
    with pytest.raises(ValueError, match="model.*damaged gesture model.*box scorer"):
        load_model(path)
