"""COACH: learning continuous actions from corrective advice (the paper's Algorithm 1).

The policy and the human-feedback model are linear in the same normalised RBF features f:

    P(s) = w . f                                   (1)  policy, clipped to the action range
    H(s) = v . f                                   (4)  the teacher's expected advice

A correction h in {-1, +1} given at time t_f is credited to the recent steps by the credit
assigner, f_cred = sum_k c_k f_k (lines 11-14), and then (lines 16-22)

    H      = v . f_cred                            (4)  line 16
    v     += beta (h - H) f_cred                   (5)  lines 17-18
    alpha  = min(|v . f_cred| + bias, alpha_max)   (6)  line 19
    w     += alpha (h e) f_cred                    (3), (7)  lines 20-22

Which H enters alpha: line 19 comes after the v update of line 18 and reads
``|v^T f_cred| + bias``, so alpha uses the *updated* v (as COACH-gym does: it recomputes H after
updating wH). Line 16's pre-update H appears only in the prediction error of line 17. The code
gets v_new . f_cred as H + beta (h - H) |f_cred|^2, the same number without a second pass.

``alpha_max`` is not in the paper; COACH-gym caps alpha at 1 (with bias 0.05 and |H| <= ~1 the
cap rarely binds). Set ``alpha_max=inf`` for Algorithm 1 without the cap.

Multi-dimensional actions: h, e, w, v are per action dimension and each dimension is updated on
its own with the same f_cred (a `Feedback` with ``dim=i`` corrects dimension i; ``dim=None``
corrects every dimension, which is the 1-D case).
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np
from scipy.linalg.blas import daxpy as _daxpy, ddot as _ddot  # in place, no numpy-call overhead

from .base import LearnerBase, check_action, check_obs, check_positive, env_action_bounds
from .credit import CreditAssigner, _check_delay
from .features import RBFFeatures

__all__ = ["COACH"]


class COACH(LearnerBase):
    """COACH with the H model, adaptive learning rate and TAMER's credit assigner.

    Parameters
    ----------
    features : RBFFeatures
        State features (cart-pole: `cartpole_features`, dribbling: `dribble_features`).
    dt : float
        Control period in seconds (the duration of one step, for the credit assigner).
    action_low, action_high : float or (m,) array-like, default -1, 1
        The action range; the policy is clipped to it. m is the action dimension.
    e : float or (m,) array-like, default 1.0
        Error magnitude of eq. (3) (COACH-gym: 1.0, on actions normalised to [-1, 1]).
    beta : float, default 0.4
        Learning rate of the H model, eq. (5) (COACH-gym: 0.4).
    bias : float, default 0.05
        Default learning rate of eq. (6) (COACH-gym: 0.05).
    alpha_max : float, default 1.0
        Cap on the adaptive rate alpha (COACH-gym's; ``inf`` for none).
    delay : UniformDelay, GammaDelay or (low, high), default UniformDelay(0.2, 0.8)
        The teacher's delay model for credit assignment (TAMER's window; COACH-gym credits
        0.10-0.28 s back at 50 Hz: ``delay=(0.1, 0.28)``).
    """

    name = "coach"
    listens_to = "correction"

    def __init__(self, features: RBFFeatures, dt: float, action_low=-1.0, action_high=1.0,
                 e=1.0, beta: float = 0.4, bias: float = 0.05, alpha_max: float = 1.0,
                 delay=None):
        if not isinstance(features, RBFFeatures):
            raise TypeError(f"The 'features' parameter of COACH must be an RBFFeatures. Got {features!r} instead.")
        low = np.atleast_1d(np.asarray(action_low, dtype=np.float64))
        high = np.atleast_1d(np.asarray(action_high, dtype=np.float64))
        if low.shape != high.shape or low.ndim != 1 or not (low < high).all() or not np.isfinite(low).all() or not np.isfinite(high).all():
            raise ValueError(
                f"COACH needs finite action_low < action_high of equal shape. Got {action_low!r}, {action_high!r} instead."
            )
        m = low.shape[0]
        e_arr = np.broadcast_to(np.asarray(e, dtype=np.float64), (m,)).copy() if np.size(e) in (1, m) else None
        if e_arr is None or not (np.isfinite(e_arr).all() and (e_arr > 0).all()):
            raise ValueError(f"The 'e' parameter of COACH must be a float > 0 or one per action dimension ({m}). Got {e!r} instead.")
        self.features = features
        self.dt = check_positive(dt, "dt", "COACH")
        self.action_low, self.action_high = low, high
        self.e = e_arr
        self.beta = check_positive(beta, "beta", "COACH")
        self.bias = check_positive(bias, "bias", "COACH", strict=False)
        self.alpha_max = float(alpha_max)
        if not self.alpha_max > 0:
            raise ValueError(f"The 'alpha_max' parameter of COACH must be > 0 (inf for no cap). Got {alpha_max!r} instead.")
        self.delay = _check_delay(delay, "COACH")
        self.action_dim = m
        n = features.n_features
        self.w_ = np.zeros((m, n))
        self.v_ = np.zeros((m, n))
        self._f_cred = np.zeros(n)  # lines 11-14 write here
        self.credit_ = CreditAssigner(self.delay, dt=self.dt)
        self.n_updates_ = 0
        # Features of the last obs seen by act(), reused by update() for the same obs.
        self._last_key: bytes | None = None
        self._last_f: np.ndarray | None = None
        self._last_action: np.ndarray | None = None
        self._low_list, self._high_list = low.tolist(), high.tolist()
        self._all_dims = tuple(range(m))
        self._e_list = [float(v) for v in e_arr]

    @classmethod
    def from_env(cls, env, **params) -> "COACH":
        low, high = env_action_bounds(env)
        params.setdefault("action_low", low)
        params.setdefault("action_high", high)
        return cls(**params)

    def get_params(self) -> dict:
        return {
            "features": self.features, "dt": self.dt,
            "action_low": self.action_low.tolist(), "action_high": self.action_high.tolist(),
            "e": self.e.tolist() if self.action_dim > 1 else float(self.e[0]),
            "beta": self.beta, "bias": self.bias, "alpha_max": self.alpha_max,
            "delay": self.delay,
        }

    # ------------------------------------------------------------------ acting
    def _features(self, obs) -> np.ndarray:
        x = np.asarray(obs, dtype=np.float64)
        if x.ndim != 1:
            x = x.reshape(-1)
        key = x.tobytes()
        if key == self._last_key:
            return self._last_f
        feats = self.features
        if x.shape[0] != feats.n_dims:
            check_obs(x, feats.n_dims, "COACH")
        f = feats._one(x)  # a (d,) float64 vector by now; raises on NaN
        self._last_key, self._last_f = key, f
        return f

    def predict(self, obs) -> np.ndarray:
        """The policy P(s) = clip(w . f(s)) for one observation, shape (action_dim,)."""
        return self.act(obs)

    def act(self, obs) -> np.ndarray:
        """The action for ``obs``: ``clip(w . f(obs))`` to the action range (eq. 1)."""
        f = self._features(obs)
        if self.action_dim == 1:  # both envs: one scalar, clipped without a loop
            v = _ddot(self.w_[0], f)
            lo, hi = self._low_list[0], self._high_list[0]
            a = np.array([lo if v < lo else hi if v > hi else v])
            self._last_action = a
            return a
        p = (self.w_ @ f).tolist()
        for i, (lo, hi) in enumerate(zip(self._low_list, self._high_list)):
            if p[i] < lo:
                p[i] = lo
            elif p[i] > hi:
                p[i] = hi
        a = np.array(p)
        self._last_action = a
        return a

    def human_model(self, obs) -> np.ndarray:
        """H(s) = v . f(s), the advice the teacher is expected to give in ``obs`` (eq. 4)."""
        return self.v_ @ self._features(obs)

    # ------------------------------------------------------------------ learning
    def update(self, obs, action, reward: float, feedback: Sequence, next_obs=None,
               terminated: bool = False, t: float = 0.0) -> None:
        """Record the step taken at ``t`` and learn from each correction in ``feedback``.

        ``action``, ``reward`` and ``next_obs`` are not used by COACH (it learns from the
        advice alone); a NaN action still raises, as it means a broken session.
        """
        f = self._features(obs)
        if action is self._last_action:  # ours: right shape; only a caller's edit can spoil it
            if not all(map(math.isfinite, action.tolist())):
                check_action(action, self.action_dim, "COACH")
        elif action is not None:
            a = np.asarray(action, dtype=np.float64)
            if a.size != self.action_dim or not math.isfinite(float(a.sum())):
                check_action(action, self.action_dim, "COACH")
        self.credit_.record(t, f)
        for fb in feedback:
            if fb.kind == "correction":
                self.correct(fb.value, fb.t, fb.dim)

    def correct(self, h: int, t_f: float, dim: int | None = None) -> None:
        """Algorithm 1, lines 11-22, for one correction ``h`` given at time ``t_f``."""
        f_cred = self.credit_.credit(t_f, out=self._f_cred)  # lines 11-14
        if dim is None:
            dims = self._all_dims
        elif 0 <= dim < self.action_dim:
            dims = (dim,)
        else:
            raise ValueError(f"COACH: a correction for action dimension {dim}, but the action has {self.action_dim}.")
        beta, bias, alpha_max, e = self.beta, self.bias, self.alpha_max, self._e_list
        v_all, w_all = self.v_, self.w_
        ff = _ddot(f_cred, f_cred)
        for d in dims:
            v, w = v_all[d], w_all[d]
            H = _ddot(v, f_cred)                               # (4) line 16
            dv = beta * (h - H)
            _daxpy(f_cred, v, a=dv)                            # (5) lines 17-18: v += dv f_cred
            # (6) line 19 on the updated v: v_new . f_cred = H + dv |f_cred|^2, no second pass.
            alpha = min(abs(H + dv * ff) + bias, alpha_max)
            error = h * e[d]                                   # (3) line 20
            _daxpy(f_cred, w, a=alpha * error)                 # (7) lines 21-22
        self.n_updates_ += 1

    def end_episode(self) -> None:
        """Forget the credit history (feedback never reaches back into the last episode)."""
        self.credit_.clear()
        self._last_key = None

    # ------------------------------------------------------------------ persistence
    def _arrays(self) -> dict:
        return {"w": self.w_, "v": self.v_}

    def _set_arrays(self, arrays: dict) -> None:
        self.w_[...] = arrays["w"]
        self.v_[...] = arrays["v"]

    def _state(self) -> dict:
        return {"n_updates": self.n_updates_}

    def _set_state(self, state: dict) -> None:
        self.n_updates_ = int(state.get("n_updates", 0))
