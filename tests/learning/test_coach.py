import json
import math
from types import SimpleNamespace

import numpy as np
import pytest
from gymnasium import spaces

from handcoach.learning import (
    COACH, Feedback, LearnerFileError, RBFFeatures, UniformDelay, load_learner, make_learner,
)

DT = 0.1


def one_hot_coach(**kw):
    """Two one-hot features (obs 0 -> [1, 0], obs 1 -> [0, 1]); a correction at t + dt credits
    exactly the step taken at t (delay uniform on [0, dt])."""
    rbf = RBFFeatures([[0.0, 1.0]], sigmas=0.01)
    kw.setdefault("delay", UniformDelay(0.0, DT))
    return COACH(rbf, dt=DT, **kw)


def step(learner, obs, t, h=None, dim=None):
    fb = [] if h is None else [Feedback(t + DT, "correction", h, "test", dim=dim)]
    learner.update(np.array([obs]), learner.act(np.array([obs])), 0.0, fb, None, False, t)


def test_algorithm_1_lines_16_to_22_by_hand():
    c = one_hot_coach()
    step(c, 0.0, 0.0, +1)
    # line 16: H = 0; 17-18: v = 0.4 (1 - 0) = 0.4; 19: alpha = |0.4| + 0.05 = 0.45 (updated v);
    # 20-22: w = 0.45 * 1 * 1.
    np.testing.assert_allclose(c.v_, [[0.4, 0.0]])
    np.testing.assert_allclose(c.w_, [[0.45, 0.0]])
    step(c, 0.0, 0.1, +1)
    # H = 0.4; v = 0.4 + 0.4 (1 - 0.4) = 0.64; alpha = 0.69; w = 0.45 + 0.69 = 1.14.
    np.testing.assert_allclose(c.v_, [[0.64, 0.0]])
    np.testing.assert_allclose(c.w_, [[1.14, 0.0]])
    step(c, 0.0, 0.2, -1)
    # H = 0.64; v = 0.64 + 0.4 (-1 - 0.64) = -0.016; alpha = 0.016 + 0.05 = 0.066; w = 1.074.
    np.testing.assert_allclose(c.v_, [[-0.016, 0.0]], atol=1e-12)
    np.testing.assert_allclose(c.w_, [[1.074, 0.0]], atol=1e-12)
    # line 7-8 / eq. (1): the policy is w . f, clipped to the action range.
    np.testing.assert_allclose(c.act(np.array([0.0])), [1.0])
    np.testing.assert_allclose(c.act(np.array([1.0])), [0.0])
    assert c.n_updates_ == 3


def test_credited_features_enter_every_line():
    c = one_hot_coach(delay=UniformDelay(0.0, 2 * DT))
    step(c, 0.0, 0.0)
    c.update(np.array([1.0]), np.array([0.0]), 0.0,
             [Feedback(0.2, "correction", +1, "test")], None, False, 0.1)
    # lines 11-14: f_cred = 0.5 [1, 0] + 0.5 [0, 1]. H = 0; v = 0.4 f_cred = [0.2, 0.2];
    # alpha = |v . f_cred| + 0.05 = 0.25; w = 0.25 f_cred = [0.125, 0.125].
    np.testing.assert_allclose(c.v_, [[0.2, 0.2]])
    np.testing.assert_allclose(c.w_, [[0.125, 0.125]])


def test_error_magnitude_e_scales_the_policy_step():
    c = one_hot_coach(e=0.5)
    step(c, 0.0, 0.0, -1)
    np.testing.assert_allclose(c.w_, [[-0.45 * 0.5, 0.0]])


def test_alpha_is_capped_by_alpha_max_and_uncapped_with_inf():
    capped = one_hot_coach(bias=2.0)
    step(capped, 0.0, 0.0, +1)
    np.testing.assert_allclose(capped.w_, [[1.0, 0.0]])
    uncapped = one_hot_coach(bias=2.0, alpha_max=math.inf)
    step(uncapped, 0.0, 0.0, +1)
    np.testing.assert_allclose(uncapped.w_, [[2.4, 0.0]])


def test_no_feedback_and_other_kinds_change_nothing():
    c = one_hot_coach()
    step(c, 0.0, 0.0)
    c.update(np.array([0.0]), np.array([0.0]), 1.0, [Feedback(0.1, "evaluation", 1, "t")], None, False, 0.1)
    assert not c.w_.any() and not c.v_.any()


def test_feedback_before_the_history_credits_nothing():
    c = one_hot_coach()
    step(c, 0.0, 5.0)
    c.correct(+1, t_f=1.0)
    # f_cred = 0: H = 0, v unchanged, alpha = bias, w += 0.
    assert not c.w_.any() and not c.v_.any()


def test_multi_dimensional_h_and_e_per_dimension():
    rbf = RBFFeatures([[0.0, 1.0]], sigmas=0.01)
    c = COACH(rbf, dt=DT, action_low=[-1, -1], action_high=[1, 1], e=[1.0, 0.5],
              delay=UniformDelay(0.0, DT))
    c.update(np.array([0.0]), c.act(np.array([0.0])), 0.0,
             [Feedback(0.1, "correction", -1, "t", dim=1)], None, False, 0.0)
    np.testing.assert_allclose(c.v_, [[0.0, 0.0], [-0.4, 0.0]])
    np.testing.assert_allclose(c.w_, [[0.0, 0.0], [-0.225, 0.0]])
    with pytest.raises(ValueError, match="dimension 2"):
        c.correct(1, 0.1, dim=2)


def test_multi_dimensional_coach_learns_a_2d_linear_policy_from_a_corrector():
    rng = np.random.default_rng(0)
    rbf = RBFFeatures([np.linspace(0, 1, 5), np.linspace(0, 1, 5)], sigmas=0.25)
    A = np.array([[0.8, -0.4], [0.3, 0.6]])
    b = np.array([-0.2, -0.4])
    target = lambda s: A @ s + b
    c = COACH(rbf, dt=DT, action_low=[-1, -1], action_high=[1, 1], e=0.3,
              delay=UniformDelay(0.0, DT))
    test_states = rng.random((200, 2))

    def error():
        return np.mean([np.abs(c.act(s) - target(s)) for s in test_states])

    before = error()
    for k in range(4000):
        s = rng.random(2)
        a = c.act(s)
        diff = target(s) - a
        fb = [Feedback(k * DT + DT, "correction", int(np.sign(d)), "sim", dim=i)
              for i, d in enumerate(diff) if abs(d) > 0.05]
        c.update(s, a, 0.0, fb, None, False, k * DT)
    after = error()
    assert before > 0.15
    assert after < 0.04  # measured 0.020 (dead band 0.05)


def test_nan_observation_and_action_raise():
    c = one_hot_coach()
    with pytest.raises(ValueError, match="NaN"):
        c.act(np.array([np.nan]))
    with pytest.raises(ValueError, match="finite"):
        c.update(np.array([0.0]), np.array([np.nan]), 0.0, [], None, False, 0.0)
    with pytest.raises(ValueError, match="1 value"):
        c.act(np.array([0.0, 1.0]))


@pytest.mark.parametrize("kw", [dict(beta=0), dict(e=-1), dict(bias=-0.1), dict(alpha_max=0),
                                dict(action_low=1, action_high=-1), dict(delay="x")])
def test_bad_parameters_raise(kw):
    with pytest.raises(ValueError):
        one_hot_coach(**kw)


def fake_env(obs_dim=4, dt=0.02):
    return SimpleNamespace(
        spec=None, unwrapped=SimpleNamespace(dt=dt),
        observation_space=spaces.Box(-np.inf, np.inf, (obs_dim,), np.float64),
        action_space=spaces.Box(-1, 1, (1,), np.float32),
    )


def test_make_learner_gives_the_papers_features_and_literature_defaults():
    c = make_learner("coach", fake_env())
    assert isinstance(c, COACH) and c.features.n_features == 256 and c.dt == 0.02
    assert (float(c.e[0]), c.beta, c.bias, c.alpha_max) == (1.0, 0.4, 0.05, 1.0)
    assert c.delay == UniformDelay(0.2, 0.8)
    assert make_learner("coach", fake_env(1, 0.2)).features.n_features == 30
    with pytest.raises(ValueError, match="coach, tamer, actamer, sarsa"):
        make_learner("coah", fake_env())


def test_save_load_round_trip(tmp_path):
    c = make_learner("coach", fake_env(), beta=0.3)
    rng = np.random.default_rng(1)
    c.w_[:] = rng.normal(size=c.w_.shape)
    c.v_[:] = rng.normal(size=c.v_.shape)
    c.save(tmp_path / "p")
    assert (tmp_path / "p.npz").exists() and (tmp_path / "p.json").exists()
    d = COACH.load(tmp_path / "p.json")
    np.testing.assert_array_equal(d.w_, c.w_)
    np.testing.assert_array_equal(d.v_, c.v_)
    assert d.get_params()["beta"] == 0.3 and d.features == c.features
    obs = np.array([0.1, 0.0, 0.02, 0.1])
    np.testing.assert_array_equal(load_learner(tmp_path / "p").act(obs), c.act(obs))


def test_load_rejects_corrupt_nan_and_foreign_files_naming_them(tmp_path):
    c = one_hot_coach()
    c.save(tmp_path / "p")
    (tmp_path / "p.npz").write_bytes(b"not a zip")
    with pytest.raises(LearnerFileError, match="p.npz"):
        COACH.load(tmp_path / "p")
    c.w_[0, 0] = np.nan
    c.save(tmp_path / "q")
    with pytest.raises(LearnerFileError, match=r"q.npz.*NaN"):
        COACH.load(tmp_path / "q")
    (tmp_path / "r.json").write_text("{broken")
    (tmp_path / "r.npz").write_bytes(b"")
    with pytest.raises(LearnerFileError, match="r.json"):
        load_learner(tmp_path / "r")
    (tmp_path / "s.json").write_text(json.dumps({"hello": 1}))
    (tmp_path / "s.npz").write_bytes(b"")
    with pytest.raises(LearnerFileError, match="s.json.*not a handcoach learner"):
        load_learner(tmp_path / "s")
    with pytest.raises(LearnerFileError, match="nothere"):
        load_learner(tmp_path / "nothere")


def test_a_returned_action_spoiled_by_the_caller_still_raises():
    c = one_hot_coach()
    a = c.act(np.array([0.0]))
    a[0] = np.nan
    with pytest.raises(ValueError, match="finite"):
        c.update(np.array([0.0]), a, 0.0, [], None, False, 0.0)


def test_a_correction_of_one_dimension_leaves_the_others_after_an_all_dimension_one():
    rbf = RBFFeatures([[0.0, 1.0]], sigmas=0.01)
    c = COACH(rbf, dt=DT, action_low=[-1, -1], action_high=[1, 1], delay=UniformDelay(0.0, DT))
    c.update(np.array([0.0]), c.act(np.array([0.0])), 0.0,
             [Feedback(0.1, "correction", 1, "t")], None, False, 0.0)
    np.testing.assert_allclose(c.w_, [[0.45, 0.0], [0.45, 0.0]])
    c.correct(-1, 0.1, dim=0)
    # dim 0: H = 0.4, v = 0.4 - 0.56 = -0.16, alpha = 0.21, w = 0.45 - 0.21 = 0.24.
    np.testing.assert_allclose(c.v_, [[-0.16, 0.0], [0.4, 0.0]])
    np.testing.assert_allclose(c.w_, [[0.24, 0.0], [0.45, 0.0]])
