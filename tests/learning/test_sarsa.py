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
    # Seeds 0-4, 40 episodes capped at 300 steps each (~2 s): episodes 20-39 pooled. Measured
    # at this commit: median 176 steps with the defaults, 23 with the old ones (values starting
    # at 0, COACH's narrow features, gamma 0.99, alpha 0.1), which stay at random-policy lengths.
    # Pooled over seeds because one seed's median swings from ~110 to 300.
    new, old = [], []
    for seed in range(5):
        new += _cartpole_runs(lambda env: make_learner("sarsa", env, seed=seed))[20:]
        old += _cartpole_runs(lambda env: make_learner("sarsa", env, seed=seed, alpha=0.1, gamma=0.99,
                                                       q_init=0.0, features=cartpole_features()))[20:]
    assert np.median(new) > 120
    assert np.median(old) < 60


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


def test_compiled_features_equal_the_numpy_ones_to_rounding():
    from handcoach.learning import _compiled

    for feats in (sarsa_cartpole_features(), cartpole_features(), dribble_features()):
        sa = SARSALambda(feats, 0.02, [[-1.0], [1.0]])
        rng = np.random.default_rng(0)
        scale = np.array([c.max() for c in feats.centres_per_dim])
        inside = outside = 0
        for _ in range(300):
            x = rng.normal(size=feats.n_dims) * scale * 2
            out = np.empty(feats.n_features)
            ok = _compiled.rbf_into(x, sa._bg[0], sa._bg[1], sa._dom[0], feats._shift, sa._dom[1],
                                    sa._dom[2], sa._scratch, out)
            ref = feats(x)
            if ok:
                inside += 1
                np.testing.assert_allclose(out, ref, rtol=1e-12, atol=1e-300)
            else:
                outside += 1
                sa._fill(x, out)  # the learner falls back to the numpy features there
                np.testing.assert_array_equal(out, ref)
        assert inside > 50 and outside > 0  # both paths seen


def _numpy_update(w, e, f, i, r, f2, decay, alpha, gamma, j):
    """SARSA(lambda)'s update as the module docstring writes it, in numpy."""
    w, e = w.copy(), e.copy()
    q = w[i] @ f
    target = r if f2 is None else r + gamma * (w[j] @ f2)
    e *= decay
    e[i] = np.maximum(e[i], f)
    w += alpha * (target - q) * e
    return w, e


def test_compiled_update_equals_the_numpy_update_to_rounding():
    feats = sarsa_cartpole_features()
    levels = [[-1.0], [-0.5], [0.0], [0.5], [1.0]]
    sa = SARSALambda(feats, 0.02, levels, alpha=0.03, gamma=0.995, lam=0.9, epsilon=0.0, seed=1)
    rng = np.random.default_rng(1)
    sa.w_[:] = rng.normal(size=sa.w_.shape)
    sa.traces_[:] = rng.uniform(size=sa.traces_.shape)
    s, s2 = np.array([0.1, -0.2, 0.03, 0.4]), np.array([0.12, -0.1, 0.02, 0.3])
    w0, e0 = sa.w_.copy(), sa.traces_.copy()
    j_greedy = int(np.argmax(w0 @ feats(s2)))
    sa.update(s, np.array([0.5]), 1.0, (), s2, False)
    w, e = _numpy_update(w0, e0, feats(s), 3, 1.0, feats(s2), 0.995 * 0.9, 0.03, 0.995, j_greedy)
    np.testing.assert_allclose(sa.w_, w, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(sa.traces_, e, rtol=1e-12, atol=1e-14)
    assert sa._next[1] == j_greedy
    np.testing.assert_array_equal(sa.act(s2), levels[j_greedy])
    # Terminal: the target is the reward alone, and nothing is chosen.
    w0, e0 = sa.w_.copy(), sa.traces_.copy()
    sa.update(s2, np.array([-1.0]), 0.0, (), s, True)
    w, e = _numpy_update(w0, e0, feats(s2), 0, 0.0, None, 0.995 * 0.9, 0.03, 0.995, None)
    np.testing.assert_allclose(sa.w_, w, rtol=1e-12, atol=1e-14)
    assert sa._next is None


def test_update_breaks_ties_in_a_prime_like_numpy_greedy_with_the_same_draws():
    from handcoach.learning.base import greedy

    levels = [[-1.0], [-0.5], [0.0], [0.5], [1.0]]
    for w0 in ([1, 2, 2, 0, 2], [0, 0, 0, 0, 0], [5, 1, 1, 1, 1]):
        sa = SARSALambda(RBFFeatures([[0.0, 1.0]], 1.0), 0.02, levels, epsilon=0.0, alpha=1e-9,
                         seed=3)
        sa.w_[:] = np.array(w0, dtype=float)[:, None]
        rng = np.random.default_rng(3)
        rng.random()  # the exploration draw
        expected = greedy(sa.w_ @ np.array([0.5, 0.5]), rng)
        sa.update(np.array([0.0]), np.array([0.0]), 0.0, (), np.array([0.5]), False)
        assert sa._next[1] == expected
        assert sa.rng_.random() == rng.random()


def test_off_grid_next_state_falls_back_to_the_numpy_features():
    feats = sarsa_cartpole_features()
    sa = SARSALambda(feats, 0.02, [[-1.0], [1.0]], epsilon=0.0, alpha=0.1, gamma=0.9, seed=0)
    far = np.array([0.0, 40.0, 0.0, -60.0])  # tens of sigmas off the grid: not the fast domain
    s = np.array([0.0, 0.0, 0.0, 0.0])
    sa.update(s, np.array([1.0]), 1.0, (), far, False)
    w, _ = _numpy_update(np.zeros((2, 625)), np.zeros((2, 625)), feats(s), 1, 1.0, feats(far),
                         0.81, 0.1, 0.9, sa._next[1])
    np.testing.assert_allclose(sa.w_, w, rtol=1e-12, atol=1e-14)
    with pytest.raises(ValueError, match="NaN"):
        sa.update(far, np.array([1.0]), 1.0, (), np.array([0.0, np.nan, 0.0, 0.0]), False)
