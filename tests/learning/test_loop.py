"""The step loop steps the env under Gymnasium's bookkeeping wrappers and keeps their time limit;
any other wrapper is stepped through."""
from __future__ import annotations

import gymnasium as gym
import numpy as np

import handcoach.sims  # noqa: F401  (registers the ids)
from handcoach.learning import make_learner
from handcoach.learning.feedback import FeedbackBus
from handcoach.learning.loop import NoSource, _direct_step, run_episode


class CountingWrapper(gym.Wrapper):
    """Transparent, but not bookkeeping: the loop must call its step."""

    def __init__(self, env):
        super().__init__(env)
        self.calls = 0

    def step(self, action):
        self.calls += 1
        return self.env.step(action)


class ConstantLearner:
    listens_to = None

    def act(self, obs):
        return np.array([0.0])

    def update(self, *args):
        pass

    def end_episode(self):
        pass


def _episode(env, learner, seed=3, max_steps=None):
    return run_episode(env, learner, FeedbackBus(), NoSource(), episode=1, env_seed=seed, t0=0.0,
                       dt=0.02, max_steps=max_steps)


def test_time_limit_of_the_bookkeeping_wrappers_truncates_and_is_counted():
    env = gym.make("handcoach/CartPole-v0", max_episode_steps=7)
    assert _direct_step(env) is not None  # TimeLimit, OrderEnforcing, PassiveEnvChecker only
    learner = make_learner("coach", env)
    stats = _episode(env, learner)
    assert (stats.steps, stats.terminated) == (7, False)
    assert env._elapsed_steps == 7  # as if every step had gone through the TimeLimit


def test_other_wrappers_are_stepped_through_every_step():
    env = CountingWrapper(gym.make("handcoach/CartPole-v0", disable_env_checker=True))
    assert _direct_step(env) is None
    stats = _episode(env, ConstantLearner(), max_steps=20)
    assert env.calls == stats.steps > 0


def test_direct_and_wrapped_stepping_give_the_same_sarsa_episodes():
    def run(wrap):
        env = gym.make("handcoach/CartPole-v0", disable_env_checker=True, max_episode_steps=60)
        env = wrap(env)
        learner = make_learner("sarsa", env, seed=5)
        rows = [_episode(env, learner, seed=s).row() for s in range(6)]
        return rows, learner.w_.copy()

    direct_rows, direct_w = run(lambda e: e)
    wrapped_rows, wrapped_w = run(CountingWrapper)
    assert direct_rows == wrapped_rows
    assert np.array_equal(direct_w, wrapped_w)
