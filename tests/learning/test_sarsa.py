from types import SimpleNamespace

import numpy as np
import pytest
from gymnasium import spaces

from handcoach.learning import RBFFeatures, SARSALambda, make_learner
from handcoach.learning.features import cartpole_features, dribble_features
from handcoach.learning.sarsa import sarsa_cartpole_features


def one_hot_sarsa(**kw):
    rbf = RBFFeatures([[0.0, 1.0]], sigmas=0.01)
    kw.setdefault("epsilon", 0.0)
    return SARSALambda(rbf, dt=0.1, actions=[-1.0, 1.0], **kw)


def test_update_by_hand_with_replacing_traces():
    sa = one_hot_sarsa(alpha=0.5, gamma=0.9, lam=0.5)
    s0, s1 = np.array([0.0]), np.array([1.0])
    sa.w_[:] = [[0.0, 0.0], [0.0, 2.0]]  # Q(s1, +1) = 2 -> a' = +1 greedily
    sa.update(s0, np.array([1.0]), 1.0, [], s1, False, 0.0)
    # delta = 1 + 0.9 * 2 - 0 = 2.8; e = [[0, 0], [1, 0]]; w += 0.5 * 2.8 * e.
    np.testing.assert_allclose(sa.w_, [[0.0, 0.0], [1.4, 2.0]])
    np.testing.assert_allclose(sa.act(s1), [1.0])  # the a' chosen in the update
    sa.update(s1, np.array([1.0]), 0.0, [], None, True, 0.1)
    # e = 0.45 [[0,0],[1,0]] then max with f(s1) in row 1 -> [[0,0],[0.45,1]];
    # delta = 0 - 2 = -2; w += 0.5 * -2 * e.
    np.testing.assert_allclose(sa.traces_, [[0.0, 0.0], [0.45, 1.0]])
    np.testing.assert_allclose(sa.w_, [[0.0, 0.0], [1.4 - 0.45, 1.0]])
    sa.end_episode()
    assert not sa.traces_.any() and sa.episodes_ == 1


def test_replacing_not_accumulating():
    sa = one_hot_sarsa(alpha=1e-9, gamma=1.0, lam=1.0)
    s0 = np.array([0.0])
    for _ in range(3):
        sa.update(s0, np.array([-1.0]), 0.0, [], s0, False, 0.0)
    np.testing.assert_allclose(sa.traces_, [[1.0, 0.0], [0.0, 0.0]])


def test_epsilon_decays_per_episode_and_is_seeded():
    sa = one_hot_sarsa(epsilon=0.2, epsilon_decay=0.5, seed=3)
    sa.end_episode()
    sa.end_episode()
    assert sa.epsilon_now == pytest.approx(0.05)
    a = [one_hot_sarsa(epsilon=1.0, seed=4).act(np.array([0.0]))[0] for _ in range(2)]
    assert a[0] == a[1]


def test_learns_a_two_state_chain():
    # s0 --(+1)--> s1 --(+1)--> end with reward 1; (-1) ends at once with reward 0.
    sa = one_hot_sarsa(alpha=0.3, gamma=1.0, lam=0.9, epsilon=0.3, epsilon_decay=0.97, seed=0)
    s0, s1 = np.array([0.0]), np.array([1.0])
    for ep in range(100):
        a = sa.act(s0)
        if a[0] < 0:
            sa.update(s0, a, 0.0, [], None, True, 0.0)
        else:
            sa.update(s0, a, 0.0, [], s1, False, 0.0)
            a1 = sa.act(s1)
            sa.update(s1, a1, 1.0 if a1[0] > 0 else 0.0, [], None, True, 0.1)
        sa.end_episode()
    assert sa.values(s0).argmax() == 1 and sa.values(s1).argmax() == 1
    assert sa.values(s1)[1] == pytest.approx(1.0, abs=0.05)


def test_nan_reward_and_action_raise():
    sa = one_hot_sarsa()
    with pytest.raises(ValueError, match="reward"):
        sa.update(np.array([0.0]), np.array([1.0]), float("nan"), [], None, True, 0.0)
    with pytest.raises(ValueError, match="NaN"):
        sa.act(np.array([np.nan]))


def test_make_learner_defaults_follow_the_env():
    levels = np.array([[-1.0], [1.0]])
    drib = SimpleNamespace(spec=None, unwrapped=SimpleNamespace(dt=0.2), actions=levels,
                           observation_space=spaces.Box(0, 3, (1,), np.float64))
    cart = SimpleNamespace(spec=None, unwrapped=SimpleNamespace(dt=0.02), actions=levels,
                           observation_space=spaces.Box(-np.inf, np.inf, (4,), np.float64))
    d, c = make_learner("sarsa", drib), make_learner("sarsa", cart)
    assert (d.alpha, d.gamma, d.lam, d.epsilon, d.q_init) == (0.1, 1.0, 0.9, 0.2, 0.0)
    assert (c.alpha, c.gamma, c.lam, c.epsilon) == (0.03, 0.995, 0.9, 0.1)
    assert make_learner("sarsa", drib, gamma=0.5).gamma == 0.5
    assert d.features == dribble_features()


def test_cartpole_starts_optimistic_on_its_own_features():
    # +1 per step: true values lie in [1, 1 / (1 - gamma)]; starting at 0 made the greedy policy
    # repeat whatever it tried first (AP ~56 flat over 500 episodes).
    cart = SimpleNamespace(spec=None, unwrapped=SimpleNamespace(dt=0.02), actions=np.array([[-1.0], [1.0]]),
                           observation_space=spaces.Box(-np.inf, np.inf, (4,), np.float64))
    c = make_learner("sarsa", cart)
    assert c.q_init == pytest.approx(200.0)
    np.testing.assert_allclose(c.values([0.3, -2.0, 0.5, 7.0]), [200.0, 200.0])
    assert c.features == sarsa_cartpole_features() and c.features.n_features == 625
    assert make_learner("sarsa", cart, gamma=0.99).q_init == pytest.approx(100.0)
    assert make_learner("sarsa", cart, q_init=0.0).q_init == 0.0
    assert make_learner("sarsa", cart, features=cartpole_features()).features == cartpole_features()


def test_sarsa_cartpole_features_span_what_an_explorer_visits():
    f = sarsa_cartpole_features()
    assert [(c[0], c[-1], c.size) for c in f.centres_per_dim] == [
        (-2.4, 2.4, 5), (-1.0, 1.0, 5), (-0.2, 0.2, 5), (-1.0, 1.0, 5)]
    np.testing.assert_allclose([s[0] for s in f.sigmas], [0.6, 0.25, 0.05, 0.25])


def test_bad_q_init_raises():
    with pytest.raises(ValueError, match="q_init"):
        one_hot_sarsa(q_init=float("nan"))


def test_save_load_round_trip(tmp_path):
    sa = one_hot_sarsa(epsilon=0.5, seed=2)
    sa.w_[:] = [[0.1, 0.2], [0.3, 0.4]]
    sa.end_episode()
    sa.save(tmp_path / "s")
    back = SARSALambda.load(tmp_path / "s")
    np.testing.assert_array_equal(back.w_, sa.w_)
    assert back.episodes_ == 1
    assert [sa.act(np.array([0.0]))[0] for _ in range(8)] == [back.act(np.array([0.0]))[0] for _ in range(8)]


def _cartpole_runs(learner, episodes=40, cap=300):
    import gymnasium as gym

    import handcoach.sims  # noqa: F401  (registers the ids)
    from handcoach.learning.feedback import FeedbackBus
    from handcoach.learning.loop import NoSource, run_episode

    env = gym.make("handcoach/CartPole-v0", disable_env_checker=True)
    learner = learner(env)
    return [run_episode(env, learner, FeedbackBus(), NoSource(), episode=e, env_seed=e, t0=0.0,
                        dt=0.02, max_steps=cap).steps for e in range(episodes)]


def test_learns_cartpole_from_the_reward_where_the_old_defaults_did_not():
    # 40 episodes capped at 300 steps (~0.5 s). The old defaults (values starting at 0, COACH's
    # narrow features, gamma 0.99, alpha 0.1) stayed at random-policy lengths (median 48).
    new = _cartpole_runs(lambda env: make_learner("sarsa", env, seed=0))
    old = _cartpole_runs(lambda env: make_learner("sarsa", env, seed=0, alpha=0.1, gamma=0.99,
                                                  q_init=0.0, features=cartpole_features()))
    assert np.median(new[20:]) > 150
    assert np.median(old[20:]) < 60


def test_choice_breaks_ties_like_numpy_greedy_with_the_same_draws():
    # The scalar choice must pick what base.greedy picks and consume the same random numbers.
    from handcoach.learning.base import greedy

    levels = [[-1.0], [-0.5], [0.0], [0.5], [1.0]]
    learner = SARSALambda(RBFFeatures([[0.0, 1.0]], 1.0), 0.02, levels, epsilon=0.0, seed=3)
    f = np.array([0.5, 0.5])
    rng = np.random.default_rng(3)
    for w0 in ([1, 2, 2, 0, 2], [0, 0, 0, 0, 0], [5, 1, 1, 1, 1], [1, 1, 1, 1, 7]):
        learner.w_[:] = np.array(w0, dtype=float)[:, None]
        rng.random()  # the exploration draw (epsilon 0: never explores)
        expected = greedy(learner.w_ @ f, rng)
        i, q = learner._choose(f)
        assert (i, q) == (expected, float(w0[expected]))
    assert learner.rng_.random() == rng.random()
