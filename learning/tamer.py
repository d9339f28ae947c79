"""TAMER: learn a model of the teacher's evaluations and act greedily on it (Knox & Stone).

The human-reinforcement model is linear in state-action features: with state features f(s)
and discrete action levels a_1..a_n, psi(s, a_i) places f(s) in the i-th block, so

    H(s, a_i) = w_i . f(s)                (one weight vector per level)
    a(s) = argmax_i H(s, a_i)             (greedy; ties broken by a seeded Generator)

An evaluation h in {-1, +1} given at time t_f is credited to the recent (state, action) pairs by
the same credit assigner as COACH: psi_cred = sum_k c_k psi(s_k, a_k), whose block i is
``sum_{k: a_k = a_i} c_k f(s_k)``. Then, by gradient descent on (h - w . psi_cred)^2,

    H_cred = w . psi_cred = sum_i w_i . psi_cred_i
    w_i   += alpha (h - H_cred) psi_cred_i      for every level i

(Knox & Stone's TAMER update on the credited feature vector; one prediction error for the
whole credited vector, each level's weights moved by its share of the credit.)

The default step ``alpha = 1.0``. Knox & Stone's own linear TAMER (their TamerAgent's
"linear" model: 40 Gaussian RBFs per dimension, relative width 0.08, a bias feature, step 0.001)
uses unnormalised features whose squared norm is of order 10, so its step does not transfer.
With normalised features |psi_cred|^2 <= 1, and alpha = 1 is the largest step with which no
credited update overshoots: one fully credited evaluation of a one-hot state-action moves H
exactly to h, a spread one (typical cart-pole states have |f|^2 ~ 0.02) moves it alpha |psi|^2
of the way. Smaller steps leave TAMER, which gets one evaluation per key press, hardly moving.
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from .base import (
    LearnerBase, RandomLearnerMixin, check_action, check_actions, check_positive,
    env_discrete_actions, greedy_scalar, make_rng, nearest_level,
)
from .credit import CreditAssigner, _check_delay
from .features import RBFFeatures

__all__ = ["TAMER"]


class TAMER(RandomLearnerMixin, LearnerBase):
    """TAMER over discrete action levels with time-based credit assignment.

    Parameters
    ----------
    features : RBFFeatures
        State features.
    dt : float
        Control period, seconds.
    actions : (n, action_dim) array-like
        The continuous action of each level (``make_learner`` reads them from
        ``handcoach.sims.make_discrete(env)``).
    alpha : float, default 1.0
        Step size of the H model (see the module docstring).
    delay : UniformDelay, GammaDelay or (low, high), default UniformDelay(0.2, 0.8)
        The teacher's delay model.
    seed : int, default 0
        Seed of the tie-breaking Generator.
    """

    name = "tamer"
    listens_to = "evaluation"

    def __init__(self, features: RBFFeatures, dt: float, actions, alpha: float = 1.0,
                 delay=None, seed: int = 0):
        if not isinstance(features, RBFFeatures):
            raise TypeError(f"The 'features' parameter of TAMER must be an RBFFeatures. Got {features!r} instead.")
        self.features = features
        self.dt = check_positive(dt, "dt", "TAMER")
        self.actions = check_actions(actions, "TAMER")
        self._levels = [row.tolist() for row in self.actions]
        self.alpha = check_positive(alpha, "alpha", "TAMER")
        self.delay = _check_delay(delay, "TAMER")
        self.seed = seed
        self.rng_ = make_rng(seed)
        self.n_actions, self.action_dim = self.actions.shape
        self.w_ = np.zeros((self.n_actions, features.n_features))
        self.credit_ = CreditAssigner(self.delay, dt=self.dt)
        self.n_updates_ = 0
        self._last_key: bytes | None = None
        self._last_f: np.ndarray | None = None
        self._last_i: int | None = None

    @classmethod
    def from_env(cls, env, **params) -> "TAMER":
        if "actions" not in params:
            params["actions"] = env_discrete_actions(env)
        return cls(**params)

    def get_params(self) -> dict:
        return {"features": self.features, "dt": self.dt, "actions": self.actions.tolist(),
                "alpha": self.alpha, "delay": self.delay, "seed": self.seed}

    # ------------------------------------------------------------------ acting
    def _features(self, obs) -> np.ndarray:
        x = np.asarray(obs, dtype=np.float64).reshape(-1)
        key = x.tobytes()
        if key != self._last_key:
            self._last_f = self.features(x)
            self._last_key = key
            self._last_i = None
        return self._last_f

    def values(self, obs) -> np.ndarray:
        """H(s, a_i) for every level, shape (n_actions,)."""
        return self.w_ @ self._features(obs)

    def act(self, obs) -> np.ndarray:
        """The continuous action of the level with the highest predicted evaluation."""
        i = greedy_scalar(self.values(obs), self.rng_)
        self._last_i = i
        return self.actions[i].copy()

    # ------------------------------------------------------------------ learning
    def update(self, obs, action, reward: float, feedback: Sequence, next_obs=None,
               terminated: bool = False, t: float = 0.0) -> None:
        """Record the (state, level) of the step taken at ``t``; learn from each evaluation."""
        f = self._features(obs)
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.size != self.action_dim or not math.isfinite(float(a.sum())):
            check_action(action, self.action_dim, "TAMER")
        i = self._last_i
        if i is None or a.tolist() != self._levels[i]:  # lists: np.array_equal costs ~5 us
            i = nearest_level(self.actions, a)
        self.credit_.record(t, f, tag=i)
        for fb in feedback:
            if fb.kind == "evaluation":
                self.evaluate(fb.value, fb.t)

    def evaluate(self, h: int, t_f: float) -> None:
        """The credited gradient step for one evaluation ``h`` given at time ``t_f``."""
        psi = self.credit_.credit_by_tag(t_f, self.n_actions)  # (n_actions, n_features)
        h_cred = float(np.vdot(self.w_, psi))
        self.w_ += (self.alpha * (h - h_cred)) * psi
        self.n_updates_ += 1

    def end_episode(self) -> None:
        self.credit_.clear()
        self._last_key = None

    # ------------------------------------------------------------------ persistence
    def _arrays(self) -> dict:
        return {"w": self.w_}

    def _set_arrays(self, arrays: dict) -> None:
        self.w_[...] = arrays["w"]

    def _state(self) -> dict:
        return {"n_updates": self.n_updates_, "rng": self._rng_state()}

    def _set_state(self, state: dict) -> None:
        self.n_updates_ = int(state.get("n_updates", 0))
        self._set_rng_state(state.get("rng"))
