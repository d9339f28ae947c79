"""The box localiser: its targets, its refinement of the tracks' boxes, model files with one,
the training cut through it, and (with PyTorch installed) its training."""
import dataclasses

import numpy as np
import pytest

from handcoach.datasets import list_clips
from handcoach.gestures import GestureRecognizer, TrainConfig, load_model, save_model, train_model
from handcoach.gestures.localiser import BoxLocaliser, apply_targets, box_targets, context_box, fit_localiser
from handcoach.gestures.pipeline import HandFinder
from handcoach.gestures.roi import box_iou

from test_model_io import _rewrite_arrays


def _constant_localiser(target, side=48, channels=(4, 4, 8), hidden=8, steps=1, feedback=False, view="masked"):
    """A localiser whose network outputs ``target`` whatever it sees (all weights zero but the
    output bias)."""
    loc = BoxLocaliser(weights={}, channels=channels, hidden=hidden, window_side=side, steps=steps,
                       feedback=feedback, view=view)
    loc.weights = {k: np.zeros(s, np.float32) for k, s in loc.shapes().items()}
    loc.weights["out.b"] = np.asarray(target, np.float32)
    return loc


def _set_localiser_setting(name, value):
    """An edit for `_rewrite_arrays`: the model header's localiser setting ``name`` set to
    ``value`` (None: removed, as in a file from before the setting)."""
    import json

    def edit(arrays):
        header = json.loads(arrays["header"].tobytes().decode("utf-8"))
        if value is None:
            del header["localiser"][name]
        else:
            header["localiser"][name] = value
        arrays["header"] = np.frombuffer(json.dumps(header).encode("utf-8"), dtype=np.uint8)
    return edit


def test_targets_describe_the_hand_box_relative_to_the_box_and_apply_back_to_it():
    rng = np.random.default_rng(0)
    boxes = np.column_stack([rng.uniform(0, 100, (50, 2)), rng.uniform(5, 60, (50, 2))])
    hands = np.column_stack([rng.uniform(0, 100, (50, 2)), rng.uniform(5, 60, (50, 2))])
    np.testing.assert_allclose(apply_targets(boxes, box_targets(boxes, hands)), hands, rtol=1e-5, atol=1e-4)
    # the box itself, square: no offset, log side 0
    np.testing.assert_allclose(box_targets([(10, 20, 30, 30)], [(10, 20, 30, 30)]), [[0, 0, 0, 0]], atol=1e-7)
    # in units of the longer side: a hand 0.5 of it to the right, half as wide
    np.testing.assert_allclose(box_targets([(0, 0, 40, 20)], [(30, 5, 20, 10)]),
                               [[0.5, 0.0, np.log(0.5), np.log(0.25)]], atol=1e-6)


def test_a_wild_output_cannot_grow_a_box_more_than_four_times():
    big = apply_targets([(0, 0, 10, 10)], [[0, 0, 50.0, 50.0]])
    np.testing.assert_allclose(big[0, 2:], [40, 40], rtol=1e-6)


def test_context_box_grows_about_the_centre():
    assert context_box((10, 20, 30, 40), 2.0) == (-5.0, 0.0, 60.0, 80.0)


def test_the_localiser_moves_every_track_and_cuts_its_window_at_the_moved_box(synth_clips):
    clip = next(c for c in list_clips(synth_clips) if c.annotation.segments)
    finder = HandFinder()
    loc = _constant_localiser([0.25, -0.125, np.log(0.5), np.log(0.75)])
    moved_any = False
    for i, t, frame in clip.frames():
        obs = finder(frame, t)
        out = loc.refine(finder, obs.tracks)
        assert [tid for tid, _, _ in out] == [tid for tid, _, _ in obs.tracks]
        for (_, box, _), (_, new, win) in zip(obs.tracks, out):
            x, y, w, h = box
            s = max(w, h)
            want = (x + w / 2 + 0.25 * s - 0.25 * s, y + h / 2 - 0.125 * s - 0.375 * s, 0.5 * s, 0.75 * s)
            np.testing.assert_allclose(new, want, rtol=1e-5, atol=1e-3)
            np.testing.assert_array_equal(win, finder.window(new))
            moved_any = True
    assert moved_any


def test_each_step_moves_the_box_again_from_where_the_last_one_put_it(synth_clips):
    clip = next(c for c in list_clips(synth_clips) if c.annotation.segments)
    finder = HandFinder()
    target = [0.1, 0.05, np.log(0.8), np.log(0.9)]
    one, two = _constant_localiser(target), _constant_localiser(target, steps=2)
    compared = 0
    for i, t, frame in clip.frames():
        obs = finder(frame, t)
        for (_, b1, _), (_, b2, w2) in zip(one.refine(finder, obs.tracks), two.refine(finder, obs.tracks)):
            np.testing.assert_allclose(b2, apply_targets([b1], [target])[0], rtol=1e-5, atol=1e-3)
            np.testing.assert_array_equal(w2, finder.window(b2))
            compared += 1
    assert compared > 10


def test_the_recogniser_reads_each_track_at_the_box_its_localiser_gives(synth_clips, synth_model):
    clip = next(c for c in list_clips(synth_clips) if c.annotation.segments)
    loc = _constant_localiser([0.3, 0.0, np.log(0.6), np.log(0.6)])
    rec = GestureRecognizer(dataclasses.replace(synth_model, localiser=loc))
    plain = HandFinder(synth_model.config)
    compared = 0
    for i, t, frame in clip.frames():
        rec.process(frame, t)
        obs = plain(frame, t)
        if rec.last.box is not None and obs.tracks:
            wanted = [tuple(b) for b in apply_targets([b for _, b, _ in obs.tracks], [loc.weights["out.b"]] * len(obs.tracks))]
            assert any(np.allclose(rec.last.box, b, atol=1e-3) for b in wanted)
            compared += 1
        if i > 60:
            break
    assert compared > 10


def test_a_localiser_is_saved_and_read_back_and_a_damaged_one_is_named(synth_model, tmp_path):
    loc = _constant_localiser([0.1, 0.2, -0.3, -0.4], steps=3)
    loc.weights["conv1.w"] = np.random.default_rng(0).normal(size=loc.weights["conv1.w"].shape).astype(np.float32)
    loc.info = {"examples": 7}
    path = save_model(dataclasses.replace(synth_model, localiser=loc), tmp_path / "model")
    back = load_model(path).localiser
    assert (back.channels, back.hidden, back.window_side, back.grow, back.steps, back.info) == (
        loc.channels, loc.hidden, loc.window_side, loc.grow, 3, loc.info)
    for k, v in loc.weights.items():
        np.testing.assert_array_equal(back.weights[k], v)
    assert load_model(save_model(synth_model, tmp_path / "plain")).localiser is None
    _rewrite_arrays(path, lambda a: a.update({"localiser.dense.w": a["localiser.dense.w"][:-1]}))
    with pytest.raises(ValueError, match="model.*damaged gesture model.*localiser.*dense.w"):
        load_model(path)
    save_model(dataclasses.replace(synth_model, localiser=loc), path)
    _rewrite_arrays(path, lambda a: a.pop("localiser.out.b"))
    with pytest.raises(ValueError, match="damaged gesture model.*localiser.out.b.*missing"):
        load_model(path)


def test_training_with_a_localiser_cuts_the_tracks_windows_through_it_and_keeps_it(synth_clips, tmp_path):
    from handcoach.gestures.train import WindowCache, _collect

    clips = list_clips(synth_clips)
    config = TrainConfig(C_grid=(0.1,), threshold_grid=(0.0,), n_splits=0)
    loc = _constant_localiser([0.2, 0.0, np.log(0.7), np.log(0.7)])
    plain, through = _collect(clips, config), _collect(clips, config, localiser=loc)
    tracks = plain["tracks"] >= 0
    assert tracks.sum() > 50
    # the annotated and random boxes' windows are the same; the tracks' are cut elsewhere
    np.testing.assert_array_equal(plain["windows"][~tracks][:20], through["windows"][through["tracks"] < 0][:20])
    assert not np.array_equal(plain["windows"][tracks], through["windows"][through["tracks"] >= 0])
    cache = WindowCache(tmp_path / "w", log=lambda *a: None)
    assert cache.key(clips[0], config) != cache.key(clips[0], config, loc)
    assert cache.key(clips[0], config, loc) != cache.key(clips[0], config, dataclasses.replace(loc, steps=2))
    model = train_model(clips, config, progress=False, log=lambda *a: None, localiser=loc)
    assert model.localiser is loc


def test_localiser_settings_are_checked():
    with pytest.raises(ValueError, match="'localiser' field"):
        TrainConfig(localiser=1)
    with pytest.raises(ValueError, match="'localiser_epochs' field"):
        TrainConfig(localiser_epochs=0)
    with pytest.raises(ValueError, match="'localiser_steps' field"):
        TrainConfig(localiser_steps=0)
    for bad in ((8, 16), (8, 0, 32), (8.0, 16, 32), "8,16,32"):
        with pytest.raises(ValueError, match="'localiser_channels' field.*three ints > 0"):
            TrainConfig(localiser_channels=bad)
    assert TrainConfig(localiser_channels=[8, 16, 32]).localiser_channels == (8, 16, 32)


def test_fitting_a_localiser_without_pytorch_says_how_to_install_it(synth_clips, no_torch):
    with pytest.raises(ImportError, match="--localiser needs PyTorch"):
        fit_localiser(list_clips(synth_clips), TrainConfig())


@pytest.mark.parametrize("view", ["masked", "grey"])
def test_a_trained_localiser_moves_displaced_boxes_towards_the_hand(synth_clips, view):
    pytest.importorskip("torch")
    clips = list_clips(synth_clips)
    loc = fit_localiser(clips, TrainConfig(), epochs=6, log=lambda *a: None, view=view)
    assert loc.view == view
    assert loc.info["examples"] > 200 and loc.info["losses"][-1] < loc.info["losses"][0]
    # boxes off the annotated hand box, on a clip of the training set: moved, they overlap it more
    rng = np.random.default_rng(3)
    clip = clips[1]
    gts = {b.frame: b.as_xywh() for b in clip.annotation.boxes}
    finder = HandFinder()
    before, after = [], []
    for i, t, frame in clip.frames():
        finder(frame, t)
        gt = gts.get(i)
        if gt is None or clip.annotation.gesture_at(i) is None or i % 3:
            continue
        gx, gy, gw, gh = gt
        dx, dy = rng.uniform(-0.3, 0.3, 2)
        s = float(np.exp(rng.uniform(-0.4, 0.4)))
        box = (gx + dx * gw + gw * (1 - s) / 2, gy + dy * gh + gh * (1 - s) / 2, gw * s, gh * s)
        (_, moved, _), = loc.refine(finder, [(0, box, finder.window(box))])
        before.append(box_iou(box, gt))
        after.append(box_iou(moved, gt))
    assert len(before) > 20
    assert np.mean(after) > np.mean(before) + 0.05


def test_a_model_file_from_before_the_steps_setting_reads_as_one_step(synth_model, tmp_path):
    path = save_model(dataclasses.replace(synth_model, localiser=_constant_localiser([0, 0, 0, 0], steps=2)),
                      tmp_path / "model")

    _rewrite_arrays(path, _set_localiser_setting("steps", None))
    assert load_model(path).localiser.steps == 1


def test_with_feedback_each_track_follows_the_box_the_localiser_gives(synth_clips):
    clip = next(c for c in list_clips(synth_clips) if c.annotation.segments)
    target = [0.3, 0.0, np.log(0.6), np.log(0.6)]
    finders = {fb: HandFinder() for fb in (False, True)}
    locs = {fb: _constant_localiser(target, feedback=fb) for fb in (False, True)}
    closer = compared = 0
    for i, t, frame in clip.frames():
        for fb, finder in finders.items():
            obs = finder(frame, t)
            state = lambda: {tr.track_id: finder._to_frame(tr.box) for tr in finder.tracks  # noqa: E731
                             if tr.box is not None}
            before = state()  # the filters' own boxes
            out = locs[fb].refine(finder, obs.tracks)
            after = state()
            for tid, moved, _ in out:
                if tid not in before or tid not in after:
                    continue
                if not fb:  # the filter keeps its own box
                    np.testing.assert_allclose(after[tid], before[tid], rtol=1e-6, atol=1e-6)
                else:  # the filter's box is pulled towards the moved one
                    compared += 1
                    gap_before = np.abs(np.subtract(before[tid], moved)).sum()
                    gap_after = np.abs(np.subtract(after[tid], moved)).sum()
                    closer += gap_after < gap_before
    assert compared > 10 and closer == compared


def test_the_feedback_setting_is_saved_and_an_old_file_reads_without_it(synth_model, tmp_path):
    path = save_model(dataclasses.replace(synth_model, localiser=_constant_localiser([0, 0, 0, 0], feedback=True)),
                      tmp_path / "model")
    assert load_model(path).localiser.feedback is True

    _rewrite_arrays(path, _set_localiser_setting("feedback", None))
    assert load_model(path).localiser.feedback is False
    _rewrite_arrays(path, _set_localiser_setting("feedback", "yes"))
    with pytest.raises(ValueError, match="damaged gesture model.*'feedback' must be true or false.*yes"):
        load_model(path)


def test_the_grey_view_is_the_square_the_window_blanks_with_its_moving_mask(synth_clips):
    clip = next(c for c in list_clips(synth_clips) if c.annotation.segments)
    finder = HandFinder()
    seen = 0
    for i, t, frame in clip.frames():
        obs = finder(frame, t)
        for _, box, _ in obs.tracks:
            grey, mask = finder.view(box)
            win = finder.window(box, restrict=False)
            assert grey.shape == mask.shape == win.shape and grey.dtype == mask.dtype == np.uint8
            moving = win > 0
            np.testing.assert_array_equal(moving, mask >= 128)
            np.testing.assert_array_equal(win[moving], np.maximum(grey[moving], 1))
            # the blanked pixels are still drawn in the view: the background is not all zero there
            seen += int(np.any(grey[~moving] > 0))
        if i > 80:
            break
    assert seen > 10


def test_a_grey_localiser_reads_the_view_and_its_setting_is_saved(synth_clips, synth_model, tmp_path):
    clip = next(c for c in list_clips(synth_clips) if c.annotation.segments)
    finder = HandFinder()
    loc = _constant_localiser([0.1, 0.0, np.log(0.8), np.log(0.8)], view="grey")
    loc.weights["conv1.w"][:] = 0.1  # the input reaches the output through the layers
    refined = 0
    for i, t, frame in clip.frames():
        obs = finder(frame, t)
        for _, box, _ in obs.tracks:
            ctx = loc.context(finder, box)
            grey, mask = finder.view(context_box(box, loc.grow))
            np.testing.assert_array_equal(ctx[0], grey)
            x = loc.inputs([ctx])
            assert x.shape == (1, 2, 48, 48)
            np.testing.assert_array_equal(x[0, 1], (mask >= 128).astype(np.float32))
            assert abs(float(x[0, 0].mean())) < 1e-4  # grey standardised over the whole square
        refined += len(loc.refine(finder, obs.tracks))
        if i > 40:
            break
    assert refined > 5
    path = save_model(dataclasses.replace(synth_model, localiser=loc), tmp_path / "model")
    assert load_model(path).localiser.view == "grey"

    _rewrite_arrays(path, _set_localiser_setting("view", "colour"))
    with pytest.raises(ValueError, match="model.*damaged gesture model.*'view'.*'colour'"):
        load_model(path)
    _rewrite_arrays(path, _set_localiser_setting("view", None))  # a file from before the setting: the masked view
    assert load_model(path).localiser.view == "masked"
    with pytest.raises(ValueError, match="view must be one of"):
        fit_localiser(list_clips(synth_clips), TrainConfig(), view="colour")
    with pytest.raises(ValueError, match="localiser_view"):
        TrainConfig(localiser_view="colour")


@pytest.mark.parametrize("view", ["masked", "grey"])
def test_the_localisers_examples_are_the_same_cut_on_two_workers_and_read_back_from_the_work_folder(
        synth_clips, tmp_path, view):
    from handcoach.gestures.localiser import collect_contexts
    from handcoach.gestures.train import ContextCache

    clips = list_clips(synth_clips)
    config = TrainConfig()
    loc = BoxLocaliser(weights={}, view=view)
    one = collect_contexts(clips, config, loc)
    wins, boxes, hands = one
    n = loc.window_side
    assert wins.dtype == np.uint8 and wins.shape[1:] == ((2, n, n) if view == "grey" else (n, n))
    assert len(wins) > 200 and boxes.shape == hands.shape == (len(wins), 4)
    # every example is about its clip's annotated hand box
    assert np.median([box_iou(b, h) for b, h in zip(boxes, hands)]) > 0.3
    logs = []
    cache = ContextCache(tmp_path / "contexts", log=logs.append)
    two = collect_contexts(clips, config, loc, workers=2, cache=cache)
    for a, b in zip(one, two):
        np.testing.assert_array_equal(a, b)
    boxed = [c for c in clips if c.annotation is not None and c.annotation.boxes]
    assert 1 < len(boxed) < len(clips)  # a clip without boxes teaches the localiser nothing
    assert len(list((tmp_path / "contexts").glob("*.npz"))) == len(boxed)
    again = collect_contexts(clips, config, loc, cache=cache)
    for a, b in zip(one, again):
        np.testing.assert_array_equal(a, b)
    assert any(f"the windows of {len(boxed)} of {len(boxed)} clips were cut before" in m for m in logs)
    # another view, window side or seed is another entry; the localiser's weights are not part of it
    other = BoxLocaliser(weights={}, view="grey" if view == "masked" else "masked")
    assert cache.key(clips[0], config, loc) != cache.key(clips[0], config, other)
    assert cache.key(clips[0], config, loc) != cache.key(clips[0], dataclasses.replace(config, seed=1), loc)
    assert cache.key(clips[0], config, loc) == cache.key(clips[0], config, _constant_localiser([0, 0, 0, 0], view=view))
