import numpy as np
import pytest

from handcoach.learning.credit import CreditAssigner, GammaDelay, UniformDelay, delay_from_dict


def _fill(ca, hz, duration, n_bins=None):
    """Record steps of a 1/hz period over `duration` s; features = one-hot of the step index."""
    n = int(round(duration * hz))
    eye = np.eye(n)
    for k in range(n):
        ca.record(k / hz, eye[k])
    return n


def test_hand_worked_uniform_weights():
    ca = CreditAssigner(UniformDelay(0.2, 0.4), dt=0.1)
    for k in range(5):
        ca.record(0.1 * k, np.eye(5)[k])
    np.testing.assert_allclose(ca.credit(0.5), [0.0, 0.5, 0.5, 0.0, 0.0], atol=1e-12)
    # Mid-step feedback: t_f = 0.45 -> step 0.0 (lags 0.35..0.45): 0.25; 0.1 (0.25..0.35): 0.5;
    # 0.2 (0.15..0.25): 0.25.
    np.testing.assert_allclose(ca.credit(0.45), [0.25, 0.5, 0.25, 0.0, 0.0], atol=1e-12)


@pytest.mark.parametrize("delay", [UniformDelay(0.2, 0.8), GammaDelay(2.0, 0.28)])
def test_weights_sum_to_one_when_history_covers_the_window(delay):
    ca = CreditAssigner(delay, dt=0.02)
    _fill(ca, 50, 3.0)
    for t_f in (2.9, 3.0, 2.937):
        assert ca.mass(t_f) == pytest.approx(1.0, abs=1e-9)
        assert ca.credit(t_f).sum() == pytest.approx(1.0, abs=1e-9)


def test_short_history_credits_only_what_it_holds():
    ca = CreditAssigner(UniformDelay(0.2, 0.8), dt=0.1)
    for k in range(4):  # 0.0 .. 0.3
        ca.record(0.1 * k, np.ones(2))
    # t_f = 0.6: delays 0.2..0.8 cover steps starting -0.2..0.3; held steps 0.0..0.3 = 0.4 s of 0.6.
    assert ca.mass(0.6) == pytest.approx(4 / 6)


@pytest.mark.parametrize("delay", [UniformDelay(0.2, 0.8), GammaDelay(2.0, 0.28)])
@pytest.mark.parametrize("t_f", [4.0, 3.9, 4.1])
def test_same_teacher_is_credited_the_same_at_50_hz_and_5_hz(delay, t_f):
    fast = CreditAssigner(delay, dt=0.02)
    slow = CreditAssigner(delay, dt=0.2)
    _fill(fast, 50, 4.0)
    _fill(slow, 5, 4.0)
    c_fast, t_fast, _ = fast.weights(t_f)
    c_slow, t_slow, _ = slow.weights(t_f)
    assert c_fast.sum() == pytest.approx(c_slow.sum(), abs=1e-9)
    # The credited time profile: 50 Hz weights summed over each 0.2 s step equal the 5 Hz ones.
    bins = np.floor(t_fast / 0.2 + 1e-9).astype(int)
    per_bin = np.bincount(bins, weights=c_fast, minlength=20)
    slow_bins = np.round(t_slow / 0.2).astype(int)
    np.testing.assert_allclose(per_bin[slow_bins], c_slow, atol=1e-9)
    # And the credited (time-indicator) features agree too.
    f_fast = fast.credit(t_f)
    f_slow = slow.credit(t_f)
    f_fast_binned = np.bincount(np.arange(f_fast.size) // 10, weights=f_fast)
    np.testing.assert_allclose(f_fast_binned, f_slow, atol=1e-9)


def test_cached_regular_profile_equals_general_computation():
    ca = CreditAssigner(UniformDelay(0.2, 0.8), dt=0.02)
    rng = np.random.default_rng(0)
    for k in range(100):
        ca.record(0.02 * k, rng.random(8))
    c, _, _ = ca.weights(2.0)
    rows = ca._buf[ca._window()][ca.capacity - len(ca):]
    np.testing.assert_allclose(ca.credit(2.0), c @ rows, atol=1e-12)
    np.testing.assert_allclose(ca.credit(1.993), ca.weights(1.993)[0] @ rows, atol=1e-12)


def test_irregular_steps_use_their_own_durations():
    ca = CreditAssigner(UniformDelay(0.0, 1.0), dt=0.1)
    ca.record(0.0, np.array([1.0, 0.0]), dt=0.5)
    ca.record(0.5, np.array([0.0, 1.0]), dt=0.5)
    np.testing.assert_allclose(ca.credit(1.0), [0.5, 0.5])


def test_feedback_before_a_step_does_not_credit_it_and_clear_forgets():
    ca = CreditAssigner(UniformDelay(0.2, 0.8), dt=0.1)
    ca.record(1.0, np.ones(3))
    assert ca.mass(1.0) == 0.0
    ca.clear()
    assert len(ca) == 0 and ca.credit(2.0).tolist() == [0.0, 0.0, 0.0]


def test_history_is_bounded():
    ca = CreditAssigner(UniformDelay(0.2, 0.8), dt=0.02, slack=0.0)
    for k in range(1000):
        ca.record(0.02 * k, np.ones(2))
    assert len(ca) == ca.capacity == 42


def test_credit_by_tag_splits_per_action():
    ca = CreditAssigner(UniformDelay(0.2, 0.4), dt=0.1)
    for k, a in enumerate([0, 1, 1, 0, 2]):
        ca.record(0.1 * k, np.eye(5)[k], tag=a)
    by = ca.credit_by_tag(0.5, 3)
    np.testing.assert_allclose(by.sum(axis=0), ca.credit(0.5), atol=1e-12)
    np.testing.assert_allclose(by[1], [0, 0.5, 0.5, 0, 0], atol=1e-12)
    assert not by[0].any() and not by[2].any()


def test_gamma_delay_matches_its_density():
    g = GammaDelay(2.0, 0.28)
    x = np.array([0.1, 0.56, 1.5])
    expected = (1 - np.exp(-x / 0.28) * (1 + x / 0.28)) / 0.999  # Gamma(2) closed form
    np.testing.assert_allclose(g.cdf(x), expected, rtol=1e-10)
    assert g.cdf(10.0) == 1.0 and g.cdf(-1.0) == 0.0


@pytest.mark.parametrize("make", [
    lambda: UniformDelay(0.8, 0.2), lambda: UniformDelay(-0.1, 0.5), lambda: GammaDelay(0, 1),
    lambda: CreditAssigner(dt=0), lambda: CreditAssigner(delay="long"),
])
def test_bad_parameters_raise(make):
    with pytest.raises(ValueError):
        make()


def test_delays_round_trip_through_dict():
    for d in (UniformDelay(0.1, 0.3), GammaDelay(2.0, 0.28)):
        assert delay_from_dict(d.to_dict()) == d
