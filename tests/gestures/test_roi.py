import cv2
import numpy as np
import pytest

from handcoach.gestures import ColourEdgeROI, MotionROI, SkinBox, SkinHistogram, box_iou

import synth


def _bg(h=120, w=160, value=90):
    return np.full((h, w, 3), value, np.uint8)


def test_motion_roi_returns_the_box_of_the_largest_moving_blob():
    roi = MotionROI()
    roi(_bg())
    frame = _bg()
    frame[40:80, 60:90] = (80, 140, 200)   # the hand
    frame[5:12, 5:12] = (200, 200, 200)    # a smaller mover
    res = roi(frame)
    assert res.box == (60, 40, 30, 40)
    assert 30 * 40 - 8 <= res.area <= 30 * 40  # the elliptical opening rounds the corners
    assert res.mask[60, 75] == 255 and res.mask[8, 8] == 0


def test_with_gain_a_dimmed_room_is_not_motion_but_the_hand_in_it_is():
    rng = np.random.default_rng(0)
    room = rng.integers(60, 230, (120, 160, 3)).astype(np.uint8)  # a textured, bright room
    dimmed = (room * 0.8).astype(np.uint8)                           # the light 20 % lower
    dimmed[40:80, 60:90] = (80, 140, 200)                            # and a hand comes in
    found = {}
    for gain in (False, True):
        roi = MotionROI(gain=gain)
        for _ in range(3):
            roi(room)
        found[gain] = (roi(dimmed).box, float(np.mean(roi.foreground > 0)))
    assert found[True][0] == (60, 40, 30, 40) and found[True][1] < 0.07  # the hand alone moves
    # without it, most of the room "moves": the background is re-learnt and the hand is lost
    assert found[False][0] is None
    with pytest.raises(ValueError, match="'gain' parameter of MotionROI"):
        MotionROI(gain="yes")


def test_motion_roi_finds_the_largest_blobs_of_another_mask_as_it_finds_moving_ones():
    roi = MotionROI(min_area=0.01, arm_cut=False)
    mask = np.zeros((120, 160), np.uint8)
    mask[10:30, 10:40] = 255     # 600 pixels
    mask[60:100, 90:110] = 255   # 800 pixels
    mask[5:8, 150:153] = 255     # a speck below min_area (192 pixels)
    assert roi.blobs(mask, 5) == [(90, 60, 20, 40), (10, 10, 30, 20)]
    assert roi.blobs(mask, 1) == [(90, 60, 20, 40)]
    assert roi.blobs(np.zeros_like(mask), 3) == []


def test_the_arm_cut_of_each_candidate_is_the_cut_of_its_blob_alone_inside_or_on_the_border():
    from handcoach.gestures.roi import ArmCut

    mask = np.zeros((120, 160), np.uint8)
    mask[60:120, 70:80] = 255                  # a forearm from the bottom border ...
    cv2.circle(mask, (75, 50), 12, 255, -1)    # ... and its hand
    mask[10:40, 10:30] = 255                   # a mover inside the frame
    roi = MotionROI(min_area=0.01, arm_length=3.0)
    found = roi.blobs(mask, 5)
    n, labels = cv2.connectedComponents(mask, connectivity=8)
    alone = [ArmCut(length=3.0)(np.where(labels == i, 255, 0).astype(np.uint8))[0] for i in range(1, n)]
    assert sorted(found) == sorted(alone)
    assert (10, 10, 20, 30) in found           # the inner mover whole
    assert all(b[1] + b[3] < 120 for b in found)  # the forearm cut off


def test_the_gain_median_is_numpys():
    from handcoach.gestures.roi import _median

    rng = np.random.default_rng(5)
    for n in (1, 2, 3, 1200, 1201):
        a = rng.random(n).astype(np.float32)
        assert _median(a) == float(np.median(a))


def test_components_take_16_bit_labels_only_where_every_label_fits():
    from handcoach.gestures.roi import _components

    rng = np.random.default_rng(3)
    speckle = np.where(rng.random((120, 160)) < 0.3, 255, 0).astype(np.uint8)
    n, labels, stats, centroids = _components(speckle)
    m, labels32, stats32, centroids32 = cv2.connectedComponentsWithStats(speckle, connectivity=8)
    assert labels.dtype == np.uint16 and n == m > 100
    assert np.array_equal(labels, labels32) and np.array_equal(stats, stats32)
    # a checkerboard of isolated pixels: one component per 2 x 2 pixels, too many for 16 bits
    grid = np.zeros((600, 600), np.uint8)
    grid[::2, ::2] = 255
    n, labels, _, _ = _components(grid)
    assert labels.dtype == np.int32 and n == 300 * 300 + 1


def test_motion_roi_ignores_specks_smaller_than_min_area():
    roi = MotionROI(min_area=0.01)
    roi(_bg())
    frame = _bg()
    frame[50:54, 50:54] = 250
    assert roi(frame).box is None


def test_a_held_hand_stays_foreground_only_where_the_background_is_frozen():
    frozen, plain = MotionROI(alpha=0.2), MotionROI(alpha=0.2, alpha_foreground=0.2)
    frozen(_bg()), plain(_bg())
    hand = _bg()
    hand[40:80, 60:90] = (80, 140, 200)
    for _ in range(60):  # two seconds of a still hand at 30 fps
        held = frozen(hand, freeze=(55, 35, 40, 50))
        absorbed = plain(hand)
    assert held.box == (60, 40, 30, 40)
    assert absorbed.box is None


def test_motion_roi_relearns_the_background_when_the_whole_frame_changes():
    roi = MotionROI()
    roi(_bg(value=60))
    assert roi(_bg(value=200)).box is None   # the light switched: not a hand
    frame = _bg(value=200)
    frame[40:80, 60:90] = 20
    assert roi(frame).box == (60, 40, 30, 40)


def test_motion_roi_works_on_grey_frames():
    roi = MotionROI()
    roi(np.full((120, 160), 90, np.uint8))
    frame = np.full((120, 160), 90, np.uint8)
    frame[10:50, 20:40] = 180
    assert roi(frame).box == (20, 10, 20, 40)


def _step(roi, level, hand_level):
    """The box ``roi`` finds when a 30 x 40 hand of ``hand_level`` appears before a wall of ``level``."""
    wall = np.full((120, 160, 3), level, np.uint8)
    roi(wall)
    hand = wall.copy()
    hand[40:80, 60:90] = hand_level
    return roi(hand).box


def test_a_dark_threshold_finds_a_dark_hand_on_a_dark_wall_and_only_there():
    # a hand 15 grey levels from the wall: below the threshold of 22
    assert _step(MotionROI(), 30, 45) is None
    assert _step(MotionROI(dark_threshold=12), 30, 45) == (60, 40, 30, 40)  # dark: the threshold fell to 12
    # before a bright wall the full threshold applies: the same 15 levels are not motion
    assert _step(MotionROI(dark_threshold=12), 150, 165) is None
    # half way up (a wall of 40, threshold 22 * 40 / 64 = 13.75): 15 levels are motion, 13 are not
    assert _step(MotionROI(dark_threshold=12), 40, 55) == (60, 40, 30, 40)
    assert _step(MotionROI(dark_threshold=12), 40, 53) is None


@pytest.mark.parametrize("kwargs, name", [({"alpha": 2.0}, "alpha"), ({"close_size": 0}, "close_size"),
                                          ({"threshold": -1}, "threshold"), ({"dark_threshold": 30}, "dark_threshold"),
                                          ({"dark_level": 0}, "dark_level")])
def test_motion_roi_rejects_bad_parameters_by_name(kwargs, name):
    with pytest.raises(ValueError, match=f"'{name}' parameter of MotionROI"):
        MotionROI(**kwargs)


def test_colour_edges_keep_moving_edges_and_drop_the_static_background_edges():
    bg = synth.background((160, 120), seed=3)
    roi = ColourEdgeROI()
    roi(bg)
    frame = bg.copy()
    box = synth.draw_hand(frame, "neutral", 80, 70, 12)
    res = roi(frame)
    assert res.box is not None
    assert box_iou(res.box, box) > 0.5
    ys, xs = np.nonzero(res.mask)
    x, y, w, h = box
    # background edges right beside the hand change too (Canny's smoothing): allow 8 pixels
    inside = (xs >= x - 8) & (xs < x + w + 8) & (ys >= y - 8) & (ys < y + h + 8)
    assert inside.mean() > 0.95  # nothing of the textured background survives


def test_colour_edges_see_a_hand_of_another_colour_over_an_edge_of_the_background():
    bg = _bg()
    bg[:, 80:] = (90, 90, 200)  # a vertical background edge at x = 80
    roi = ColourEdgeROI()
    roi(bg)
    frame = bg.copy()
    frame[30:90, 70:90] = (200, 60, 60)  # a blue hand over the edge
    res = roi(frame)
    assert res.box is not None and box_iou(res.box, (70, 30, 20, 60)) > 0.8


def test_box_iou_of_hand_made_boxes():
    assert box_iou((0, 0, 10, 10), (0, 0, 10, 10)) == 1.0
    assert box_iou((0, 0, 10, 10), (5, 0, 10, 10)) == pytest.approx(50 / 150)
    assert box_iou((0, 0, 10, 10), (20, 20, 5, 5)) == 0.0
    assert box_iou(None, (0, 0, 1, 1)) == 0.0


def _hand_and_sleeve():
    frame = np.full((60, 80, 3), 90, np.uint8)
    frame[10:30, 20:40] = (80, 130, 200)   # a skin-coloured hand (BGR)
    frame[30:60, 24:36] = (160, 60, 40)    # its blue sleeve, which moves with it
    moving = np.zeros((60, 80), np.uint8)
    moving[10:30, 20:40] = 255
    moving[30:60, 24:36] = 255
    return frame, moving


def test_skin_box_cuts_a_box_down_to_the_hand_and_drops_the_sleeve():
    frame, moving = _hand_and_sleeve()
    assert SkinBox()(frame, moving, (20, 10, 20, 50)) == (20, 10, 20, 20)


def test_skin_box_keeps_the_largest_skin_region_of_the_box():
    frame, moving = _hand_and_sleeve()
    frame[50:54, 60:64] = (80, 130, 200)   # a small skin-coloured mover in the same box
    moving[50:54, 60:64] = 255
    assert SkinBox()(frame, moving, (18, 8, 50, 50)) == (20, 10, 20, 20)


def test_skin_box_leaves_the_box_without_enough_skin_or_colour():
    frame, moving = _hand_and_sleeve()
    frame[10:30, 20:40] = (40, 40, 40)     # a dark glove: nothing skin-coloured
    assert SkinBox()(frame, moving, (20, 10, 20, 50)) == (20, 10, 20, 50)
    frame, moving = _hand_and_sleeve()
    grey = frame[:, :, 1].copy()
    assert SkinBox()(grey, moving, (20, 10, 20, 50)) == (20, 10, 20, 50)
    assert SkinBox(min_fraction=0.9)(frame, moving, (20, 10, 20, 50)) == (20, 10, 20, 50)
    assert SkinBox()(frame, moving, None) is None


def test_skin_box_refuses_a_range_that_is_not_a_low_high_pair():
    with pytest.raises(ValueError, match="'cr' parameter of SkinBox"):
        SkinBox(cr=(180, 135))
    with pytest.raises(ValueError, match="'cb' parameter of SkinBox"):
        SkinBox(cb=70)
    with pytest.raises(ValueError, match="'min_fraction'"):
        SkinBox(min_fraction=2)


def test_skin_box_prepares_a_frame_once_for_the_boxes_of_all_its_tracks():
    frame, moving = _hand_and_sleeve()
    frame[2:8, 60:70] = (80, 130, 200)     # a second skin-coloured mover
    moving[2:8, 60:70] = 255
    sb = SkinBox()
    assert sb.cut((20, 10, 20, 50)) == (20, 10, 20, 50)   # nothing prepared yet: kept
    sb.prepare(frame, moving)
    assert sb.cut((20, 10, 20, 50)) == (20, 10, 20, 20)
    assert sb.cut((55, 0, 20, 12)) == (60, 2, 10, 6)
    sb.prepare(frame[:, :, 0].copy(), moving)               # a grey frame: boxes kept
    assert sb.cut((20, 10, 20, 50)) == (20, 10, 20, 50)


def _dim_hand_and_sleeve():
    """A hand in dim light, too grey for the fixed chroma range (Cr 132 < 135), on a blue
    sleeve, before a grey wall; both move."""
    frame = np.full((60, 80, 3), 50, np.uint8)
    frame[10:30, 20:40] = (20, 24, 32)     # the hand (BGR): hue 10, saturation 95, value 32
    frame[30:60, 24:36] = (90, 30, 20)     # the sleeve
    moving = np.zeros((60, 80), np.uint8)
    moving[10:60, 20:40] = 255
    return frame, moving


def test_skin_histogram_finds_exactly_the_colours_it_learnt_from_the_hand():
    frame, _ = _dim_hand_and_sleeve()
    hsv = cv2.cvtColor(frame, cv2.COLOR_BGR2HSV)
    model = SkinHistogram(min_samples=400)
    model.observe(hsv)
    hand = np.zeros((60, 80), np.uint8)
    hand[10:30, 20:40] = 255
    assert not model.ready and cv2.countNonZero(model.mask(hsv)) == 0
    model.learn(hsv, hand)
    assert model.ready and model.samples == 400
    np.testing.assert_array_equal(model.mask(hsv), hand)   # not the sleeve, not the wall
    model.reset()
    assert not model.ready and model.samples == 0


def test_skin_histogram_forgets_old_samples_at_its_decay_rate():
    frame, _ = _dim_hand_and_sleeve()
    hsv = cv2.cvtColor(frame, cv2.COLOR_BGR2HSV)
    model = SkinHistogram(decay=0.5, min_samples=1)
    model.observe(hsv)
    one = np.zeros((60, 80), np.uint8)
    one[10:12, 20:22] = 255                # 4 hand pixels a call
    for _ in range(3):
        model.learn(hsv, one)
    assert model.samples == 4 * (0.25 + 0.5 + 1)


def test_adaptive_skin_box_finds_a_dim_hand_once_it_learnt_its_colour():
    frame, moving = _dim_hand_and_sleeve()
    box = (20, 10, 20, 50)
    fixed = SkinBox()
    assert fixed(frame, moving, box) == box            # the fixed range sees no skin
    skin = SkinBox(adaptive={"min_samples": 100})
    skin.prepare(frame, moving)
    assert skin.cut(box) == box                        # nothing learnt yet: the fixed range
    skin.learn((20, 10, 20, 20))                       # a track on the hand read a gesture
    skin.prepare(frame, moving)
    assert skin.cut(box) == (20, 10, 20, 20)           # the hand, without its sleeve
    skin.reset()
    skin.prepare(frame, moving)
    assert skin.cut(box) == box


def test_skin_box_join_keeps_a_finger_the_mask_cut_off_the_palm():
    frame, moving = _hand_and_sleeve()
    frame[4:9, 30:34] = (80, 130, 200)     # a raised finger, one pixel above the palm
    moving[4:9, 30:34] = 255
    box = (18, 2, 24, 58)
    assert SkinBox()(frame, moving, box) == (20, 10, 20, 20)
    assert SkinBox(join=0.25)(frame, moving, box) == (20, 4, 20, 26)
    with pytest.raises(ValueError, match="'adaptive' parameter of SkinBox"):
        SkinBox(adaptive=3)
    with pytest.raises(ValueError, match="'bins' parameter of SkinHistogram"):
        SkinHistogram(bins=(30,))


def test_skin_box_keeps_a_box_that_is_mostly_skin_whole():
    frame, moving = _hand_and_sleeve()     # 400 hand pixels, 360 sleeve pixels moving
    box = (20, 10, 20, 50)
    assert SkinBox(keep_fraction=0.5)(frame, moving, box) == box
    assert SkinBox(keep_fraction=0.6)(frame, moving, box) == (20, 10, 20, 20)


def test_skin_histogram_with_a_hue_range_learns_the_hand_but_not_its_sleeve():
    frame, moving = _dim_hand_and_sleeve()
    hsv = cv2.cvtColor(frame, cv2.COLOR_BGR2HSV)
    hand = np.zeros((60, 80), np.uint8)
    hand[10:30, 20:40] = 255
    sleeve = np.zeros((60, 80), np.uint8)
    sleeve[30:60, 24:36] = 255
    # (the wall moving beside the sleeve is learnt too, but is more frequent in the frame)
    for hue, expected in ((None, hand | sleeve), ((170, 25), hand)):
        model = SkinHistogram(min_samples=1, hue=hue)
        model.observe(hsv)
        model.learn(hsv, moving)           # the whole moving box: hand and sleeve
        np.testing.assert_array_equal(model.mask(hsv), expected)
    with pytest.raises(ValueError, match="'hue' parameter of SkinHistogram"):
        SkinHistogram(hue=(170, 200))
