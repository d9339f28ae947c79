"""Contracts both envs keep: Gymnasium's checker, seeding, bad and out-of-range actions."""
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import handcoach.sims as sims

ENV_IDS = [sims.CARTPOLE_ID, sims.DRIBBLE_ID]


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_check_env_passes_without_warnings(env_id):
    env = gym.make(env_id, render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_spaces_match_the_agreed_interface(env_id):
    env = gym.make(env_id)
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
    assert env.observation_space.dtype == np.float64
    assert env.unwrapped.dt == pytest.approx(0.02 if "CartPole" in env_id else 0.2)


def rollout(env_id, seed, n=300):
    env = gym.make(env_id)
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    trace = [obs]
    for _ in range(n):
        obs, reward, terminated, truncated, _ = env.step(rng.uniform(-1, 1, 1).astype(np.float32))
        trace.append(np.append(obs, reward))
        if terminated or truncated:
            obs, _ = env.reset()
            trace.append(obs)
    return np.concatenate(trace)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_same_seed_gives_the_same_episode_bit_for_bit(env_id):
    a, b = rollout(env_id, 7), rollout(env_id, 7)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, rollout(env_id, 8))


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize(
    "bad, shown",
    [
        (np.array([np.nan], dtype=np.float32), "nan"),
        (np.array([np.inf]), "inf"),
        (np.array([0.1, 0.2]), "(2,)"),
        (np.float32(0.5), "()"),
        (np.zeros((1, 1)), "(1, 1)"),
        ("fast", "fast"),
    ],
)
def test_bad_actions_raise_value_error_naming_env_and_value(env_id, bad, shown):
    env = gym.make(env_id, disable_env_checker=True)
    env.reset(seed=0)
    name = type(env.unwrapped).__name__
    with pytest.raises(ValueError) as excinfo:
        env.step(bad)
    assert name in str(excinfo.value) and shown in str(excinfo.value)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_out_of_range_actions_are_clipped_and_counted(env_id):
    env_a, env_b = gym.make(env_id), gym.make(env_id)
    env_a.reset(seed=2)
    env_b.reset(seed=2)
    for k, big in enumerate([3.0, -7.5, 1.0]):
        obs_a, _, _, _, info_a = env_a.step(np.array([big], dtype=np.float32))
        obs_b, _, _, _, info_b = env_b.step(np.array([np.clip(big, -1, 1)], dtype=np.float32))
        np.testing.assert_array_equal(obs_a, obs_b)
    assert info_a["clipped"] is False and info_a["clipped_steps"] == 2
    assert info_b["clipped_steps"] == 0
