"""Discrete-action wrappers for TAMER and SARSA."""
import gymnasium as gym
import numpy as np
import pytest

import handcoach.sims as sims
from handcoach.sims import DiscreteActions, make_discrete


def test_cartpole_default_is_five_force_levels():
    env = make_discrete(gym.make(sims.CARTPOLE_ID))
    assert env.action_space == gym.spaces.Discrete(5)
    np.testing.assert_array_equal(env.actions[:, 0], [-1, -0.5, 0, 0.5, 1])
    env.reset(seed=0)
    _, _, _, _, info = env.step(3)
    assert info["force_n"] == pytest.approx(5.0)


def test_dribble_default_is_ten_speeds_from_20_to_100_mm_s():
    env = make_discrete(sims.DRIBBLE_ID)
    assert env.action_space == gym.spaces.Discrete(10)
    speeds = 50 * (env.actions[:, 0] + 1)
    np.testing.assert_allclose(speeds, np.linspace(20, 100, 10), rtol=1e-6)
    env.reset(seed=0)
    _, _, _, _, info = env.step(9)
    assert info["command_mm_s"] == pytest.approx(100.0)


def test_custom_levels_map_index_to_action():
    env = DiscreteActions(gym.make(sims.CARTPOLE_ID), [[-1.0], [1.0]])
    assert env.action_space.n == 2 and env.actions.shape == (2, 1)
    np.testing.assert_array_equal(env.action(1), [1.0])


@pytest.mark.parametrize("bad", [[2.0], [[np.nan]], [], [[0.1, 0.2]]])
def test_bad_level_sets_are_rejected(bad):
    with pytest.raises(ValueError, match="actions"):
        DiscreteActions(gym.make(sims.CARTPOLE_ID), bad)


@pytest.mark.parametrize("bad", [5, -1, 1.5, "2"])
def test_bad_indices_raise_value_error(bad):
    env = make_discrete(gym.make(sims.CARTPOLE_ID, disable_env_checker=True))
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"int in \[0, 4\]"):
        env.step(bad)


def test_make_discrete_rejects_other_envs():
    with pytest.raises(TypeError, match="DiscreteActions"):
        make_discrete(gym.make("CartPole-v1"))
