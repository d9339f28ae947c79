"""The opt-in CNN classifier: numpy forward pass, model files, the pipeline, and (with PyTorch
installed) training and the export of a trained network."""
import json

import numpy as np
import pytest

from handcoach.gestures import GestureRecognizer, load_model, save_model
from handcoach.gestures.cnn import (TORCH_MISSING, PixelWindow, WindowCNN, forward, weight_shapes,
                                    window_inputs)
from handcoach.gestures.model_io import GestureModel

CLASSES = np.array(["negative", "neutral", "none", "positive", "punishment", "reward"])


def _random_cnn(seed=0, side=16, channels=(4, 4, 8), hidden=8, threshold=0.0):
    """A WindowCNN with random weights (what a trained one is, as far as files and pipeline go)."""
    rng = np.random.default_rng(seed)
    clf = WindowCNN(channels=channels, hidden=hidden, threshold=threshold, window_shape=(side, side))
    clf.classes_ = CLASSES
    clf.window_shape_ = (side, side)
    clf.n_features_in_ = side * side
    clf.weights_ = {k: rng.normal(0, 0.5, s).astype(np.float32)
                    for k, s in weight_shapes(channels, hidden, (side, side), len(CLASSES)).items()}
    clf._prepare()
    return clf


def _rewrite_header(path, edit):
    """Rewrite the model file ``path`` with ``edit(header)`` applied to its JSON header."""
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    header = json.loads(arrays["header"].tobytes())
    edit(header)
    arrays["header"] = np.frombuffer(json.dumps(header).encode(), np.uint8)
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)


def _reference_forward(weights, x):
    """Plain loops: same-padded cross-correlation, ReLU, 2x2 max pool; dense layers (NCHW)."""
    for name in ("conv1", "conv2", "conv3"):
        w, b = weights[f"{name}.w"], weights[f"{name}.b"]
        n, c, h, wd = x.shape
        k = int(round((w.shape[1] / c) ** 0.5))
        kern = w.reshape(-1, c, k, k)  # (out, in, ky, kx)
        p = k // 2
        xp = np.pad(x, ((0, 0), (0, 0), (p, p), (p, p)))
        y = np.zeros((n, kern.shape[0], h, wd))
        for i in range(h):
            for j in range(wd):
                patch = xp[:, :, i:i + k, j:j + k]  # n, c, ky, kx
                y[:, :, i, j] = np.einsum("ncyx,ocyx->no", patch, kern) + b
        y = np.maximum(y, 0)
        x = np.array([[[[y[m, o, 2 * i:2 * i + 2, 2 * j:2 * j + 2].max() for j in range(wd // 2)]
                        for i in range(h // 2)] for o in range(y.shape[1])] for m in range(n)])
    x = np.maximum(x.reshape(len(x), -1) @ weights["dense.w"] + weights["dense.b"], 0)
    return x @ weights["out.w"] + weights["out.b"]


def test_the_numpy_forward_pass_matches_a_plain_loop_implementation():
    clf = _random_cnn(side=16)
    X = np.random.default_rng(1).integers(0, 256, (3, 256)).astype(np.float32)
    X[:, :40] = 0  # blanked background
    inp = window_inputs(X, (16, 16))
    np.testing.assert_allclose(forward(clf.weights_, inp), _reference_forward(clf.weights_, inp.astype(np.float64)),
                               rtol=1e-4, atol=1e-4)


def test_window_inputs_standardise_the_hand_and_keep_the_background_zero():
    X = np.zeros((1, 64), np.float32)
    X[0, 10:30] = np.linspace(50, 200, 20)
    inp = window_inputs(X, (8, 8))
    grey, mask = inp[0, 0].ravel(), inp[0, 1].ravel()
    assert mask.sum() == 20 and np.all(grey[mask == 0] == 0)
    assert abs(grey[mask == 1].mean()) < 1e-3 and 0.8 < grey[mask == 1].std() < 1.0


def test_window_inputs_are_the_same_for_each_window_whatever_the_chunking(monkeypatch):
    from handcoach.gestures import cnn

    X = np.random.default_rng(6).integers(0, 256, (10, 64)).astype(np.uint8)
    X[X < 100] = 0
    whole = window_inputs(X, (8, 8))
    monkeypatch.setattr(cnn, "INPUT_CHUNK", 3)  # 10 windows in 4 chunks, the last one short
    np.testing.assert_array_equal(window_inputs(X, (8, 8)), whole)
    one_by_one = np.concatenate([window_inputs(X[i:i + 1], (8, 8)) for i in range(len(X))])
    np.testing.assert_array_equal(whole, one_by_one)
    assert whole.dtype == np.float32 and whole.shape == (10, 2, 8, 8)



def test_view_inputs_standardise_each_square_whole_and_are_the_same_whatever_the_chunking(monkeypatch):
    from handcoach.gestures import cnn

    rng = np.random.default_rng(7)
    greys = rng.integers(0, 256, (10, 8, 8)).astype(np.uint8)
    masks = np.where(rng.random((10, 8, 8)) < 0.4, 255, 0).astype(np.uint8)
    whole = cnn.view_inputs(greys, masks)
    assert whole.dtype == np.float32 and whole.shape == (10, 2, 8, 8)
    g = greys.astype(np.float64)
    expect = (g - g.mean(axis=(1, 2), keepdims=True)) / (g.std(axis=(1, 2), keepdims=True) + 5.0)
    np.testing.assert_allclose(whole[:, 0], expect, rtol=1e-5, atol=1e-5)
    np.testing.assert_array_equal(whole[:, 1], masks >= 128)
    monkeypatch.setattr(cnn, "INPUT_CHUNK", 3)  # 10 squares in 4 chunks, the last one short
    np.testing.assert_array_equal(cnn.view_inputs(greys, masks), whole)
    np.testing.assert_array_equal(cnn.view_inputs(list(greys[:1]), list(masks[:1])), whole[:1])

def test_scores_are_each_gesture_logit_minus_the_none_logit_and_predict_thresholds_them():
    clf = _random_cnn(threshold=0.5)
    X = np.random.default_rng(2).integers(0, 256, (20, 256)).astype(np.float32)
    z = clf.logits(X)
    s = clf.scores(X)
    assert list(clf.gestures_) == ["negative", "neutral", "positive", "punishment", "reward"]
    np.testing.assert_allclose(s, z[:, [0, 1, 3, 4, 5]] - z[:, [2]], rtol=1e-6)
    expect = np.where(s.max(1) >= 0.5, clf.gestures_[s.argmax(1)], "none")
    assert clf.predict(X).tolist() == expect.tolist()


def _cnn_model(synth_model, clf):
    side = clf.window_shape_[0]
    from dataclasses import replace
    config = replace(synth_model.config, window_side=side)
    desc = PixelWindow(window_shape=(side, side)).fit(np.zeros((1, side * side)))
    return GestureModel(config, desc, clf, {"classifier": "cnn"})


def test_a_cnn_model_file_holds_only_arrays_and_reloads_to_the_same_scores(synth_model, tmp_path):
    clf = _random_cnn(side=synth_model.config.window_side)
    path = save_model(_cnn_model(synth_model, clf), tmp_path / "cnn")
    with np.load(path, allow_pickle=False) as z:
        assert "coef" not in z.files and {"cnn.conv1.w", "cnn.out.b", "classes"} <= set(z.files)
    m = load_model(path)
    assert isinstance(m.classifier, WindowCNN) and isinstance(m.descriptor, PixelWindow)
    X = np.random.default_rng(3).integers(0, 256, (5, m.descriptor.n_output_features)).astype(np.float32)
    np.testing.assert_array_equal(m.classifier.scores(X), clf.scores(X))
    assert m.classifier.channels == clf.channels and m.classifier.threshold == clf.threshold


def test_a_cnn_model_with_a_weight_of_the_wrong_shape_names_the_array(synth_model, tmp_path):
    clf = _random_cnn(side=synth_model.config.window_side)
    path = save_model(_cnn_model(synth_model, clf), tmp_path / "cnn")
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["cnn.dense.w"] = arrays["cnn.dense.w"][:-1]
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)
    with pytest.raises(ValueError, match=r"cnn: damaged gesture model .*'cnn\.dense\.w'.*shape"):
        load_model(path)
    _rewrite_header(path, lambda h: h["classifier"].update(channels=[4, 4]))
    with pytest.raises(ValueError, match="damaged gesture model.*channels"):
        load_model(path)


def test_the_recogniser_runs_a_cnn_model_on_a_clip(synth_model, synth_clips):
    from handcoach.datasets import list_clips

    clf = _random_cnn(side=synth_model.config.window_side, threshold=-50.0)  # any window is a gesture
    rec = GestureRecognizer(_cnn_model(synth_model, clf))
    clip = [c for c in list_clips(synth_clips) if c.annotation.segments][0]
    events = [ev for _, t, frame in clip.frames() for ev in rec.process(frame, t)]
    assert events and all(ev.gesture in clf.gestures_ for ev in events)


def test_training_without_pytorch_says_how_to_install_it(no_torch):
    X = np.zeros((4, 64), np.float32)
    with pytest.raises(ImportError, match="needs PyTorch.*download.pytorch.org/whl/cpu"):
        WindowCNN(epochs=1).fit(X, ["a", "b", "a", "b"])
    assert "Running a trained CNN model does not need it" in TORCH_MISSING


@pytest.mark.parametrize("bad, field", [({"channels": (4, 4)}, "channels"), ({"epochs": 0}, "epochs"),
                                        ({"learning_rate": float("nan")}, "learning_rate"),
                                        ({"mirror": "yes"}, "mirror")])
def test_bad_cnn_settings_name_the_setting(bad, field):
    with pytest.raises(ValueError, match=f"'{field}' parameter of WindowCNN"):
        WindowCNN(**bad).fit(np.zeros((4, 64)), ["a", "b", "a", "b"])


def test_windows_whose_sides_are_not_multiples_of_8_are_refused():
    with pytest.raises(ValueError, match="multiples of 8"):
        WindowCNN().fit(np.zeros((4, 100)), ["a", "b", "a", "b"])


def test_a_window_shape_that_does_not_fit_the_rows_is_named():
    with pytest.raises(ValueError, match=r"window_shape \(16, 16\) holds 256 pixels but X has 64"):
        WindowCNN(window_shape=(16, 16)).fit(np.zeros((4, 64)), ["a", "b", "a", "b"])


def test_an_exported_network_gives_the_logits_of_the_torch_network():
    torch = pytest.importorskip("torch")
    from handcoach.gestures import _cnn_torch

    torch.manual_seed(0)
    net = _cnn_torch._network(torch, (4, 8, 8), 16, (16, 16), 6)
    for norm in net.norms:  # batch norms that are not the identity, to test their folding
        norm.running_mean.uniform_(-0.5, 0.5)
        norm.running_var.uniform_(0.5, 2.0)
        norm.weight.data.uniform_(0.5, 1.5)
        norm.bias.data.uniform_(-0.2, 0.2)
    net.eval()
    X = np.random.default_rng(4).integers(0, 256, (6, 256)).astype(np.float32)
    inp = window_inputs(X, (16, 16))
    with torch.no_grad():
        ref = net(torch.from_numpy(inp)).numpy()
    np.testing.assert_allclose(forward(_cnn_torch.export(net, (16, 16)), inp), ref, rtol=1e-4, atol=1e-5)


def _shapes(n, seed=5):
    """n flattened 16 x 16 windows: a bar, a square or speckle ("none"), in turn."""
    rng = np.random.default_rng(seed)
    X, y = [], []
    for i in range(n):
        w = np.zeros((16, 16), np.float32)
        lab = ["bar", "square", "none"][i % 3]
        r, c = rng.integers(2, 6, 2)
        if lab == "bar":
            w[r:r + 9, c + 3:c + 6] = rng.uniform(80, 200)
        elif lab == "square":
            w[r:r + 7, c:c + 7] = rng.uniform(80, 200)
        else:
            w[:] = rng.uniform(1, 255, (16, 16)) * (rng.random((16, 16)) < 0.1)
        X.append(w.ravel())
        y.append(lab)
    return np.asarray(X), np.asarray(y)


def test_the_cnn_learns_to_tell_two_drawn_shapes_apart():
    pytest.importorskip("torch")
    X, y = _shapes(240)
    clf = WindowCNN(channels=(4, 8, 8), hidden=16, epochs=15, batch_size=16, random_state=0).fit(X[:180], y[:180])
    assert list(clf.gestures_) == ["bar", "square"]
    assert np.mean(clf.predict(X[180:]) == y[180:]) >= 0.9


def _small_cnn(epochs):
    return WindowCNN(channels=(4, 8, 8), hidden=16, epochs=epochs, batch_size=16, random_state=0)


def test_a_cnn_training_stopped_after_an_epoch_resumes_to_the_weights_of_one_that_never_stopped(
        tmp_path, monkeypatch):
    pytest.importorskip("torch")
    from handcoach.gestures import _cnn_torch

    X, y = _shapes(96)
    whole = _small_cnn(3).fit(X, y)
    real_save = _cnn_torch.save_checkpoint
    saved = []

    def save_then_stop(path, epoch, *args):
        real_save(path, epoch, *args)
        saved.append(epoch)
        if epoch == 1:
            raise KeyboardInterrupt  # the machine stops right after the first epoch's checkpoint

    monkeypatch.setattr(_cnn_torch, "save_checkpoint", save_then_stop)
    ckpt = tmp_path / "work" / "cnn.npz"
    with pytest.raises(KeyboardInterrupt):
        _small_cnn(3).fit(X, y, checkpoint=ckpt)
    with np.load(ckpt, allow_pickle=False) as z:  # plain arrays: no pickle to load
        assert json.loads(str(z["header"]))["epoch"] == 1
    resumed = _small_cnn(3).fit(X, y, checkpoint=ckpt)
    assert saved == [1, 2, 3]  # the second fit trained epochs 2 and 3 only
    for k, v in whole.weights_.items():
        np.testing.assert_array_equal(resumed.weights_[k], v, err_msg=k)


def test_a_checkpoint_of_other_settings_or_data_is_started_over_with_a_warning(tmp_path):
    pytest.importorskip("torch")
    X, y = _shapes(48)
    ckpt = tmp_path / "cnn.npz"
    _small_cnn(1).fit(X, y, checkpoint=ckpt)
    with pytest.warns(UserWarning, match="another training .*settings"):
        longer = _small_cnn(2).fit(X, y, checkpoint=ckpt)
    fresh = _small_cnn(2).fit(X, y)
    np.testing.assert_array_equal(longer.weights_["out.w"], fresh.weights_["out.w"])
    with pytest.warns(UserWarning, match="another training .*data"):
        _small_cnn(2).fit(X[::-1], y[::-1], checkpoint=ckpt)


def test_a_file_that_is_not_a_checkpoint_is_named(tmp_path):
    pytest.importorskip("torch")
    X, y = _shapes(48)
    bad = tmp_path / "cnn.npz"
    bad.write_bytes(b"not a zip file")
    with pytest.raises(ValueError, match=r"cnn\.npz: not a CNN training checkpoint"):
        _small_cnn(1).fit(X, y, checkpoint=bad)


@pytest.mark.parametrize("kind", ["svm", "cnn"])
def test_windows_classified_together_get_each_windows_own_answer(kind, synth_model, synth_clips):
    from handcoach.datasets import list_clips

    model = synth_model
    if kind == "cnn":
        model = _cnn_model(synth_model, _random_cnn(side=synth_model.config.window_side, threshold=1.0))
    rec = GestureRecognizer(model)
    clip = [c for c in list_clips(synth_clips) if c.annotation.segments][0]
    windows = [w for _, t, frame in clip.frames() for _, _, w in rec.finder(frame, t).tracks][:40]
    assert len(windows) >= 10
    together = rec.classify_many(windows)
    labels = set()
    for w, (label, score, s) in zip(windows, together):
        label1, score1, s1 = rec.classify(w)
        tol = 1e-5 * float(np.abs(s1).max())  # float32 sums in another order (a batch's matrix product)
        assert label == label1 and score == pytest.approx(score1, abs=tol)
        np.testing.assert_allclose(s, s1, rtol=0, atol=tol)
        labels.add(label)
    assert len(labels) >= 2  # not one answer for everything


def test_a_small_batch_runs_blas_on_one_thread_and_leaves_the_process_setting_as_it_was():
    from threadpoolctl import threadpool_info

    from handcoach.gestures import cnn

    clf = _random_cnn()
    X = np.random.default_rng(4).integers(0, 256, (3, 16 * 16)).astype(np.float32)
    seen = []
    real = cnn._forward

    def spy(weights, inputs):
        seen.append({i["user_api"]: i["num_threads"] for i in threadpool_info()}.get("blas"))
        return real(weights, inputs)

    before = [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]
    try:
        cnn._forward = spy
        small = clf.logits(X)
        big = clf.logits(np.repeat(X, cnn.SMALL_BATCH, axis=0))
    finally:
        cnn._forward = real
    assert seen[0] == 1  # the small batch
    assert seen[1] == max(before)  # a big one keeps the process's threads
    assert [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"] == before
    np.testing.assert_allclose(big[::cnn.SMALL_BATCH], small, rtol=1e-5, atol=1e-4)


def test_the_mirror_flips_about_half_a_batch_left_to_right_and_leaves_the_rest():
    torch = pytest.importorskip("torch")
    from handcoach.gestures import _cnn_torch

    x = torch.arange(400 * 2 * 4 * 8, dtype=torch.float32).reshape(400, 2, 4, 8)
    out, flip = _cnn_torch._mirror(torch, x, torch.Generator().manual_seed(3))
    assert torch.equal(out[flip], x[flip].flip(-1)) and torch.equal(out[~flip], x[~flip])
    assert 160 < int(flip.sum()) < 240


def test_a_cnn_trained_with_the_mirror_reads_mirrored_shapes_as_their_originals():
    pytest.importorskip("torch")
    rng = np.random.default_rng(2)
    X, y = [], []
    for i in range(240):  # an "L" whose foot points right, or speckle
        w = np.zeros((16, 16), np.float32)
        if i % 2:
            r, c = rng.integers(1, 5, 2)
            w[r:r + 10, c:c + 3] = rng.uniform(80, 200)
            w[r + 7:r + 10, c:c + 9] = rng.uniform(80, 200)
            y.append("ell")
        else:
            w[:] = rng.uniform(1, 255, (16, 16)) * (rng.random((16, 16)) < 0.1)
            y.append("none")
        X.append(w.ravel())
    X, y = np.asarray(X), np.asarray(y)
    mirrored = X[1::2].reshape(-1, 16, 16)[:, :, ::-1].reshape(-1, 256)
    clf = WindowCNN(channels=(4, 8, 8), hidden=16, epochs=15, batch_size=16, random_state=0).fit(X, y)
    assert clf.mirror
    assert np.mean(clf.predict(mirrored) == "ell") >= 0.9
    # the control: the same network without the mirror does not read them so
    plain = WindowCNN(channels=(4, 8, 8), hidden=16, epochs=15, batch_size=16, random_state=0,
                      mirror=False).fit(X, y)
    assert np.mean(plain.predict(mirrored) == "ell") < 0.7


def test_a_cnn_model_keeps_its_mirror_setting_and_files_from_before_it_read_as_without(synth_model, tmp_path):
    for mirror in (True, False):
        clf = _random_cnn(side=synth_model.config.window_side)
        clf.mirror = mirror
        path = save_model(_cnn_model(synth_model, clf), tmp_path / f"cnn{mirror}")
        assert load_model(path).classifier.mirror is mirror
    _rewrite_header(path, lambda h: h["classifier"].pop("mirror"))  # a model written before the setting
    assert load_model(path).classifier.mirror is False


def test_a_cnn_model_with_a_setting_this_handcoach_does_not_know_says_so_not_damaged(synth_model, tmp_path):
    clf = _random_cnn(side=synth_model.config.window_side)
    path = save_model(_cnn_model(synth_model, clf), tmp_path / "cnn")
    _rewrite_header(path, lambda h: h["classifier"].update(rotation=0.6))  # a newer build's setting
    with pytest.raises(ValueError, match=r"cnn: a CNN model with setting\(s\) \['rotation'\] that this handcoach "
                                         r"\(.*\) does not know.*retrain it") as err:
        load_model(path)
    assert "damaged" not in str(err.value)


def test_logits_read_in_chunks_are_those_of_all_the_windows_at_once(monkeypatch):
    from handcoach.gestures import cnn

    clf = _random_cnn(seed=5)
    X = np.random.default_rng(5).integers(0, 256, (23, 16 * 16)).astype(np.uint8)
    calls = []
    real = cnn.forward
    monkeypatch.setattr(cnn, "forward", lambda w, x: calls.append(len(x)) or real(w, x))
    monkeypatch.setattr(cnn, "LOGIT_CHUNK", 10)
    chunked = clf.logits(X)
    assert calls == [10, 10, 3]
    # the same to float32's rounding (a matrix product of other rows may round otherwise)
    np.testing.assert_allclose(chunked, real(clf.weights_, window_inputs(X, (16, 16))), rtol=1e-5, atol=1e-4)


def test_pixel_windows_keep_uint8_windows_as_they_are_and_make_the_rest_float32():
    X = np.random.default_rng(6).integers(0, 256, (4, 64)).astype(np.uint8)
    assert PixelWindow().fit_transform(X).dtype == np.uint8
    assert PixelWindow().fit_transform(X.astype(np.float64)).dtype == np.float32


def test_a_cnn_learns_the_same_weights_from_uint8_windows_as_from_their_float32_copy():
    pytest.importorskip("torch")
    rng = np.random.default_rng(7)
    X = (rng.integers(1, 256, (300, 16 * 16)) * (rng.random((300, 256)) < 0.6)).astype(np.uint8)
    y = CLASSES[rng.integers(0, len(CLASSES), 300)]

    def fit(X):
        return WindowCNN(channels=(4, 4, 8), hidden=8, epochs=1, batch_size=64, window_shape=(16, 16)).fit(X, y)

    a, b = fit(X), fit(X.astype(np.float32))
    assert a.weights_.keys() == b.weights_.keys()
    for k in a.weights_:
        np.testing.assert_array_equal(a.weights_[k], b.weights_[k])


def test_a_network_started_from_trained_weights_computes_what_they_do():
    torch = pytest.importorskip("torch")
    from handcoach.gestures import _cnn_torch

    clf = _random_cnn(seed=3)
    X = np.random.default_rng(8).integers(0, 256, (64, 256)).astype(np.float32)
    inp = window_inputs(X, (16, 16))
    net = _cnn_torch._network(torch, (4, 4, 8), 8, (16, 16), len(CLASSES))
    _cnn_torch.load_weights(net, clf.weights_, list(range(len(CLASSES))), inp, torch)
    net.eval()
    with torch.no_grad():
        np.testing.assert_allclose(net(torch.from_numpy(inp)).numpy(), forward(clf.weights_, inp), rtol=1e-4, atol=1e-4)
    back = _cnn_torch.export(net, (16, 16))  # and exported again, the weights it started from
    for k, v in clf.weights_.items():
        np.testing.assert_allclose(back[k], v, rtol=1e-5, atol=1e-6, err_msg=k)
    for norm in net.norms:  # trained on batches like these, each norm passes them through
        assert not torch.allclose(norm.weight, torch.ones_like(norm.weight))


def test_a_started_network_takes_each_class_by_name_and_a_new_one_at_random():
    torch = pytest.importorskip("torch")
    from handcoach.gestures import _cnn_torch

    clf = _random_cnn(seed=3)
    inp = window_inputs(np.random.default_rng(8).integers(0, 256, (8, 256)).astype(np.float32), (16, 16))
    torch.manual_seed(0)
    net = _cnn_torch._network(torch, (4, 4, 8), 8, (16, 16), 3)
    fresh = net.out.weight.detach().clone()
    _cnn_torch.load_weights(net, clf.weights_, [2, 0, -1], inp, torch)  # none, negative, a class it lacks
    out = net.out.weight.detach().numpy()
    np.testing.assert_array_equal(out[0], clf.weights_["out.w"][:, 2])
    np.testing.assert_array_equal(out[1], clf.weights_["out.w"][:, 0])
    np.testing.assert_array_equal(out[2], fresh[2].numpy())


def test_a_fine_tuning_at_a_tiny_learning_rate_stays_where_it_started():
    pytest.importorskip("torch")
    X, y = _shapes(96)
    start = WindowCNN(channels=(4, 8, 8), hidden=16, epochs=10, batch_size=16, random_state=0).fit(X, y)
    tuned = WindowCNN(channels=(4, 8, 8), hidden=16, epochs=1, batch_size=16, learning_rate=1e-9, augment=False,
                      random_state=1, init=start.as_init()).fit(X, y)
    fresh = WindowCNN(channels=(4, 8, 8), hidden=16, epochs=1, batch_size=16, learning_rate=1e-9, augment=False,
                      random_state=1).fit(X, y)
    a, b, c = start.scores(X), tuned.scores(X), fresh.scores(X)
    assert np.abs(b - a).max() < 0.05 * np.abs(a).max()  # the batch norms' statistics drift a little
    assert np.abs(c - a).max() > 0.5 * np.abs(a).max()  # a random start is elsewhere
    np.testing.assert_array_equal(tuned.predict(X), start.predict(X))


def test_a_fine_tuning_learns_a_class_its_start_lacks_and_keeps_the_others():
    pytest.importorskip("torch")
    X, y = _shapes(240)
    two = y[:180] != "square"
    start = WindowCNN(channels=(4, 8, 8), hidden=16, epochs=8, batch_size=16, random_state=0).fit(X[:180][two],
                                                                                                   y[:180][two])
    assert start.classes_.tolist() == ["bar", "none"]
    tuned = WindowCNN(channels=(4, 8, 8), hidden=16, epochs=10, batch_size=16, random_state=0,
                      init=start.as_init()).fit(X[:180], y[:180])
    pred, truth = tuned.predict(X[180:]), y[180:]
    assert np.mean(pred == truth) >= 0.9
    assert np.mean(pred[truth == "square"] == "square") >= 0.8
    assert np.all(pred[truth == "bar"] == "bar")


@pytest.mark.parametrize("init, match", [
    ("a model", "'init' parameter .* dict with 'weights'"),
    ({"weights": {}, "classes": "ab"}, "'init' parameter"),
])
def test_a_bad_init_is_named(init, match):
    with pytest.raises(ValueError, match=match):
        WindowCNN(init=init)._check_params()


def test_an_init_of_another_size_names_the_arrays_that_differ():
    start = _random_cnn(channels=(4, 4, 8), hidden=8)
    X = np.random.default_rng(0).integers(0, 256, (12, 256)).astype(np.uint8)
    with pytest.raises(ValueError, match=r"conv1.w is \(4, 50\), expected \(8, 50\)"):
        WindowCNN(channels=(8, 4, 8), hidden=8, window_shape=(16, 16), init=start.as_init()).fit(X, CLASSES[np.arange(12) % 6])


def test_as_init_copies_the_weights_and_names_the_classes():
    clf = _random_cnn()
    init = clf.as_init()
    assert init["classes"] == CLASSES.tolist()
    init["weights"]["out.b"][:] = 0
    assert np.any(clf.weights_["out.b"] != 0)
