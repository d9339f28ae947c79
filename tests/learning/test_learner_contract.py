"""Contract tests over all four learners (the protocol sessions rely on)."""
from types import SimpleNamespace

import numpy as np
import pytest
from gymnasium import spaces

from handcoach.learning import LEARNERS, Feedback, Learner, LearnerFileError, load_learner, make_learner


def cartpole_like():
    return SimpleNamespace(
        spec=None, unwrapped=SimpleNamespace(dt=0.02),
        observation_space=spaces.Box(-np.inf, np.inf, (4,), np.float64),
        action_space=spaces.Box(-1, 1, (1,), np.float32),
        actions=np.array([[-1.0], [-0.5], [0.0], [0.5], [1.0]]),
    )


def rollout(learner, n=60, seed=0):
    rng = np.random.default_rng(seed)
    obs = np.zeros(4)
    actions = []
    for k in range(n):
        a = learner.act(obs)
        actions.append(a.copy())
        nxt = obs + rng.normal(size=4) * 0.01
        fb = [Feedback(k * 0.02, learner.listens_to, 1 if k % 4 else -1, "t")] if learner.listens_to else []
        learner.update(obs, a, 1.0, fb, nxt, False, k * 0.02)
        obs = nxt
    learner.end_episode()
    return np.array(actions)


@pytest.mark.parametrize("name", list(LEARNERS))
def test_learner_acts_in_range_learns_and_is_deterministic(name):
    env = cartpole_like()
    a, b = make_learner(name, env), make_learner(name, env)
    assert isinstance(a, Learner)
    assert a.listens_to in ("correction", "evaluation", None)
    ra, rb = rollout(a), rollout(b)
    assert ra.shape == (60, 1) and np.all(np.abs(ra) <= 1.0)
    np.testing.assert_array_equal(ra, rb)


@pytest.mark.parametrize("name", list(LEARNERS))
def test_saved_learner_continues_exactly_like_the_original(tmp_path, name):
    a = make_learner(name, cartpole_like())
    rollout(a, seed=1)
    a.save(tmp_path / name)
    b = load_learner(tmp_path / f"{name}.json")
    assert type(b) is type(a)
    np.testing.assert_array_equal(rollout(a, seed=2), rollout(b, seed=2))


@pytest.mark.parametrize("name", list(LEARNERS))
def test_nan_observation_raises_value_error(name):
    learner = make_learner(name, cartpole_like())
    with pytest.raises(ValueError, match="NaN"):
        learner.act(np.array([0.0, np.nan, 0.0, 0.0]))


@pytest.mark.parametrize("name", list(LEARNERS))
def test_nan_weights_on_disk_are_refused(tmp_path, name):
    learner = make_learner(name, cartpole_like())
    learner.save(tmp_path / "x")
    with np.load(tmp_path / "x.npz") as data:
        arrays = {k: data[k].copy() for k in data.files}
    arrays["w"].flat[0] = np.nan
    np.savez(tmp_path / "x.npz", **arrays)
    with pytest.raises(LearnerFileError, match="x.npz"):
        load_learner(tmp_path / "x")
