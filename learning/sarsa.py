"""SARSA(lambda): the autonomous baseline, learning from the env's reward alone.

Linear action values on RBF features over discrete action levels, eligibility traces
replacing, epsilon-greedy exploration decaying per episode (Sutton & Barto, ch. 12):

    Q(s, a_i) = w_i . f(s)
    delta     = r + gamma Q(s', a') - Q(s, a)        (Q(s', .) = 0 when s' is terminal)
    e        *= gamma lambda;  e_a = max(e_a, f(s))  (replacing traces, generalised to RBFs)
    w        += alpha delta e

a' is chosen epsilon-greedily in s' *during* the update and is what the next `act(s')` returns,
so the learner is on-policy as SARSA requires. A time-limit truncation is not termination: the
session passes ``terminated=False`` and the value of s' is bootstrapped.

epsilon after episode k is ``epsilon * epsilon_decay ** k``. Every weight starts at ``q_init``;
the features are normalised (they sum to 1), so every Q(s, a) starts at ``q_init``.

Defaults (``defaults_for(env)``, used by ``make_learner``):

- dribbling, ref. [18] (Leottau's SARSA(lambda) dribbler): alpha 0.1, gamma 1, lambda 0.9,
  epsilon 0.2 decaying (0.95 per episode here: ref. [18] gives "decaying" without a rate; 0.95
  leaves ~0.02 after 50 episodes), q_init 0, the paper's 30 RBFs.
- cart-pole (ours; the paper gives none of SARSA's parameters there). The env pays +1 per step
  and 0 after failure, so the true Q lies in [1, 1/(1 - gamma)]:

  * ``q_init = 1 / (1 - gamma)`` (optimistic). With q_init 0 every action tried gets a positive
    value and the untried ones stay at 0, so the greedy policy repeats whatever it tried first
    and never learns (measured: AP ~56 flat over 500 episodes). Optimistic values are the same
    as Sutton & Barto's cart-pole formulation (reward 0 per step, a penalty at failure, values
    starting at 0).
  * its own features, `sarsa_cartpole_features` (625 RBFs over the whole region a learner
    that explores visits, narrow kernels), not COACH's 256: those span |x_dot| <= 0.12 m/s and
    |theta_dot| <= 0.4 rad/s, which a taught policy stays in but an exploring one leaves at
    once (it reaches 2-5 m/s and rad/s), and their kernels (sigma = the spacing) are so wide
    that long balanced episodes near the centre drag the values of the track ends and the
    falling states back up, until the learnt policy collapses.
  * gamma 0.995 (a 200-step, 4 s horizon: drifting to the end of the track takes seconds),
    alpha 0.03 (0.1 with traces learnt, then collapsed), lambda 0.9, epsilon 0.1 decaying 0.99
    per episode.

  Measured (10 seeds x 500 episodes, the session's seeding): AP 3,022 [IQR 1,804-4,760]
  where the old defaults gave 56 [51-61] (the paper: 1,125); every seed passes 1,000 steps
  (a 50-episode mean) within 200 episodes. The curves stay jumpy: a run at 5,000 can drop to
  a few hundred steps and climb back (linear SARSA's known chattering; the near-upright
  actions' values differ by hundredths), so the strict "band" EC rarely settles. A run that
  learns is expensive: 0.25-1.3 M steps, ~27 us of CPU a step on the shared 2-core machine,
  half of it the env (~0.08 ms for the straightforward numpy step of
  `benchmarks/bench_session_step.py`), against ~2.5 s a run for the old defaults that never
  left ~50 steps.

The update and the features of s' run compiled (`handcoach.learning._compiled`, numba): the
same formulas in one pass, equal to the numpy ones to rounding, not bit for bit (the sums run
in another order), so a run's trajectory is not the one numpy code would take from the same
seed, only as likely. The random draws stay in Python, in `_choose`'s order.
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from .base import (
    LearnerBase, RandomLearnerMixin, check_action, check_actions, check_positive, check_unit,
    env_discrete_actions, env_features, greedy, make_rng, nearest_level,
)
from .features import RBFFeatures, _kernels

__all__ = ["SARSALambda", "sarsa_cartpole_features", "sarsa_defaults_for"]


def _vector(obs) -> np.ndarray:
    """``obs`` as a float64 vector; the env's own (d,) float64 array passes through untouched."""
    if type(obs) is np.ndarray and obs.dtype == np.float64 and obs.ndim == 1:
        return obs
    return np.asarray(obs, dtype=np.float64).reshape(-1)

DRIBBLE_DEFAULTS = dict(alpha=0.1, gamma=1.0, lam=0.9, epsilon=0.2, epsilon_decay=0.95, q_init=0.0)
CARTPOLE_DEFAULTS = dict(alpha=0.03, gamma=0.995, lam=0.9, epsilon=0.1, epsilon_decay=0.99)
# Cart-pole's q_init is 1 / (1 - gamma) for whatever gamma the learner gets (from_env).


def _is_dribble(env) -> bool:
    env_id = getattr(getattr(env, "spec", None), "id", "") or ""
    shape = getattr(getattr(env, "observation_space", None), "shape", None)
    return "Dribble" in env_id or shape == (1,)


def sarsa_cartpole_features() -> RBFFeatures:
    """SARSA's 5^4 = 625 RBFs for cart-pole [x, x_dot, theta, theta_dot].

    Centres ``linspace(-2.4, 2.4, 5)`` (the track), ``linspace(-1, 1, 5)`` m/s,
    ``linspace(-0.2, 0.2, 5)`` rad, ``linspace(-1, 1, 5)`` rad/s; sigma half the spacing, so a
    state mostly weighs its nearest centres (values learnt in one place stay there). Beyond the
    grid the features tend to the nearest border centres'. Five centres on every axis keep
    `RBFFeatures` on its fast path (a ragged grid costs twice as much per step).
    """
    centres = [np.linspace(-h, h, 5) for h in (2.4, 1.0, 0.2, 1.0)]
    return RBFFeatures(centres, [0.5 * (c[1] - c[0]) for c in centres])


def sarsa_defaults_for(env) -> dict:
    """The documented defaults for a handcoach env (dribbling: ref. [18]; cart-pole: ours)."""
    return dict(DRIBBLE_DEFAULTS) if _is_dribble(env) else dict(CARTPOLE_DEFAULTS)


class SARSALambda(RandomLearnerMixin, LearnerBase):
    """Linear SARSA(lambda) with replacing traces over discrete action levels.

    Parameters
    ----------
    features : RBFFeatures
    dt : float
        Control period (unused by the update; kept so all learners share a constructor shape).
    actions : (n, action_dim) array-like
        The continuous action of each level.
    alpha, gamma, lam : float, default 0.1, 1.0, 0.9
        Step size, discount, trace decay.
    epsilon, epsilon_decay : float, default 0.2, 0.95
        Exploration rate and its per-episode decay factor.
    q_init : float, default 0.0
        Initial value of every weight, hence of every Q(s, a) (the features sum to 1).
        ``make_learner`` gives cart-pole the optimistic ``1 / (1 - gamma)``.
    seed : int, default 0
    """

    name = "sarsa"
    listens_to = None

    def __init__(self, features: RBFFeatures, dt: float, actions, alpha: float = 0.1,
                 gamma: float = 1.0, lam: float = 0.9, epsilon: float = 0.2,
                 epsilon_decay: float = 0.95, q_init: float = 0.0, seed: int = 0):
        if not isinstance(features, RBFFeatures):
            raise TypeError(f"The 'features' parameter of SARSALambda must be an RBFFeatures. Got {features!r} instead.")
        self.features = features
        self.dt = check_positive(dt, "dt", "SARSALambda")
        self.actions = check_actions(actions, "SARSALambda")
        self.alpha = check_positive(alpha, "alpha", "SARSALambda")
        self.gamma = check_unit(gamma, "gamma", "SARSALambda")
        self.lam = check_unit(lam, "lam", "SARSALambda")
        self.epsilon = check_unit(epsilon, "epsilon", "SARSALambda")
        self.epsilon_decay = check_unit(epsilon_decay, "epsilon_decay", "SARSALambda")
        try:
            self.q_init = float(q_init)
        except (TypeError, ValueError):
            self.q_init = math.nan
        if not math.isfinite(self.q_init):
            raise ValueError(f"The 'q_init' parameter of SARSALambda must be a finite float. Got {q_init!r} instead.")
        self.seed = seed
        self.rng_ = make_rng(seed)
        self.n_actions, self.action_dim = self.actions.shape
        # w and e in one (2, n_actions, n_features) block: the compiled step takes them together.
        self._wt = np.zeros((2, self.n_actions, features.n_features))
        self._wt[0] = self.q_init
        self.episodes_ = 0
        self._levels = [row.tolist() for row in self.actions]
        self._next: tuple[bytes, int] | None = None  # (obs key, a') chosen in the last update
        # (obs key, a, the array act returned, its values) of the last act
        self._last: tuple | None = None
        # f(x) of the two latest states (s' of an update is s of the next one): two buffers
        # written in turn, the slot not used last taking the next new state.
        self._fbuf = np.empty((2, features.n_features))
        self._fkey: list[bytes | None] = [None, None]
        self._fmru = 0
        # The compiled step's inputs (`handcoach.learning._compiled.sarsa_step`), built once:
        # [has_next, decay, alpha, gamma, explore, shift], the feature tables, scratch, Q(s', .).
        self._params = np.array([0.0, self.gamma * self.lam, self.alpha, self.gamma, -1.0,
                                 float(features._shift)])
        self._bg = np.stack([features._B, features._G])
        self._dom = np.stack([features._mids, features._lo_fast_a, features._hi_fast_a])
        self._scratch = features._buf  # the features' own scratch (same thread, never both at once)
        self._values = np.empty(self.n_actions)
        self._compiled_features = not features._ragged  # ragged grids: numpy features only

    @classmethod
    def default_features(cls, env) -> RBFFeatures:
        """SARSA's features for a handcoach env: the paper's 30 RBFs for dribbling,
        `sarsa_cartpole_features` for cart-pole (see the module docstring for why not COACH's)."""
        env_id = getattr(getattr(env, "spec", None), "id", "") or ""
        shape = getattr(getattr(env, "observation_space", None), "shape", None)
        if not _is_dribble(env) and ("CartPole" in env_id or shape == (4,)):
            return sarsa_cartpole_features()
        return env_features(env)  # the paper's (dribbling), or the error naming the env

    @classmethod
    def from_env(cls, env, **params) -> "SARSALambda":
        if "actions" not in params:
            params["actions"] = env_discrete_actions(env)
        for k, v in sarsa_defaults_for(env).items():
            params.setdefault(k, v)
        if "q_init" not in params and params["gamma"] < 1:
            params["q_init"] = 1.0 / (1.0 - float(params["gamma"]))  # optimistic (+1 per step)
        return cls(**params)

    def get_params(self) -> dict:
        return {"features": self.features, "dt": self.dt, "actions": self.actions.tolist(),
                "alpha": self.alpha, "gamma": self.gamma, "lam": self.lam,
                "epsilon": self.epsilon, "epsilon_decay": self.epsilon_decay, "q_init": self.q_init,
                "seed": self.seed}

    @property
    def w_(self) -> np.ndarray:
        """The weights, (n_actions, n_features): Q(s, a_i) = w_[i] . f(s)."""
        return self._wt[0]

    @w_.setter
    def w_(self, value) -> None:
        self._wt[0] = value

    @property
    def traces_(self) -> np.ndarray:
        """The eligibility traces, shaped as ``w_``."""
        return self._wt[1]

    @traces_.setter
    def traces_(self, value) -> None:
        self._wt[1] = value

    @property
    def epsilon_now(self) -> float:
        """Exploration rate of the current episode."""
        return self.epsilon * self.epsilon_decay ** self.episodes_

    # ------------------------------------------------------------------ acting
    def _choose(self, f: np.ndarray) -> tuple[int, float]:
        """An epsilon-greedy level in the state with features ``f``, and its Q(s, a)."""
        values = (self.w_ @ f).tolist()  # a handful of floats: lists beat numpy calls
        rng = self.rng_
        if rng.random() < self.epsilon * self.epsilon_decay ** self.episodes_:
            i = int(rng.integers(self.n_actions))
            return i, values[i]
        # `greedy` in scalar form: the same ties, the same random draw, so the same level.
        top = max(values)
        if values.count(top) == 1:
            return values.index(top), top
        best = [k for k, v in enumerate(values) if v == top]
        return best[int(rng.integers(len(best)))], top

    def _slot(self, key: bytes) -> tuple[int, bool]:
        """The feature buffer for the state ``key``: ``(slot, whether it already holds f)``."""
        keys = self._fkey
        mru = self._fmru
        if keys[mru] == key:
            return mru, True
        other = 1 - mru
        self._fmru = other
        if keys[other] == key:
            return other, True
        keys[other] = None  # to be filled by the caller
        return other, False

    def _feat(self, x: np.ndarray, key: bytes) -> np.ndarray:
        """f(x), remembered for the two latest states (s' of an update is s of the next act)."""
        slot, hit = self._slot(key)
        out = self._fbuf[slot]
        if not hit:
            self._fill(x, out)
            self._fkey[slot] = key
        return out

    def _fill(self, x: np.ndarray, out: np.ndarray) -> None:
        feats = self.features
        if not (x.shape[0] == feats.n_dims and feats._into(x, out)):
            out[:] = feats(x)  # off the grid, ragged or malformed: the checked numpy path

    def values(self, obs) -> np.ndarray:
        """Q(s, a_i) for every level."""
        return self.w_ @ self.features(np.asarray(obs, dtype=np.float64).reshape(-1))

    def act(self, obs) -> np.ndarray:
        """The epsilon-greedy level's action (the a' picked by the last update, if for ``obs``)."""
        x = _vector(obs)
        key = x.tobytes()
        nxt = self._next
        if nxt is not None and nxt[0] == key:
            i = nxt[1]
        else:
            i = self._choose(self._feat(x, key))[0]
        self._next = None
        a = self.actions[i].copy()
        self._last = (key, i, a, self._levels[i])
        return a

    # ------------------------------------------------------------------ learning
    def update(self, obs, action, reward: float, feedback: Sequence = (), next_obs=None,
               terminated: bool = False, t: float = 0.0) -> None:
        """One SARSA(lambda) step; ``feedback`` is ignored (autonomous learner)."""
        x = _vector(obs)
        key = x.tobytes()
        f = self._feat(x, key)
        r = float(reward)
        if not math.isfinite(r):
            raise ValueError(f"SARSALambda: the reward must be finite. Got {reward!r}.")
        last = self._last
        if (last is not None and last[0] == key and action is last[2]
                and action.tolist() == last[3]):
            i = last[1]  # the level act() returned, unchanged: valid by construction
        else:
            a = check_action(action, self.action_dim, "SARSALambda")
            if last is not None and last[0] == key and (self.actions[last[1]] == a).all():
                i = last[1]
            else:
                i = nearest_level(self.actions, a)
        step = _kernels().sarsa_step
        params = self._params
        if terminated or next_obs is None:
            params[0] = 0.0
            step(self._wt, f, i, r, x, f, self._values, params, self._bg, self._dom, self._scratch)
            self._next = None
            return
        x2 = _vector(next_obs)
        key2 = x2.tobytes()
        slot, hit = self._slot(key2)
        f2 = self._fbuf[slot]
        if not hit and not (self._compiled_features and x2.shape[0] == self.features.n_dims):
            f2[:] = self.features(x2)  # ragged grid, or the error naming a malformed state
            hit = True
        # The draws of `_choose`, in its order: explore?, then which level (or which tie).
        rng = self.rng_
        explore = -1
        if rng.random() < self.epsilon * self.epsilon_decay ** self.episodes_:
            explore = int(rng.integers(self.n_actions))
        params[0] = 2.0 if hit else 1.0
        params[4] = explore
        j, ties = step(self._wt, f, i, r, x2, f2, self._values, params, self._bg, self._dom,
                       self._scratch)
        if j == -2:  # x2 off the compiled features' domain
            f2[:] = self.features(x2)
            params[0] = 2.0
            j, ties = step(self._wt, f, i, r, x2, f2, self._values, params, self._bg, self._dom,
                           self._scratch)
        self._fkey[slot] = key2
        if ties > 1:
            values = self._values.tolist()
            best = [k for k, v in enumerate(values) if v == values[j]]
            j = best[int(rng.integers(len(best)))]
        self._next = (key2, j)

    def end_episode(self) -> None:
        """Clear the traces and decay epsilon."""
        self.traces_.fill(0.0)
        self._next = self._last = None
        self._fkey[:] = [None, None]
        # alpha, gamma or lam reassigned during the episode take effect from the next one
        self._params[1:4] = self.gamma * self.lam, self.alpha, self.gamma
        self.episodes_ += 1

    # ------------------------------------------------------------------ persistence
    def _arrays(self) -> dict:
        return {"w": self.w_}

    def _set_arrays(self, arrays: dict) -> None:
        self.w_[...] = arrays["w"]

    def _state(self) -> dict:
        return {"episodes": self.episodes_, "rng": self._rng_state()}

    def _set_state(self, state: dict) -> None:
        self.episodes_ = int(state.get("episodes", 0))
        self._set_rng_state(state.get("rng"))
