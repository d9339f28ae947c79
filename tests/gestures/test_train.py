import os

import numpy as np
import pytest

from handcoach.datasets import list_clips
from handcoach.gestures import TrainConfig, collect_windows


def test_the_same_seed_collects_the_same_windows(synth_clips):
    clips = [c for c in list_clips(synth_clips) if c.name == "c1"]
    a = collect_windows(clips, TrainConfig(seed=3))
    b = collect_windows(clips, TrainConfig(seed=3))
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])


def test_replaying_the_decoder_on_perfect_scores_finds_every_hold_and_no_false_alarm(synth_clips):
    from handcoach.gestures.train import _collect, replay_events

    clips = [c for c in list_clips(synth_clips) if c.name in ("c0", "empty")]
    config = TrainConfig()
    got = _collect(clips, config)
    gestures = ["negative", "neutral", "positive", "punishment", "reward"]
    perfect = np.array([[1.0 if g == lab else -1.0 for g in gestures] for lab in got["labels"]])
    hits, n_segments, n_false, minutes = replay_events(clips, perfect, gestures, 0.0, got, config)
    assert (hits, n_segments, n_false) == (5, 5, 0) and minutes > 0
    silent = np.full_like(perfect, -1.0)
    assert replay_events(clips, silent, gestures, 0.0, got, config)[::2] == (0, 0)


def test_jitter_adds_that_many_hand_windows_per_annotated_frame(synth_clips):
    clips = list_clips(synth_clips)[:1]
    base = collect_windows(clips, TrainConfig(seed=3, jitter=0))
    more = collect_windows(clips, TrainConfig(seed=3, jitter=2))
    ann = clips[0].annotation
    boxed = {b.frame for b in ann.boxes}
    step = TrainConfig().frame_step
    annotated = sum(1 for i in range(clips[0].n_frames)
                    if i % step == 0 and ann.gesture_at(i) is not None and i in boxed)
    hands = lambda labels: int(np.sum(labels != "none"))  # noqa: E731
    assert hands(more[1]) == hands(base[1]) + 2 * annotated
    assert int(np.sum(more[1] == "none")) == int(np.sum(base[1] == "none"))
    with pytest.raises(ValueError, match="'jitter' field"):
        TrainConfig(jitter=-1)


def test_training_says_when_it_chose_the_strictest_threshold_of_its_grid(synth_clips):
    from handcoach.datasets import list_clips
    from handcoach.gestures import TrainConfig, train_model

    clips = list_clips(synth_clips)
    for grid, strictest in (((-5.0, 0.25), True), ((0.25, 50.0), False)):
        # -5: every tracked window reads as a gesture (false alarms); 50: none ever does
        lines = []
        model = train_model(clips, TrainConfig(C_grid=(0.1,), threshold_grid=grid, n_splits=2),
                            progress=False, log=lines.append)
        assert model.classifier.threshold == 0.25
        noted = [line for line in lines if line.startswith("note: 0.25 is the strictest threshold tried")]
        assert len(noted) == (1 if strictest else 0), lines[-3:]


def test_a_clip_gives_the_same_windows_alone_in_parallel_or_among_other_clips(synth_clips):
    from handcoach.gestures.train import _collect

    clips = list_clips(synth_clips)
    config = TrainConfig(seed=3)
    together = _collect(clips, config)
    parallel = _collect(clips, config, workers=2)
    for k in together:
        np.testing.assert_array_equal(parallel[k], together[k], err_msg=k)
    # the no-hand clip (random "none" boxes) cut alone: the same windows as among the others
    i = [c.name for c in clips].index("empty")
    alone = _collect([clips[i]], config)
    np.testing.assert_array_equal(alone["windows"], together["windows"][together["groups"] == i])


def test_the_window_cache_reuses_a_clip_cut_before_and_cuts_a_changed_one_again(synth_clips, tmp_path):
    import shutil

    from handcoach.gestures.train import WindowCache, _collect

    folder = tmp_path / "clips"
    shutil.copytree(synth_clips, folder)
    clips = [c for c in list_clips(folder) if c.name in ("c0", "empty")]
    config = TrainConfig(seed=3)
    lines = []
    cache = WindowCache(tmp_path / "windows", log=lines.append)
    first = _collect(clips, config, cache=cache)
    assert len(list((tmp_path / "windows").glob("*.npz"))) == 2 and not lines
    again = _collect(clips, config, cache=cache)
    assert any("2 of 2 clips were cut before" in line for line in lines)
    for k in first:
        np.testing.assert_array_equal(again[k], first[k], err_msg=k)
    # another setting of the cut, and a changed annotation, are cut again
    assert cache.get(clips[0], TrainConfig(seed=4)) is None
    ann = folder / "c0.json"
    ann.write_text(ann.read_text().replace('"fps"', ' "fps"', 1))
    assert cache.get(list_clips(folder)[0], config) is None and cache.get(clips[1], config) is not None
    video = folder / "empty.mkv"  # and a video written again
    os.utime(video, ns=(video.stat().st_atime_ns, video.stat().st_mtime_ns + 1_000_000_000))
    assert cache.get(clips[1], config) is None
    os.utime(video, ns=(video.stat().st_atime_ns, video.stat().st_mtime_ns - 1_000_000_000))
    # a damaged entry is cut again, and said so
    entry = next(p for p in (tmp_path / "windows").glob("empty-*.npz"))
    entry.write_bytes(b"damaged")
    lines.clear()
    assert cache.get(clips[1], config) is None
    assert any("unreadable cached windows" in line and "empty" in line for line in lines)


def test_the_jitter_range_moves_the_jittered_boxes_and_is_checked(synth_clips):
    clips = list_clips(synth_clips)[:1]
    narrow = collect_windows(clips, TrainConfig(seed=3, jitter=2))
    still = collect_windows(clips, TrainConfig(seed=3, jitter=2, jitter_shift=0.0, jitter_scale=0.0))
    wide = collect_windows(clips, TrainConfig(seed=3, jitter=2, jitter_shift=0.4, jitter_scale=0.5))
    assert len(narrow[0]) == len(still[0]) == len(wide[0])  # as many windows, other boxes
    moved = lambda a, b: float(np.mean(np.abs(a[0].astype(int) - b[0])))  # noqa: E731
    assert 0 < moved(narrow, still) < moved(wide, still)
    for bad in (-0.1, 1.5, True):
        with pytest.raises(ValueError, match="'jitter_shift' field"):
            TrainConfig(jitter_shift=bad)


def test_the_box_scorer_rates_the_annotated_box_above_boxes_off_the_hand(synth_clips, synth_box_model):
    from handcoach.gestures import HandFinder

    model = synth_box_model
    w, b = model.box_scorer[:-1], model.box_scorer[-1]
    assert model.box_scorer.shape == (model.descriptor.n_output_features + 1,)
    assert model.info["box_scorer"]["samples"] > 100
    clip = list_clips(synth_clips)[0]
    ann = clip.annotation
    boxes = {bx.frame: bx.as_xywh() for bx in ann.boxes}
    finder = HandFinder(model.config)
    rated = []
    for i, t, frame in clip.frames():
        finder(frame, t)
        if i in boxes and ann.gesture_at(i) is not None and i % 7 == 0:
            x, y, bw, bh = boxes[i]
            at = lambda box: float(model.descriptor.describe(finder.window(box)) @ w + b)  # noqa: E731
            rated.append((at((x, y, bw, bh)), at((x + 0.6 * bw, y, bw, bh)), at((x - bw / 2, y - bh / 2, 2 * bw, 2 * bh))))
    rated = np.array(rated)
    assert len(rated) >= 5
    # on most frames the hand's own box is rated above one moved off it and one twice its size
    assert np.mean(rated[:, 0] > rated[:, 1]) >= 0.8 and np.mean(rated[:, 0] > rated[:, 2]) >= 0.8


def test_box_choice_needs_the_svms():
    with pytest.raises(ValueError, match="'box_choice' field.*'svm'"):
        TrainConfig(box_choice=True, classifier="cnn")
    with pytest.raises(ValueError, match="'box_choice' field"):
        TrainConfig(box_choice=1)


def test_cross_validation_reads_the_windows_as_the_recogniser_will_with_mirrored_reads(synth_clips):
    from dataclasses import replace

    from handcoach.gestures import RecognizerConfig, train_model

    clips = list_clips(synth_clips)
    config = TrainConfig(C_grid=(0.1,), threshold_grid=(0.0, 0.25), n_splits=2)
    plain = train_model(clips, config, progress=False, log=lambda *a: None)
    reads = train_model(clips, replace(config, recognizer=RecognizerConfig(mirror_reads=True)),
                        progress=False, log=lambda *a: None)
    assert reads.config.mirror_reads and not plain.config.mirror_reads
    # the same folds and fits, scored otherwise: the CV's figures differ
    assert [r["balanced_accuracy"] for r in reads.info["cv"]] != [r["balanced_accuracy"] for r in plain.info["cv"]]
