"""Normalised Gaussian radial basis functions on a grid: the learners' state features.

For an observation ``o`` (d values) and a grid of centres ``c`` (one axis of centres per
dimension, with widths ``sigma``), feature ``j`` is

    f_j(o) = g_j(o) / sum_i g_i(o),   g_j(o) = exp(-0.5 * sum_d ((o_d - c_jd) / sigma_d)^2)

as in COACH-gym (memberships exp(-0.5 (o - c)^2 / sigma^2), normalised to sum 1). Because the
grid is a Cartesian product and the kernel is diagonal, the normalised grid is the outer product
of normalised per-dimension memberships, which is what is computed (16 exponentials instead of
256 for cart-pole).

Far outside the grid every Gaussian underflows to 0 and the plain normalisation would be 0/0.
There each dimension's memberships are computed relative to the nearest centre's (a log-sum-exp
shift), so the nearest centre always has membership 1 before normalising: the features stay a
proper partition of unity and tend to the one-hot vector of the nearest grid node, never NaN.
(COACH-gym adds 1e-10 to each membership for the same purpose; on the grid the two agree to
~1e-10, off the grid ours keeps the nearest node's direction rather than going uniform.)
Infinite observations are clipped to a million sigmas beyond the grid, where the features are
already exactly one-hot; NaN observations raise ValueError. Near the grid (the usual case) a
cheaper form of the same numbers is used, compiled (numba, `handcoach.learning._compiled`), see
`RBFFeatures._one`.

One `RBFFeatures` object computes into preallocated buffers: do not call the same object from
two threads at once (each learner builds its own).
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

__all__ = ["RBFFeatures", "cartpole_features", "dribble_features"]

# Beyond this many sigmas outside the grid the features are exactly one-hot in float64; clipping
# there keeps (o - c)^2 finite for huge or infinite observations.
_CLIP_SIGMAS = 1e6


_COMPILED = None


def _kernels():
    """`handcoach.learning._compiled` (numba), imported and compiled (or loaded from its disk
    cache, `_compiled.warm_up`) on the first call that needs it."""
    global _COMPILED
    if _COMPILED is None:
        from . import _compiled

        _compiled.warm_up()
        _COMPILED = _compiled
    return _COMPILED


class RBFFeatures:
    """Gaussian RBFs on a grid, normalised to sum 1, vectorised.

    Parameters
    ----------
    centres_per_dim : sequence of 1-D array-like
        The centres along each observation dimension (the grid is their product).
    sigmas : float or sequence of (float or 1-D array-like)
        Width of the Gaussians per dimension (a scalar for all dimensions, one value per
        dimension, or one value per centre).

    Attributes
    ----------
    n_features : int
        Product of the number of centres per dimension.
    n_dims : int

    Examples
    --------
    >>> rbf = RBFFeatures([[0.0, 1.0]], sigmas=1.0)
    >>> rbf(np.array([0.5])).round(3).tolist()
    [0.5, 0.5]
    """

    def __init__(self, centres_per_dim: Sequence, sigmas):
        if len(centres_per_dim) == 0:
            raise ValueError("The 'centres_per_dim' parameter of RBFFeatures needs at least one dimension.")
        centres = []
        for d, c in enumerate(centres_per_dim):
            c = np.asarray(c, dtype=np.float64).reshape(-1)
            if c.size == 0 or not np.isfinite(c).all():
                raise ValueError(
                    f"The 'centres_per_dim[{d}]' parameter of RBFFeatures must be a non-empty "
                    f"array of finite floats. Got {c.tolist()} instead."
                )
            centres.append(c)
        n_dims = len(centres)
        if isinstance(sigmas, (int, float, np.number)) or (isinstance(sigmas, np.ndarray) and sigmas.ndim == 0):
            sigmas = [sigmas] * n_dims
        if len(sigmas) != n_dims:
            raise ValueError(
                f"The 'sigmas' parameter of RBFFeatures must give one width per dimension "
                f"({n_dims}). Got {len(sigmas)} instead."
            )
        widths = []
        for d, (s, c) in enumerate(zip(sigmas, centres)):
            try:
                s = np.asarray(s, dtype=np.float64)
            except (TypeError, ValueError):
                s = np.array([np.nan])
            s = np.full(c.shape, float(s)) if s.ndim == 0 else s
            if s.shape != c.shape or not (np.isfinite(s).all() and (s > 0).all()):
                raise ValueError(
                    f"The 'sigmas[{d}]' parameter of RBFFeatures must be a float > 0 or one per "
                    f"centre ({c.size}). Got {sigmas[d]!r} instead."
                )
            widths.append(s)
        self.centres_per_dim = [c.copy() for c in centres]
        self.sigmas = [s.copy() for s in widths]
        self.n_dims = n_dims
        self.shape = tuple(c.size for c in centres)
        self.n_features = int(np.prod(self.shape))

        k = max(self.shape)
        # Padded (d, k) tables so one vectorised expression serves every dimension; padding
        # entries get log-membership -inf (exp -> 0).
        self._c = np.zeros((n_dims, k))
        self._inv_s = np.ones((n_dims, k))
        self._pad = np.zeros((n_dims, k))
        for d, (c, s) in enumerate(zip(centres, widths)):
            self._c[d, : c.size] = c
            self._inv_s[d, : c.size] = 1.0 / s
            self._pad[d, c.size:] = -np.inf
        self._ragged = bool(np.isinf(self._pad).any())
        self._ones = np.ones(k)
        self._lo = np.array([c.min() - _CLIP_SIGMAS * s.max() for c, s in zip(centres, widths)])
        self._hi = np.array([c.max() + _CLIP_SIGMAS * s.max() for c, s in zip(centres, widths)])
        # Fast path (see `_one`): exp(-(x - c)^2 / (2 s^2)) up to a per-dimension factor that the
        # normalisation removes, = exp(x B + G) with B = (c - m) / s^2, G = (m^2 - c^2) / (2 s^2)
        # and m the grid's middle: one multiply-add per centre instead of subtract, scale,
        # square, negate. Its domain: within 10 sigmas of the grid (the nearest centre's term
        # stays above exp(-50)) and within sqrt(600) sigmas of m (no term above exp(300), so no
        # product of two dimensions overflows).
        self._B = np.zeros((n_dims, k))
        self._G = np.zeros((n_dims, k))
        self._lo_fast, self._hi_fast = [], []
        # A grid far from the origin (|m| >> s) would lose digits to cancellation in x B + G:
        # there x is first shifted by m (then B = (c - m) / s^2, G = -(c - m)^2 / (2 s^2)).
        mids = np.array([0.5 * (c.min() + c.max()) for c in centres])
        self._shift = any(abs(m) > 100.0 * s.min() for m, s in zip(mids, widths))
        self._mids = mids
        for d, (c, s) in enumerate(zip(centres, widths)):
            mid = mids[d]
            self._B[d, : c.size] = (c - mid) / s**2
            if self._shift:
                self._G[d, : c.size] = -((c - mid) ** 2) / (2 * s**2)
            else:
                self._G[d, : c.size] = (mid**2 - c**2) / (2 * s**2)
            half = min(0.5 * (c.max() - c.min()) + 10.0 * s.min(), math.sqrt(600.0) * s.min())
            self._lo_fast.append(float(mid - half))
            self._hi_fast.append(float(mid + half))
        self._lo_fast_a = np.array(self._lo_fast)
        self._hi_fast_a = np.array(self._hi_fast)
        # Scratch of the compiled fast path (per-dimension memberships): why one RBFFeatures
        # must not be called from two threads at once (make one per thread).
        self._buf = np.empty((n_dims, k))

    # ------------------------------------------------------------------ computing
    def __call__(self, obs) -> np.ndarray:
        """Features of one observation ``(d,)`` -> ``(n_features,)``, or of a batch
        ``(m, d)`` -> ``(m, n_features)``.

        Raises
        ------
        ValueError
            Wrong number of values, or NaN.
        """
        x = np.asarray(obs, dtype=np.float64)
        if x.ndim == 1 and x.shape[0] == self.n_dims:
            return self._one(x)
        if x.ndim == 2 and x.shape[1] == self.n_dims:
            if np.isnan(x).any():
                raise ValueError("RBFFeatures: the observations contain NaN.")
            return self._batch(x)
        raise ValueError(
            f"RBFFeatures expects observations of shape ({self.n_dims},) or (m, {self.n_dims}). "
            f"Got {x.shape} instead."
        )

    transform = __call__

    def memberships(self, x: np.ndarray) -> np.ndarray:
        """Normalised per-dimension memberships, shape (d, k) (padding columns 0). Clean input."""
        x = np.minimum(np.maximum(x, self._lo), self._hi)
        z = (x[:, None] - self._c) * self._inv_s
        q = -0.5 * z * z
        if self._ragged:
            q = q + self._pad
        q -= q.max(axis=1, keepdims=True)
        m = np.exp(q)
        m /= m.sum(axis=1, keepdims=True)
        return m

    def _one(self, x: np.ndarray) -> np.ndarray:
        # Hot path (once per control step): the compiled `_compiled.rbf_into`, the exponentials
        # of `_B`, `_G` and their outer product in one pass. Only when the state is far off the
        # grid (a dimension's memberships could underflow), not finite, or the grid is ragged
        # does it take the shifted, clipped path of `memberships`.
        out = np.empty(self.n_features)
        if self._into(x, out):
            return out
        if np.isnan(x).any():
            raise ValueError(f"RBFFeatures: the observation contains NaN: {x.tolist()}.")
        return self._outer(self.memberships(x))

    def _into(self, x: np.ndarray, out: np.ndarray) -> bool:
        """The compiled fast path for a clean ``(n_dims,)`` state, written into ``out``; False
        (``out`` unspecified) off its domain, for NaN, or on a ragged grid."""
        return not self._ragged and _kernels().rbf_into(
            x, self._B, self._G, self._mids, self._shift, self._lo_fast_a, self._hi_fast_a,
            self._buf, out)

    def _outer(self, m: np.ndarray) -> np.ndarray:
        f = m[0, : self.shape[0]]
        for d in range(1, self.n_dims):
            f = np.multiply.outer(f, m[d, : self.shape[d]]).reshape(-1)
        return f.copy() if self.n_dims == 1 else f

    def _batch(self, x: np.ndarray) -> np.ndarray:
        x = np.minimum(np.maximum(x, self._lo), self._hi)
        z = (x[:, :, None] - self._c) * self._inv_s  # (m, d, k)
        q = -0.5 * z * z + self._pad
        q -= q.max(axis=2, keepdims=True)
        m = np.exp(q)
        m /= m.sum(axis=2, keepdims=True)
        f = m[:, 0, : self.shape[0]]
        for d in range(1, self.n_dims):
            f = (f[:, :, None] * m[:, d, None, : self.shape[d]]).reshape(x.shape[0], -1)
        return f

    # ------------------------------------------------------------------ persistence
    def to_dict(self) -> dict:
        """JSON-ready description (``type``, ``centres_per_dim``, ``sigmas``)."""
        return {
            "type": "RBFFeatures",
            "centres_per_dim": [c.tolist() for c in self.centres_per_dim],
            "sigmas": [s.tolist() for s in self.sigmas],
        }

    @classmethod
    def from_dict(cls, d: dict) -> "RBFFeatures":
        if not isinstance(d, dict) or d.get("type") != "RBFFeatures":
            raise ValueError(f"Not an RBFFeatures description: {d!r}")
        return cls(d["centres_per_dim"], d["sigmas"])

    def __eq__(self, other) -> bool:
        return (
            isinstance(other, RBFFeatures)
            and self.shape == other.shape
            and all(np.array_equal(a, b) for a, b in zip(self.centres_per_dim, other.centres_per_dim))
            and all(np.array_equal(a, b) for a, b in zip(self.sigmas, other.sigmas))
        )

    def __repr__(self) -> str:
        return f"RBFFeatures(shape={self.shape}, n_features={self.n_features})"


def _grid_axis(lo: float, hi: float, n: int) -> tuple[np.ndarray, float]:
    c = np.linspace(lo, hi, n)
    return c, float(c[1] - c[0]) if n > 1 else 1.0


def cartpole_features() -> RBFFeatures:
    """The paper's 4x4x4x4 = 256 RBFs for cart-pole [x, x_dot, theta, theta_dot].

    Centres and widths are COACH-gym's: ``linspace(-1.44, 1.44, 4)`` for x,
    ``linspace(-0.12, 0.12, 4)`` for x_dot, ``linspace(-0.126, 0.126, 4)`` for theta,
    ``linspace(-0.4, 0.4, 4)`` for theta_dot, sigma equal to the grid spacing.
    """
    axes = [_grid_axis(-1.44, 1.44, 4), _grid_axis(-0.12, 0.12, 4),
            _grid_axis(-0.126, 0.126, 4), _grid_axis(-0.4, 0.4, 4)]
    return RBFFeatures([c for c, _ in axes], [s for _, s in axes])


def dribble_features() -> RBFFeatures:
    """The paper's 30 RBFs over the robot-ball distance rho in 0..3 m (spacing 3/29 m = sigma)."""
    c, s = _grid_axis(0.0, 3.0, 30)
    return RBFFeatures([c], [s])
