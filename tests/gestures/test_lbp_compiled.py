"""The compiled LBP histograms are scikit-image's, code for code (not close: equal)."""
import itertools

import numpy as np
import pytest
from skimage.feature import local_binary_pattern

from handcoach.gestures import LBPTransformer
from handcoach.gestures._lbp import code_table


def skimage_counts(t, img):
    """The per-cell code counts as scikit-image's LBP gives them (the reference)."""
    codes = local_binary_pattern(img, t.P, t.R, t.method).astype(np.intp).ravel()
    idx = t._offset + codes
    if t.mask_zero:
        idx = idx[img.ravel() != 0]
    return np.bincount(idx, minlength=t._n_cells * t._bins).astype(np.float64)


def windows(shape, rng):
    """Random texture, three-level images full of ties, a flat patch on a blanked background,
    and a constant image: the cases where an interpolated neighbour equals the centre."""
    h, w = shape
    patch = np.zeros(shape, np.uint8)
    patch[3:-3, 4:-4] = rng.integers(100, 103, (h - 6, w - 8))
    return [rng.integers(0, 256, shape).astype(np.uint8),
            (rng.integers(0, 3, shape) * 40).astype(np.uint8),
            patch,
            np.full(shape, 7, np.uint8)]


@pytest.mark.parametrize("method", ["nri_uniform", "uniform", "default", "ror"])
@pytest.mark.parametrize("P,R", [(8, 1.0), (4, 1.5), (12, 2.0)])
def test_compiled_counts_equal_scikit_image_codes(method, P, R):
    rng = np.random.default_rng(P)
    for shape, mask_zero in itertools.product([(24, 24), (13, 19)], [True, False]):
        t = LBPTransformer(P=P, R=R, method=method, grid=(3, 2), window_shape=shape,
                           mask_zero=mask_zero).fit(np.zeros((1, shape[0] * shape[1])))
        for img in windows(shape, rng):
            np.testing.assert_array_equal(t._describe_lbp(img), skimage_counts(t, img))


# the reference is scikit-image on a float image, which warns that floats may count unexpectedly
@pytest.mark.filterwarnings("ignore:Applying `local_binary_pattern` to floating-point images")
def test_float_windows_are_counted_as_scikit_image_counts_them():
    rng = np.random.default_rng(1)
    t = LBPTransformer(window_shape=(20, 20)).fit(np.zeros((1, 400)))
    img = rng.random((20, 20)) * 255
    np.testing.assert_array_equal(t._describe_lbp(img), skimage_counts(t, img))


def test_more_neighbours_than_the_table_holds_go_to_scikit_image():
    t = LBPTransformer(P=17, R=2.0, method="uniform", window_shape=(12, 12)).fit(np.zeros((1, 144)))
    img = np.random.default_rng(2).integers(0, 256, (12, 12)).astype(np.uint8)
    assert t._lbp is None
    np.testing.assert_array_equal(t._describe_lbp(img), skimage_counts(t, img))


def test_code_table_of_nri_uniform_numbers_the_rotations_of_each_run_of_ones():
    table = code_table(4, "nri_uniform")
    assert table[0b0000] == 0 and table[0b1111] == 4 * 3 + 1   # the two constant patterns
    assert table[0b0101] == 4 * 3 + 2                            # non-uniform (4 changes)
    ones = [table[v] for v in (0b0001, 0b0010, 0b0100, 0b1000)]  # one neighbour set: codes 1..4
    assert sorted(ones) == [1, 2, 3, 4]


def test_describe_names_a_window_of_another_shape():
    t = LBPTransformer(window_shape=(16, 16)).fit(np.zeros((1, 256)))
    with pytest.raises(ValueError, match=r"shape \(8, 8\).*\(16, 16\)"):
        t.describe(np.zeros((8, 8), np.uint8))
