"""Reference controllers: good enough to be a teacher's idea of the right action."""
import itertools
import os

import gymnasium as gym
import numpy as np
import pytest

import handcoach.sims as sims
from handcoach.sims import CartPoleLQR, DribbleController, reference_controller

FULL = bool(os.environ.get("HANDCOACH_FULL"))


def balance(controller, env, **reset_kwargs):
    obs, _ = env.reset(**reset_kwargs)
    steps, max_x = 0, 0.0
    while True:
        obs, _, terminated, truncated, _ = env.step(controller(obs))
        steps += 1
        max_x = max(max_x, abs(obs[0]))
        if terminated or truncated:
            return steps, truncated, max_x


def test_lqr_balances_5000_steps_from_every_corner_of_the_reset_range():
    env = gym.make(sims.CARTPOLE_ID)
    lqr = reference_controller(env)
    for corner in itertools.product([-0.05, 0.05], repeat=4):
        steps, truncated, max_x = balance(lqr, env, options={"state": corner})
        assert steps == 5000 and truncated, corner
        assert max_x < 0.5                                # and keeps the cart near the centre


@pytest.mark.parametrize("seed", range(20) if FULL else range(3))
def test_lqr_balances_5000_steps_from_random_starts(seed):
    env = gym.make(sims.CARTPOLE_ID)
    steps, truncated, max_x = balance(reference_controller(env), env, seed=seed)
    assert steps == 5000 and truncated and max_x < 2.4


def test_lqr_recovers_a_pole_released_at_25_degrees_and_recentres_the_cart():
    env = gym.make(sims.CARTPOLE_ID)
    lqr = CartPoleLQR()
    obs, _ = env.reset(options={"state": [1.0, 0.0, np.radians(25), 0.0]})
    for _ in range(1000):
        obs, _, terminated, _, _ = env.step(lqr(obs))
        assert not terminated
    assert np.all(np.abs(obs) < 0.05)


def test_lqr_pushes_towards_the_side_the_pole_leans_and_is_clipped():
    lqr = CartPoleLQR()
    assert lqr(np.array([0, 0, 0.05, 0]))[0] > 0
    assert lqr(np.array([0, 0, -0.05, 0]))[0] < 0
    out = lqr(np.array([0, 0, 1.0, 0]))
    assert out.shape == (1,) and out.dtype == np.float32 and out[0] == 1.0


def test_lqr_action_value_is_the_float32_action_of_the_matmul_gain():
    # The one-state path (Python floats) against the gain's matmul, rounded to the float32 the
    # controller returns: equal on random states, clipped ones included.
    lqr = CartPoleLQR()
    states = np.random.default_rng(0).normal(size=(2000, 4)) * [1.0, 1.0, 0.3, 1.0]
    for s in states:
        u = -(lqr.K_ @ s)[0]
        expected = np.float32(min(max(u, -1.0), 1.0))
        assert lqr.action_value(s) == expected
        assert lqr(s)[0] == expected and lqr(s).dtype == np.float32
    assert lqr.action_value([0.0, 0.0, 1.0, 0.0]) == 1.0  # a list is taken too


def test_lqr_action_value_names_a_state_of_the_wrong_shape():
    with pytest.raises(ValueError, match=r"shape \(4,\). Got shape \(3,\)"):
        CartPoleLQR().action_value(np.zeros(3))


@pytest.mark.parametrize("seed", range(10) if FULL else range(2))
def test_dribble_controller_walks_fast_and_keeps_the_ball_within_rho_max(seed):
    env = gym.make(sims.DRIBBLE_ID)
    ctrl = reference_controller(sims.DRIBBLE_ID)
    obs, _ = env.reset(seed=seed)
    reached, inside, speeds = False, [], []
    while True:
        obs, _, terminated, truncated, info = env.step(ctrl(obs))
        reached = reached or info["rho_mm"] <= 300
        if reached:
            inside.append(info["rho_mm"] <= 300)
            speeds.append(info["speed_mm_s"])
        if terminated or truncated:
            break
    assert terminated
    assert np.mean(inside) > 0.95                       # possession once the ball is reached
    assert np.mean(speeds) > 50                         # at well above the slowest safe speed
    assert info["mean_reward_per_step"] > 110           # the paper's COACH AP is 104.8


def test_dribble_controller_speed_ramp():
    ctrl = DribbleController()
    assert ctrl(np.array([0.1]))[0] == pytest.approx(45 / 50 - 1)
    assert ctrl(np.array([2.0]))[0] == pytest.approx(1.0)
    assert ctrl.speed(0.215) == pytest.approx(72.5)


def test_reference_controller_rejects_unknown_envs():
    with pytest.raises(ValueError, match="CartPole-v1"):
        reference_controller("CartPole-v1")
    with pytest.raises(TypeError):
        reference_controller(42)
