import math
import warnings

import numpy as np
import pytest

from handcoach.learning.features import RBFFeatures, cartpole_features, dribble_features


def test_one_dimension_matches_hand_computed_normalised_gaussians():
    rbf = RBFFeatures([[0.0, 1.0, 2.0]], sigmas=1.0)
    g = np.array([math.exp(-0.5 * 0.25), math.exp(-0.5 * 0.25), math.exp(-0.5 * 2.25)])
    np.testing.assert_allclose(rbf(np.array([0.5])), g / g.sum(), rtol=1e-12)


def test_grid_is_the_normalised_product_in_c_order():
    rbf = RBFFeatures([[0.0, 1.0], [0.0, 2.0, 4.0]], sigmas=[1.0, 2.0])
    x = np.array([0.3, 1.0])
    g = np.array([
        [math.exp(-0.5 * ((x[0] - a) ** 2 + ((x[1] - b) / 2.0) ** 2)) for b in (0.0, 2.0, 4.0)]
        for a in (0.0, 1.0)
    ])
    np.testing.assert_allclose(rbf(x), (g / g.sum()).ravel(), rtol=1e-12)


def test_ragged_grid_and_per_centre_sigmas_sum_to_one():
    rbf = RBFFeatures([[0.0], [0.0, 1.0, 2.0], [-1.0, 1.0]], sigmas=[1.0, [0.5, 1.0, 2.0], 1.0])
    f = rbf(np.array([0.2, 1.3, 0.1]))
    assert f.shape == (6,) and rbf.n_features == 6
    assert f.sum() == pytest.approx(1.0, abs=1e-12)


def test_cartpole_features_are_coach_gym_256_grid():
    rbf = cartpole_features()
    assert rbf.n_features == 256 and rbf.shape == (4, 4, 4, 4)
    np.testing.assert_allclose(rbf.centres_per_dim[0], np.linspace(-1.44, 1.44, 4))
    np.testing.assert_allclose(rbf.centres_per_dim[3], np.linspace(-0.4, 0.4, 4))
    np.testing.assert_allclose(rbf.sigmas[2], np.full(4, 0.084))
    # On a grid node the node's own feature is the largest.
    node = np.array([0.48, 0.04, -0.042, 0.4])
    assert np.argmax(rbf(node)) == np.ravel_multi_index((2, 2, 1, 3), (4, 4, 4, 4))


def test_dribble_features_are_30_over_0_to_3_m():
    rbf = dribble_features()
    assert rbf.n_features == 30
    assert rbf.centres_per_dim[0][[0, -1]].tolist() == [0.0, 3.0]
    assert rbf(np.array([1.5])).sum() == pytest.approx(1.0)


@pytest.mark.parametrize("x", [
    [1e3, 0.0, 0.0, 0.0], [1e300, -1e300, 1e300, -1e300], [np.inf, -np.inf, np.inf, 0.0],
    [-50.0, 30.0, 7.0, -90.0],
])
def test_far_outside_the_grid_features_stay_a_partition_of_unity_without_warnings(x):
    rbf = cartpole_features()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        f = rbf(np.array(x))
    assert np.isfinite(f).all()
    assert f.sum() == pytest.approx(1.0, abs=1e-12)


def test_far_off_state_tends_to_the_nearest_node():
    rbf = RBFFeatures([[0.0, 1.0]], sigmas=0.5)
    np.testing.assert_array_equal(rbf(np.array([1e6])), [0.0, 1.0])
    np.testing.assert_array_equal(rbf(np.array([-np.inf])), [1.0, 0.0])


def test_nan_observation_raises():
    with pytest.raises(ValueError, match="NaN"):
        cartpole_features()(np.array([0.0, np.nan, 0.0, 0.0]))
    with pytest.raises(ValueError, match="NaN"):
        cartpole_features()(np.array([[0.0, np.nan, 0.0, 0.0]]))


def test_wrong_shape_raises_naming_expected_shape():
    with pytest.raises(ValueError, match=r"\(4,\)"):
        cartpole_features()(np.zeros(3))


def test_batch_equals_rows():
    rbf = cartpole_features()
    X = np.random.default_rng(0).normal(size=(20, 4)) * [1.0, 0.2, 0.1, 0.5]
    X[3] = [1e4, 0, 0, 0]
    np.testing.assert_allclose(rbf(X), np.stack([rbf(r) for r in X]), atol=1e-15)


@pytest.mark.parametrize("centres, sigmas", [
    ([], 1.0), ([[0.0, np.nan]], 1.0), ([[0.0, 1.0]], 0.0), ([[0.0, 1.0]], [1.0, 2.0]),
    ([[0.0, 1.0]], [[1.0, 2.0, 3.0]]),
])
def test_bad_parameters_raise(centres, sigmas):
    with pytest.raises(ValueError, match="RBFFeatures"):
        RBFFeatures(centres, sigmas)


def test_round_trips_through_dict():
    rbf = cartpole_features()
    assert RBFFeatures.from_dict(rbf.to_dict()) == rbf


@pytest.mark.parametrize("shape", [(3,), (4, 5), (3, 4, 2), (4, 4, 4, 4), (2, 3, 2, 3, 2)])
def test_fast_path_equals_the_shifted_path_near_and_far_and_never_aliases(shape):
    rbf = RBFFeatures([np.linspace(-1, 1, k) for k in shape], 0.5)
    rng = np.random.default_rng(0)
    for scale in (0.5, 3.0, 20.0):
        for x in rng.normal(size=(10, len(shape))) * scale:
            expected = rbf._outer(rbf.memberships(x))
            np.testing.assert_allclose(rbf(x), expected, atol=1e-14)
    a, b = rbf(np.zeros(len(shape))), rbf(np.ones(len(shape)))
    assert not np.shares_memory(a, b)


def test_grid_far_from_the_origin_keeps_its_precision():
    rbf = RBFFeatures([[1000.0, 1000.01, 1000.02]], sigmas=0.01)
    x = np.array([1000.013])
    g = np.exp(-0.5 * ((x[0] - np.array([1000.0, 1000.01, 1000.02])) / 0.01) ** 2)
    np.testing.assert_allclose(rbf(x), g / g.sum(), rtol=1e-9)


def test_wide_grid_edges_match_the_shifted_path():
    rbf = RBFFeatures([np.linspace(0.0, 99.0, 100)], sigmas=1.0)
    for v in (0.0, 3.3, 50.5, 97.2, 99.0, 104.0, -8.0):
        x = np.array([v])
        np.testing.assert_allclose(rbf(x), rbf._outer(rbf.memberships(x)), atol=1e-12)
