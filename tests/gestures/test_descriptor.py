import numpy as np
import pytest
from skimage.feature import local_binary_pattern

from handcoach.gestures import LBPTransformer

import synth


def test_a_flat_window_puts_its_interior_in_the_all_ones_uniform_code():
    X = np.full((1, 36), 100, np.uint8)  # 6 x 6
    f = LBPTransformer(method="uniform", grid=(1, 1)).fit_transform(X)
    # skimage reads outside the image as 0, so only the 4 x 4 interior sees all P=8
    # neighbours >= its centre: code 8 for 16 of the 36 pixels, square-rooted.
    assert f[0, 8] == pytest.approx(np.sqrt(16 / 36))


def test_cells_hold_the_square_root_of_their_code_fractions():
    rng = np.random.default_rng(0)
    img = rng.integers(1, 256, (8, 8)).astype(np.uint8)
    t = LBPTransformer(method="uniform", grid=(2, 2)).fit(img.reshape(1, -1))
    codes = local_binary_pattern(img, 8, 1.0, "uniform").astype(int)
    expected = []
    for cy in range(2):
        for cx in range(2):
            cell = codes[4 * cy:4 * cy + 4, 4 * cx:4 * cx + 4].ravel()
            expected.append(np.sqrt(np.bincount(cell, minlength=10) / 16))
    np.testing.assert_allclose(t.transform(img.reshape(1, -1))[0], np.concatenate(expected))


def test_zero_pixels_are_left_out_of_the_histograms():
    img = np.full((8, 8), 100, np.uint8)
    img[:, :4] = 0  # blanked background on the left
    f = LBPTransformer(method="uniform", grid=(1, 2)).fit_transform(img.reshape(1, -1))
    assert f[0, :10].sum() == 0.0          # the left cell holds no hand pixel
    assert f[0, 10:].sum() > 0.0


def test_pointing_up_and_pointing_down_give_different_features():
    img = np.zeros((48, 48, 3), np.uint8)
    synth.draw_hand(img, "positive", 24, 32, 7)
    up = np.maximum(img[:, :, 0], 0)
    down = up[::-1].copy()
    t = LBPTransformer().fit(up.reshape(1, -1))
    fu, fd = t.transform(np.stack([up, down]).reshape(2, -1))
    assert np.linalg.norm(fu - fd) > 0.5 * np.linalg.norm(fu)


def test_a_stack_of_images_is_accepted_like_flattened_rows():
    rng = np.random.default_rng(1)
    imgs = rng.integers(0, 256, (3, 16, 16)).astype(np.uint8)
    t = LBPTransformer(grid=(2, 2))
    np.testing.assert_array_equal(t.fit_transform(imgs), t.fit_transform(imgs.reshape(3, -1)))
    assert t.window_shape_ == (16, 16)


def test_describe_is_the_fast_path_of_transform():
    rng = np.random.default_rng(2)
    img = rng.integers(0, 256, (24, 24)).astype(np.uint8)
    t = LBPTransformer(grid=(3, 3)).fit(img.reshape(1, -1))
    np.testing.assert_array_equal(t.describe(img), t.transform(img.reshape(1, -1))[0])


def test_window_shape_that_does_not_fit_the_rows_is_an_error():
    with pytest.raises(ValueError, match="window_shape"):
        LBPTransformer(window_shape=(4, 4)).fit(np.zeros((1, 15)))


def test_bad_method_is_named():
    with pytest.raises(ValueError, match="'method' parameter of LBPTransformer"):
        LBPTransformer(method="fancy").fit(np.zeros((1, 16)))


def test_hog_cells_follow_the_lbp_histograms():
    X = np.random.default_rng(1).integers(1, 256, (2, 48 * 48))
    lbp = LBPTransformer().fit_transform(X)
    both = LBPTransformer(hog_cell=8).fit(X)
    f = both.transform(X)
    # 6 x 6 cells of 8 pixels -> 5 x 5 blocks of 2 x 2 cells, 9 orientation bins each
    assert f.shape == (2, lbp.shape[1] + 5 * 5 * 4 * 9) == (2, both.n_output_features)
    np.testing.assert_array_equal(f[:, :lbp.shape[1]], lbp)


def test_hog_of_a_vertical_edge_lies_in_the_horizontal_gradient_bin():
    img = np.full((16, 16), 40, np.uint8)
    img[:, 6:] = 200  # a vertical step: horizontal gradients only (0 degrees, bin 0)
    t = LBPTransformer(grid=(1, 1), hog_cell=8).fit(img.reshape(1, -1))
    hog = t.transform(img.reshape(1, -1))[0, 59:]
    assert hog.shape == (36,)  # one block of 2 x 2 cells
    cells = hog.reshape(4, 9)  # cell order: top-left, bottom-left, top-right, bottom-right
    assert np.all(cells[:, 1:] == 0)
    assert cells[0, 0] > 0 and cells[1, 0] > 0   # the edge is in the left cells
    assert cells[2, 0] == 0 and cells[3, 0] == 0
    img_t = np.ascontiguousarray(img.T)  # a horizontal step: vertical gradients (90 degrees, bin 4)
    cells = t.transform(img_t.reshape(1, -1))[0, 59:].reshape(4, 9)
    assert np.all(np.delete(cells, 4, axis=1) == 0) and cells[:, 4].sum() > 0


def test_hog_cell_is_checked():
    X = np.zeros((1, 48 * 48), np.uint8)
    with pytest.raises(ValueError, match="'hog_cell' parameter of LBPTransformer"):
        LBPTransformer(hog_cell=-1).fit(X)
    with pytest.raises(ValueError, match="hog_cell=32 leaves fewer than 2 x 2 cells in a 48x48 window"):
        LBPTransformer(hog_cell=32).fit(X)


def test_ternary_patterns_ignore_noise_below_their_threshold():
    rng = np.random.default_rng(3)
    img = np.full((24, 24), 120, np.uint8)
    img[:, 12:] = 180  # a step edge on a flat window
    noisy = (img.astype(int) + rng.integers(-2, 3, img.shape)).astype(np.uint8)  # |noise| <= 2
    X = np.stack([img, noisy]).reshape(2, -1)
    ltp = LBPTransformer(grid=(2, 2), ternary=5).fit(X).transform(X)
    lbp = LBPTransformer(grid=(2, 2)).fit(X).transform(X)
    np.testing.assert_array_equal(ltp[0], ltp[1])
    assert not np.array_equal(lbp[0], lbp[1])  # the noise flips LBP bits on the flat parts


def test_ternary_patterns_count_upper_and_lower_codes_apart():
    X = np.random.default_rng(4).integers(1, 256, (2, 32 * 32))
    t = LBPTransformer(grid=(2, 2), ternary=4).fit(X)
    f = t.transform(X)
    n = LBPTransformer(grid=(2, 2)).fit(X).n_output_features
    assert f.shape == (2, 2 * n) == (2, t.n_output_features)
    # every unmasked pixel has one upper and one lower code: each half holds the same mass
    # (a cell's squared features sum to its share of unmasked pixels)
    up, lo = (f[:, :n] ** 2).sum(axis=1), (f[:, n:] ** 2).sum(axis=1)
    np.testing.assert_allclose(up, lo)
    np.testing.assert_allclose(up, 4.0)


def test_ternary_threshold_is_checked():
    with pytest.raises(ValueError, match="'ternary' parameter of LBPTransformer"):
        LBPTransformer(ternary=-1).fit(np.zeros((1, 16)))
    with pytest.raises(ValueError, match="ternary patterns need P <= 16"):
        LBPTransformer(P=20, ternary=3).fit(np.zeros((1, 16)))
