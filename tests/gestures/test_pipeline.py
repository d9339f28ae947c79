import cv2
import numpy as np
import pytest

from handcoach.datasets import list_clips
from handcoach.gestures import ColourEdgeROI, GestureRecognizer, HandFinder, RecognizerConfig, box_iou, iter_capture

import synth


def _track(frames, finder=None):
    finder = finder or HandFinder()
    return [finder(f, i / 30) for i, f in enumerate(frames)]


def test_the_hand_is_tracked_while_it_is_held_still():
    frames, boxes, (start, end) = synth.stream("neutral", size=(160, 120), n_hold=40)
    obs = _track(frames + [frames[0]] * 10)  # ten frames after the hand has left
    ious = [box_iou(o.box, b) for o, b in zip(obs[start:end], boxes[start:end])]
    assert min(ious) > 0.8  # a still hand is not absorbed into the background
    assert obs[-1].box is None  # and the track ends when it has left


def test_boxes_are_in_frame_pixels_whatever_the_working_resolution():
    frames, boxes, (start, end) = synth.stream("positive", size=(640, 480))
    obs = _track(frames, HandFinder(RecognizerConfig(working_width=160)))
    assert np.mean([box_iou(o.box, b) for o, b in zip(obs[start:end], boxes[start:end])]) > 0.8


def test_grey_frames_are_tracked_like_colour_ones():
    frames, boxes, (start, end) = synth.stream("reward", size=(160, 120))
    grey = [cv2.cvtColor(f, cv2.COLOR_BGR2GRAY) for f in frames]
    obs = _track(grey)
    assert np.mean([box_iou(o.box, b) for o, b in zip(obs[start:end], boxes[start:end])]) > 0.8


def test_the_window_is_square_normalised_and_blanks_the_background():
    frames, boxes, (start, end) = synth.stream("neutral", size=(160, 120))
    obs = _track(frames)[start + 5]
    assert obs.window.shape == (48, 48) and obs.window.dtype == np.uint8
    assert 0.1 < (obs.window > 0).mean() < 0.9


def test_a_frame_of_another_size_mid_stream_is_an_error():
    finder = HandFinder()
    finder(np.zeros((120, 160, 3), np.uint8), 0.0)
    with pytest.raises(ValueError, match="frame of size 320x240 in a stream of 160x120"):
        finder(np.zeros((240, 320, 3), np.uint8), 0.1)
    finder.reset()
    finder(np.zeros((240, 320, 3), np.uint8), 0.2)  # a new stream may have another size


def test_frames_that_are_not_images_are_refused():
    with pytest.raises(ValueError, match="uint8"):
        HandFinder()(np.zeros((120, 160, 3)), 0.0)
    with pytest.raises(TypeError, match="numpy array"):
        HandFinder()("frame.png", 0.0)


def test_the_recogniser_emits_the_held_gestures_of_a_clip(synth_clips, synth_model):
    clip = list_clips(synth_clips)[0]
    rec = GestureRecognizer(synth_model)
    events = [ev for i, t, f in clip.frames() for ev in rec.process(f, t)]
    held = [s.gesture for s in clip.annotation.segments]
    assert [e.gesture for e in events] == held
    starts = [s.start / clip.fps for s in clip.annotation.segments]
    assert all(abs(e.t - s) < 0.5 for e, s in zip(events, starts))


def test_nothing_is_emitted_on_a_clip_without_a_hand(synth_clips, synth_model):
    clip = [c for c in list_clips(synth_clips) if c.name == "empty"][0]
    rec = GestureRecognizer(synth_model)
    assert [ev for i, t, f in clip.frames() for ev in rec.process(f, t)] == []
    assert rec.current_hold is None


def test_iter_capture_reads_a_video_file_with_its_timestamps(synth_clips):
    cap = cv2.VideoCapture(str(synth_clips / "c0.mkv"))
    ts = [t for t, _ in iter_capture(cap)]
    cap.release()
    assert len(ts) > 10 and all(b > a for a, b in zip(ts, ts[1:]))


def test_iter_capture_refuses_a_capture_that_did_not_open(tmp_path):
    with pytest.raises(ValueError, match="not open"):
        next(iter_capture(cv2.VideoCapture(str(tmp_path / "missing.mkv"))))


def _hand_with_sleeve(n=30, size=(160, 120), hand=(80, 130, 200)):
    """A skin-coloured hand on a blue sleeve that moves with it (not reaching any border, so
    `ArmCut` cannot tell them apart); returns the frames and the hand's boxes."""
    w, h = size
    bg = synth.background(size, seed=3)
    frames, boxes = [bg.copy()] * 5, [None] * 5
    for i in range(n):
        img = bg.copy()
        x = 40 + min(i, 15) * 2  # moves in, then holds still
        img[40:100, x + 4:x + 20] = (160, 60, 40)   # the sleeve, below the hand
        img[20:44, x:x + 24] = hand                  # the hand
        frames.append(img)
        boxes.append((x, 20, 24, 24))
    return frames, boxes


def test_the_window_box_covers_the_hand_and_not_the_sleeve_it_moves_with():
    frames, boxes = _hand_with_sleeve()
    for config, low, high in ((RecognizerConfig(), 0.8, 1.0), (RecognizerConfig(skin=None), 0.0, 0.5)):
        obs = _track(frames, HandFinder(config))
        ious = [box_iou(o.box, b) for o, b in zip(obs[15:], boxes[15:])]
        assert low <= min(ious) and max(ious) <= high, (config.skin, ious)


def test_a_dim_hand_is_cut_from_its_sleeve_once_its_colour_is_learnt():
    # too grey for the fixed chroma range (Cr 132 < 135): only the learnt colour finds it
    frames, boxes = _hand_with_sleeve(n=40, hand=(20, 24, 32))
    for config, low, high in ((RecognizerConfig(), 0.8, 1.0), (RecognizerConfig(skin={}), 0.0, 0.5)):
        finder = HandFinder(config)
        obs = []
        for i, f in enumerate(frames):
            obs.append(finder(f, i / 30))
            if obs[-1].box is not None and i < 20:
                finder.learn_skin(boxes[i])  # as when the hand's window read a gesture
        ious = [box_iou(o.box, b) for o, b in zip(obs[30:], boxes[30:])]
        assert low <= min(ious) and max(ious) <= high, (config.skin, ious)
        if finder.skin.model is not None:
            assert finder.skin.model.ready
            finder.reset()  # a new stream, maybe another person
            assert not finder.skin.model.ready


def _hand_joined_to_a_larger_skin_mover(n=40, size=(160, 120)):
    """A hand joined by a blue bar to a larger skin-coloured mover (a bare arm, a face): one
    motion blob, whose largest skin region is not the hand; returns the frames and the hand's
    boxes."""
    bg = synth.background(size, seed=3)
    frames, boxes = [bg.copy()] * 5, [None] * 5
    for i in range(n):
        img = bg.copy()
        x = 20 + min(i, 15) * 2
        img[28:36, x + 24:x + 44] = (160, 60, 40)      # the bar
        img[12:52, x + 44:x + 84] = (80, 130, 200)     # the larger skin-coloured mover
        img[20:44, x:x + 24] = (80, 130, 200)          # the hand
        frames.append(img)
        boxes.append((x, 20, 24, 24))
    return frames, boxes


def test_skin_regions_find_a_hand_whose_motion_blob_holds_a_larger_skin_region():
    frames, boxes = _hand_joined_to_a_larger_skin_mover()
    for regions, low, high in ((2, 0.8, 1.0), (0, 0.0, 0.5)):
        finder = HandFinder(RecognizerConfig(skin_regions=regions))
        best = []
        for i, f in enumerate(frames):
            obs = finder(f, i / 30)
            if boxes[i] is not None and i < 20:
                finder.learn_skin(boxes[i])  # as when the hand's window read a gesture
            if i >= 30:
                best.append(max([box_iou(b, boxes[i]) for _, b, _ in obs.tracks] or [0.0]))
        assert finder.skin.learnt
        assert low <= min(best) and max(best) <= high, (regions, best)


def test_a_configuration_saved_before_skin_regions_adds_no_skin_candidates():
    d = {k: v for k, v in RecognizerConfig().to_dict().items() if k != "skin_regions"}
    assert RecognizerConfig.from_dict(d).skin_regions == 0
    assert RecognizerConfig.from_dict(RecognizerConfig().to_dict()).skin_regions == 2
    with pytest.raises(ValueError, match="'skin_regions' field"):
        RecognizerConfig(skin_regions=-1)


def test_a_configuration_saved_before_the_skin_setting_keeps_the_whole_tracked_box():
    old = RecognizerConfig.from_dict({k: v for k, v in RecognizerConfig().to_dict().items() if k != "skin"})
    assert old.skin is None and HandFinder(old).skin is None
    new = RecognizerConfig.from_dict(RecognizerConfig().to_dict())
    assert new.skin == {"adaptive": {}} and HandFinder(new).skin.model is not None
    fixed = RecognizerConfig.from_dict({**RecognizerConfig().to_dict(), "skin": {}})
    assert HandFinder(fixed).skin.model is None   # a model written with the fixed range only
    with pytest.raises(ValueError, match="'skin' field"):
        RecognizerConfig(skin=[1, 2])


def test_the_default_background_follows_the_room_s_light_and_older_configurations_do_not():
    assert RecognizerConfig().motion == {"gain": True}
    assert HandFinder().motion.gain is True and HandFinder().motion.dark_threshold is None
    old = RecognizerConfig.from_dict({**RecognizerConfig().to_dict(), "motion": {}})  # as saved before
    assert HandFinder(old).motion.gain is False and HandFinder(old).motion.dark_threshold is None


def test_a_box_scorer_reads_each_track_at_the_candidate_box_it_rates_highest(synth_clips, synth_box_model):
    from handcoach.gestures.pipeline import candidate_boxes

    rec = GestureRecognizer(synth_box_model)
    w = synth_box_model.box_scorer[:-1]
    clip = list_clips(synth_clips)[0]
    checked = 0
    for i, t, frame in clip.frames():
        tracks = rec.finder(frame, t).tracks  # what process() reads the tracks of
        for tid, box, win in tracks if i % 9 == 0 else ():
            _, chosen, cwin = rec._choose_box(tid, box, win)
            rates = [float(synth_box_model.descriptor.describe(rec.finder.window(b)) @ w) for b in candidate_boxes(box)]
            assert chosen == pytest.approx(candidate_boxes(box)[int(np.argmax(rates))])
            np.testing.assert_array_equal(cwin, rec.finder.window(chosen))
            checked += 1
    assert checked >= 5


def test_a_flat_box_scorer_reads_every_track_at_its_own_box(synth_clips, synth_box_model):
    import dataclasses

    flat = dataclasses.replace(synth_box_model, box_scorer=np.zeros_like(synth_box_model.box_scorer))
    plain = dataclasses.replace(synth_box_model, box_scorer=None)
    clip = list_clips(synth_clips)[1]
    runs = []
    for model in (flat, plain):
        rec = GestureRecognizer(model)
        runs.append([(e.t, e.gesture) for i, t, frame in clip.frames() for e in rec.process(frame, t)])
    assert runs[0] == runs[1] and runs[0]


def test_mirrored_reads_score_a_window_and_its_mirror_the_same(synth_model):
    from dataclasses import replace

    from handcoach.gestures import GestureRecognizer

    rng = np.random.default_rng(0)
    side = synth_model.config.window_side
    w = rng.integers(0, 256, (side, side), dtype=np.uint8)
    w[:, : side // 3] = 0  # a lopsided window: its mirror reads otherwise
    m = np.ascontiguousarray(w[:, ::-1])
    once = GestureRecognizer(synth_model)
    assert not np.allclose(once.classify(w)[2], once.classify(m)[2])
    twice = GestureRecognizer(replace(synth_model, config=replace(synth_model.config, mirror_reads=True)))
    np.testing.assert_allclose(twice.classify(w)[2], twice.classify(m)[2], rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(twice.classify(w)[2], (once.classify(w)[2] + once.classify(m)[2]) / 2, rtol=1e-6)


def test_mirror_reads_is_checked_and_configurations_from_before_read_once():
    from handcoach.gestures import RecognizerConfig

    with pytest.raises(ValueError, match="'mirror_reads' field"):
        RecognizerConfig(mirror_reads="yes")
    old = RecognizerConfig().to_dict()
    del old["mirror_reads"]
    assert RecognizerConfig.from_dict(old).mirror_reads is False


def test_smooth_is_checked_and_configurations_from_before_do_not_smooth():
    for bad in (1.0, -0.5, float("nan"), False):
        with pytest.raises(ValueError, match="'smooth' field of RecognizerConfig must be a number in \\[0, 1\\)"):
            RecognizerConfig(smooth=bad)
    old = RecognizerConfig().to_dict()
    del old["smooth"]
    assert RecognizerConfig.from_dict(old).smooth == 0.0


def test_a_smoothing_recogniser_reads_each_track_at_its_smoothed_scores(synth_clips, synth_model):
    """Every track's label and score on every frame are those of the running mean
    ``a * last + (1 - a) * this frame's`` of its windows' scores, the threshold applied after."""
    from dataclasses import replace

    alpha = 0.6
    rec = GestureRecognizer(replace(synth_model, config=replace(synth_model.config, smooth=alpha)))
    raw_of = {}
    classify_many = rec.classify_many

    def spy(windows):
        out = classify_many(windows)
        raw_of.update({id(w): r[2] for w, r in zip(windows, out)})
        return out

    rec.classify_many = spy
    clip = list_clips(synth_clips)[0]
    expected, last, raw, checked, differ = {}, {}, {}, 0, 0
    threshold, none = synth_model.classifier.threshold, synth_model.classifier.none_label
    gestures = list(synth_model.classifier.gestures_)
    for _, t, frame in clip.frames():
        raw_of.clear()
        rec.process(frame, t)
        now = {}
        for tid, _, win in rec.last.observation.tracks:
            raw[tid] = raw_of.get(id(win), raw.get(tid))  # an unchanged window keeps its reading
            now[tid] = raw[tid] if tid not in last else alpha * last[tid] + (1 - alpha) * raw[tid]
        last = now
        for tid, named, score in rec.last.tracks:
            j = int(np.argmax(now[tid]))
            assert named == gestures[j] and score == pytest.approx(now[tid][j])
            checked += 1
            differ += abs(score - float(np.max(raw[tid]))) > 1e-6
        label = rec.last.label
        best = max(rec.last.tracks, key=lambda o: o[2], default=None)
        if best is not None:
            assert label == (best[1] if best[2] >= threshold else none)
    assert checked > 50 and differ > 10  # the smoothing changed scores, on many frames


def _first_event(model, frames, step):
    """(seconds from the hold's first frame to the first event, the recogniser) when every
    ``step``-th frame of a 30 fps stream is shown, at its own time."""
    rec = GestureRecognizer(model)
    for i in range(0, len(frames), step):
        if rec.process(frames[i], i / 30.0):
            return rec.last.t, rec
    return None, rec


def test_a_stream_at_half_the_models_frame_rate_holds_after_the_same_time(synth_model):
    from dataclasses import replace

    assert synth_model.config.fps == 30.0  # train_model writes its clips' rate
    model = replace(synth_model, config=replace(synth_model.config, decoder={"k": 8, "release": 3}))
    frames, _, _ = synth.stream("positive", seed=3, n_hold=40)
    t30, rec30 = _first_event(model, frames, 1)
    t15, rec15 = _first_event(model, frames, 2)
    assert t30 is not None and t15 is not None and rec30.decoder.k == 8
    assert rec15.rate == pytest.approx(15.0) and rec15.decoder.k == 4  # 8 frames at 30 fps = 4 at 15
    # A model without a rate counts frames as they come. On the same frames at the same times
    # (the same windows and labels) its hold starts four frames of 15 fps later: the 8 frames
    # that take 0.27 s at 30 fps take 0.53 s there, where the retimed decoder's 4 take 0.27 s.
    fixed = replace(model, config=replace(model.config, fps=None))
    t15_fixed, rec = _first_event(fixed, frames, 2)
    assert rec.decoder.k == 8 and rec.rate is None
    assert t15_fixed - t15 == pytest.approx(4 / 15)
    # and a hold never starts on fewer than MIN_HOLD_FRAMES: the model's k = 4 stays 4 at 15 fps
    _, rec = _first_event(synth_model, frames, 2)
    assert rec.rate == pytest.approx(15.0) and rec.decoder.k == 4


def test_a_recogniser_keeps_its_settings_at_its_own_rate_and_forgets_the_rate_on_reset(synth_model):
    frames, _, _ = synth.stream("reward", seed=4)
    rec = GestureRecognizer(synth_model)
    for i, f in enumerate(frames[:6]):
        rec.process(f, i / 28.0)  # within RETIME_TOLERANCE of 30: nothing changes
    assert rec.rate == pytest.approx(28.0) and rec.decoder.k == 4
    for i, f in enumerate(frames[6:18]):  # the camera speeds up
        rec.process(f, 5 / 28.0 + (i + 1) / 60.0)
    assert rec.rate == pytest.approx(60.0) and rec.decoder.k == 8  # the median of the last 15 intervals
    rec.reset()
    assert rec.rate is None and rec.decoder.k == 4


def test_a_bad_frame_rate_in_a_configuration_is_named():
    with pytest.raises(ValueError, match="'fps' field of RecognizerConfig must be a number > 0 or None"):
        RecognizerConfig(fps=0)


def test_other_track_k_reaches_the_decoder_is_retimed_with_k_and_is_checked(synth_model):
    from dataclasses import replace

    from handcoach.gestures.pipeline import retimed

    config = replace(synth_model.config, decoder={"k": 8, "release": 3}, other_track_k=12)
    assert config.fps == 30.0
    assert GestureRecognizer(replace(synth_model, config=config)).decoder.other_k == 12
    assert retimed(config, 15.0).other_track_k == 6 and retimed(config, 60.0).other_track_k == 24
    assert retimed(replace(config, other_track_k=None), 15.0).other_track_k is None
    frames, _, _ = synth.stream("positive", seed=3, n_hold=20)
    rec = GestureRecognizer(replace(synth_model, config=config))
    for i in range(0, 12, 2):
        rec.process(frames[i], i / 30.0)  # a stream at 15 fps
    assert (rec.decoder.k, rec.decoder.other_k) == (4, 6)
    for bad, match in (({"other_track_k": 4}, "must be None or a whole number of frames >= k \\(8\\)"),
                       ({"other_track_k": 12, "per_track_holds": False}, "needs per_track_holds=True"),
                       ({"other_track_k": 12, "decoder": {"k": 6, "steady": True}}, "needs steady=False")):
        with pytest.raises(ValueError, match="'other_track_k' field of RecognizerConfig " + match):
            replace(config, **bad)


def test_a_finder_retimed_keeps_its_stages_time_constants_and_comes_back(synth_model):
    finder = HandFinder(synth_model.config)
    alpha, missed = finder.motion.alpha, finder._max_missed
    finder.retime(2.0)  # twice the frames a second: half the learning per frame, twice the frames to coast
    assert (1 - finder.motion.alpha) ** 2 == pytest.approx(1 - alpha)
    assert (1 - finder.edges.alpha) ** 2 == pytest.approx(1 - ColourEdgeROI().alpha)
    assert finder._tracker_kw["max_missed"] == 2 * missed
    finder.retime(1.0)
    assert finder.motion.alpha == alpha and finder._tracker_kw["max_missed"] == missed


def test_a_recogniser_at_twice_the_models_rate_retimes_its_finder_and_a_reset_undoes_it(synth_model):
    frames, _, _ = synth.stream("neutral", seed=5)
    rec = GestureRecognizer(synth_model)
    alpha = rec.finder.motion.alpha
    for i, f in enumerate(frames[:20]):  # the hand comes in from frame 8
        rec.process(f, i / 60.0)
    assert rec.finder.motion.alpha < alpha and rec.finder.tracks
    assert all(tr.max_missed == 2 * rec.finder._max_missed for tr in rec.finder.tracks)
    rec.reset()
    assert rec.finder.motion.alpha == alpha
