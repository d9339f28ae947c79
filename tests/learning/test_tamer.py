from types import SimpleNamespace

import numpy as np
import pytest
from gymnasium import spaces

from handcoach.learning import TAMER, Feedback, LearnerFileError, RBFFeatures, UniformDelay, make_learner

DT = 0.1


def one_hot_tamer(**kw):
    rbf = RBFFeatures([[0.0, 1.0]], sigmas=0.01)
    kw.setdefault("delay", UniformDelay(0.0, DT))
    kw.setdefault("alpha", 0.2)
    return TAMER(rbf, dt=DT, actions=[-1.0, 1.0], **kw)


def step(learner, obs, action, t, h=None):
    fb = [] if h is None else [Feedback(t + DT, "evaluation", h, "test")]
    learner.update(np.array([obs]), np.array([action]), 0.0, fb, None, False, t)


def test_update_by_hand_and_greedy_action():
    tm = one_hot_tamer()
    step(tm, 0.0, 1.0, 0.0, +1)
    # psi_cred: block of level 1 = f(0) = [1, 0]; H = 0; w_1 += 0.2 (1 - 0) [1, 0].
    np.testing.assert_allclose(tm.w_, [[0.0, 0.0], [0.2, 0.0]])
    np.testing.assert_allclose(tm.act(np.array([0.0])), [1.0])
    step(tm, 1.0, 1.0, 0.1, -1)
    np.testing.assert_allclose(tm.w_, [[0.0, 0.0], [0.2, -0.2]])
    np.testing.assert_allclose(tm.act(np.array([1.0])), [-1.0])


def test_one_prediction_error_for_the_whole_credited_state_action_vector():
    tm = one_hot_tamer(delay=UniformDelay(0.0, 2 * DT))
    step(tm, 0.0, 1.0, 0.0)
    step(tm, 1.0, -1.0, 0.1)
    tm.evaluate(+1, 0.2)
    # psi_cred: level 1 block 0.5 [1, 0], level 0 block 0.5 [0, 1]; H = 0 -> w += 0.2 psi.
    np.testing.assert_allclose(tm.w_, [[0.0, 0.1], [0.1, 0.0]])
    tm.evaluate(+1, 0.2)
    # H = 0.1 * 0.5 + 0.1 * 0.5 = 0.1; w += 0.2 * 0.9 * psi.
    np.testing.assert_allclose(tm.w_, [[0.0, 0.19], [0.19, 0.0]])


def test_ignores_corrections_and_ties_are_broken_by_the_seed():
    tm = one_hot_tamer()
    step(tm, 0.0, 1.0, 0.0)
    tm.update(np.array([0.0]), np.array([1.0]), 0.0, [Feedback(0.2, "correction", 1, "t")], None, False, 0.1)
    assert not tm.w_.any()
    runs = [TAMER(RBFFeatures([[0.0]], 1.0), DT, [-1, 0, 1], seed=3) for _ in range(2)]
    seqs = [[r.act(np.array([0.0]))[0] for _ in range(20)] for r in runs]
    assert seqs[0] == seqs[1] and len(set(seqs[0])) > 1


def test_learns_to_prefer_the_rewarded_level_per_state():
    rng = np.random.default_rng(0)
    rbf = RBFFeatures([np.linspace(0, 1, 5)], sigmas=0.25)
    tm = TAMER(rbf, DT, actions=[-1.0, 0.0, 1.0], alpha=0.2, delay=UniformDelay(0.0, DT), seed=0)
    best = lambda s: 0 if s < 0.4 else 2  # the teacher likes -1 on the left, +1 on the right
    for k in range(600):
        s = rng.random(1)
        a = tm.act(s) if rng.random() > 0.3 else tm.actions[rng.integers(3)]
        h = 1 if int(np.argmin(np.abs(tm.actions[:, 0] - a[0]))) == best(s[0]) else -1
        tm.update(s, a, 0.0, [Feedback(k * DT + DT, "evaluation", h, "sim")], None, False, k * DT)
    for s in (0.05, 0.2, 0.7, 0.95):
        assert tm.act(np.array([s]))[0] == tm.actions[best(s), 0]


def test_nan_inputs_raise():
    tm = one_hot_tamer()
    with pytest.raises(ValueError, match="NaN"):
        tm.act(np.array([np.nan]))
    with pytest.raises(ValueError, match="finite"):
        tm.update(np.array([0.0]), np.array([np.nan]), 0.0, [], None, False, 0.0)


def test_bad_actions_raise():
    with pytest.raises(ValueError, match="actions"):
        TAMER(RBFFeatures([[0.0]], 1.0), DT, actions=[1.0])
    with pytest.raises(ValueError, match="actions"):
        TAMER(RBFFeatures([[0.0]], 1.0), DT, actions=[0.0, np.nan])


def test_make_learner_uses_the_envs_discrete_levels_or_explicit_actions():
    env = SimpleNamespace(spec=None, unwrapped=SimpleNamespace(dt=0.2), actions=np.array([[-1.0], [0.0], [1.0]]),
                          observation_space=spaces.Box(0, 3, (1,), np.float64))
    tm = make_learner("tamer", env)
    assert tm.actions.shape == (3, 1) and tm.features.n_features == 30 and tm.alpha == 1.0
    tm2 = make_learner("tamer", env, actions=[-1.0, 1.0])
    assert tm2.actions.shape == (2, 1)


def test_save_load_keeps_weights_and_random_state(tmp_path):
    tm = TAMER(RBFFeatures([[0.0]], 1.0), DT, [-1, 0, 1], seed=5)
    tm.act(np.array([0.0]))
    tm.save(tmp_path / "t")
    back = TAMER.load(tmp_path / "t")
    a = [tm.act(np.array([0.0]))[0] for _ in range(10)]
    b = [back.act(np.array([0.0]))[0] for _ in range(10)]
    assert a == b
    from handcoach.learning import COACH
    with pytest.raises(LearnerFileError, match="not a COACH"):
        COACH.load(tmp_path / "t")


def test_scalar_greedy_picks_and_draws_as_numpy_greedy():
    from handcoach.learning.base import greedy, greedy_scalar

    values = np.random.default_rng(0).integers(0, 3, size=(300, 5)).astype(float)  # many ties
    a, b = np.random.default_rng(9), np.random.default_rng(9)
    assert [greedy_scalar(v, a) for v in values] == [greedy(v, b) for v in values]
    assert a.random() == b.random()  # the same draws consumed
