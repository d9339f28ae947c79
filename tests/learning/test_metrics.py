"""Table 1 metrics: AP, EC (band) and EC (smoothed), on hand-made curves."""
import numpy as np
import pytest

from handcoach.learning.metrics import (
    average_performance,
    episodes_to_convergence,
    episodes_to_threshold,
    first_episode_reaching,
)


def test_ap_is_the_mean_of_the_last_five_returns():
    assert average_performance([1, 2, 3, 4, 5, 6, 7]) == 5.0
    assert average_performance([4, 8]) == 6.0  # fewer than five: all of them
    assert average_performance([1, 2, 3], last=1) == 3.0


def test_ec_band_is_the_first_episode_from_which_every_return_is_within_ten_percent():
    returns = [10, 50, 100, 95, 100, 102, 98]  # AP 99, band 89.1..108.9
    assert episodes_to_convergence(returns) == 3
    # One collapse late on pushes EC past it.
    assert episodes_to_convergence([100, 100, 100, 20, 100, 100, 100, 100, 100]) == 5
    assert episodes_to_convergence([5, 5, 5]) == 1
    assert episodes_to_convergence([0, 0, 0, 100]) is None  # AP 25: never within 10 %


def test_ec_smoothed_is_the_first_forward_five_episode_mean_reaching_ninety_percent_of_ap():
    assert episodes_to_threshold([0, 100, 100, 100, 100, 100], window=2) == 2
    # A jump to the plateau at episode 3 gives EC 3 (the window looks forward, no lag).
    assert episodes_to_threshold([10, 20, 5000, 5000, 5000, 5000, 5000, 5000, 5000]) == 3
    # The same late collapse that moves the band EC does not move it.
    returns = [0, 100, 100, 100, 100, 60, 100, 100, 100, 100, 100]
    assert episodes_to_threshold(returns) == 2  # mean(100, 100, 100, 100, 60) = 92 >= 90
    assert episodes_to_convergence(returns) == 7


def test_negative_returns_use_the_magnitude_of_ap():
    returns = [-500, -200, -110, -100, -100, -100, -100]
    assert average_performance(returns) == pytest.approx(-102.0)
    assert episodes_to_convergence(returns) == 3
    assert episodes_to_threshold(returns, window=1) == 3  # threshold -102 / 0.9 = -113.3


def test_first_episode_reaching_a_level():
    assert first_episode_reaching([10, 5000, 20], 5000) == 2
    assert first_episode_reaching([10, 20], 5000) is None


def test_bad_curves_and_parameters_are_refused_with_a_message():
    with pytest.raises(ValueError, match="non-empty"):
        average_performance([])
    with pytest.raises(ValueError, match="finite; episode"):
        episodes_to_convergence([1.0, np.nan, 2.0])
    with pytest.raises(ValueError, match="'last'"):
        average_performance([1, 2], last=0)
    with pytest.raises(ValueError, match="'frac'"):
        episodes_to_threshold([1, 2], frac=1.5)
