"""CartPole-v0: textbook dynamics, episode rules, rendering."""
import gymnasium as gym
import numpy as np
import pytest

import handcoach.sims as sims
from handcoach.sims import CartPoleEnv


def barto_derivative(s, force):
    """Barto et al. (1983) as Gymnasium's CartPole-v1 writes them (frictionless)."""
    x, x_dot, theta, theta_dot = s
    g, m_cart, m_pole, l = 9.8, 1.0, 0.1, 0.5
    total = m_cart + m_pole
    c, sn = np.cos(theta), np.sin(theta)
    temp = (force + m_pole * l * theta_dot**2 * sn) / total
    theta_acc = (g * sn - c * temp) / (l * (4.0 / 3.0 - m_pole * c**2 / total))
    x_acc = temp - m_pole * l * theta_acc * c / total
    return np.array([x_dot, x_acc, theta_dot, theta_acc])


def rk4(s, force, h):
    k1 = barto_derivative(s, force)
    k2 = barto_derivative(s + h / 2 * k1, force)
    k3 = barto_derivative(s + h / 2 * k2, force)
    k4 = barto_derivative(s + h * k3, force)
    return s + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def test_dynamics_agree_with_the_textbook_equations_over_one_second_of_varying_force():
    env = CartPoleEnv()
    start = np.array([0.03, -0.04, 0.05, -0.02])
    obs, _ = env.reset(options={"state": start})
    np.testing.assert_array_equal(obs, start)
    reference = start.copy()
    errors = np.zeros(2)
    for k in range(50):                               # 50 x 0.02 s = 1 s
        a = 0.9 * np.sin(0.7 * k)                      # force sweeps both ways, up to 9 N
        obs, *_ = env.step(np.array([a], dtype=np.float32))
        a32 = float(np.float32(a))
        for _ in range(20):                            # RK4 at 1 ms
            reference = rk4(reference, 10.0 * a32, 0.001)
        errors = np.maximum(errors, np.abs([obs[0] - reference[0], obs[2] - reference[2]]))
    # The pole has swung well away from upright, so this is a real test of the nonlinear terms.
    assert abs(reference[2]) > 0.5
    assert errors[0] < 0.01 and errors[1] < 0.01, errors
    assert errors.max() < 1e-4                         # in fact ~2e-6 (RK4 at the control step)


def test_control_period_and_force_mapping():
    env = CartPoleEnv()
    assert env.dt == pytest.approx(0.02)
    env.reset(options={"state": [0, 0, 0, 0]})
    _, _, _, _, info = env.step(np.array([0.5], dtype=np.float32))
    assert info["force_n"] == pytest.approx(5.0)
    assert env.data.qfrc_actuator[0] == pytest.approx(5.0)   # on the slider, in N


def test_reset_starts_uniform_within_005_in_every_variable():
    env = CartPoleEnv()
    starts = np.array([env.reset(seed=s)[0] for s in range(200)])
    assert np.all(np.abs(starts) <= 0.05)
    assert np.all(starts.max(axis=0) > 0.04) and np.all(starts.min(axis=0) < -0.04)


def test_terminates_when_the_cart_leaves_the_track():
    env = CartPoleEnv()
    env.reset(options={"state": [2.39, 1.0, 0.0, 0.0]})
    _, reward, terminated, truncated, _ = env.step(np.zeros(1, dtype=np.float32))
    assert terminated and not truncated and reward == 1.0


@pytest.mark.parametrize("fail_deg, theta, expected", [(40.0, 0.695, True), (40.0, 0.6, False), (12.0, 0.205, True), (12.0, 0.15, False)])
def test_terminates_past_the_failure_angle(fail_deg, theta, expected):
    env = gym.make("handcoach/CartPole-v0", fail_angle_deg=fail_deg).unwrapped
    env.reset(options={"state": [0.0, 0.0, theta, 0.5]})
    _, _, terminated, _, _ = env.step(np.zeros(1, dtype=np.float32))
    assert terminated is expected


def test_default_failure_angle_is_40_degrees_and_cap_is_5000_steps():
    env = gym.make("handcoach/CartPole-v0")
    assert env.unwrapped.fail_angle_deg == 40.0
    assert env.spec.max_episode_steps == 5000
    _, info = env.reset(seed=0)
    assert info["fail_angle_deg"] == 40.0


@pytest.mark.parametrize("bad", [0, 180, -5, float("nan"), "40", True])
def test_bad_failure_angle_is_rejected_with_its_value(bad):
    with pytest.raises(ValueError, match="fail_angle_deg"):
        CartPoleEnv(fail_angle_deg=bad)


def test_bad_start_state_is_rejected():
    env = CartPoleEnv()
    with pytest.raises(ValueError, match=r"options\['state'\]"):
        env.reset(options={"state": [0.0, np.nan, 0.0, 0.0]})


def test_render_shows_the_blue_cart_and_orange_pole():
    env = CartPoleEnv(render_mode="rgb_array", width=240, height=160)
    env.reset(seed=0)
    frame = env.render()
    env.close()
    assert frame.shape == (160, 240, 3) and frame.dtype == np.uint8
    r, g, b = (frame[..., i].astype(int) for i in range(3))
    assert np.count_nonzero((b > 150) & (r < 80)) > 30            # cart
    assert np.count_nonzero((r > 180) & (g > 90) & (g < 180) & (b < 80)) > 20   # pole


def test_gym_make_with_module_prefix_registers_and_makes():
    env = gym.make("handcoach.sims:handcoach/CartPole-v0")
    assert isinstance(env.unwrapped, sims.CartPoleEnv)
