"""Credit assignment in time (TAMER's credit assigner, used by COACH, TAMER and ACTAMER).

A person gives feedback some time after what they react to. With a delay density ``p(d)`` and
step ``k`` occupying the interval ``[t_k, t_k + dt_k)``, a feedback given at ``t_f`` is about
step ``k`` with probability

    c_k = P(t_f - t_k - dt_k < d <= t_f - t_k) = F(t_f - t_k) - F(t_f - t_k - dt_k)

(``F`` the delay's CDF), and the learners update with the credited features

    f_cred = sum_k c_k f_k                       (Algorithm 1, lines 11-14)

Because the weights are probabilities of *time* intervals, the same person is modelled the same
way at 50 Hz and at 5 Hz: the 50 Hz weights of the ten steps inside one 0.2 s step add up to the
5 Hz weight of that step, and the weights sum to 1 whenever the history covers the delay window.
They are *not* renormalised when it does not (at the start of an episode): feedback about a
time before the episode began credits nothing.

The history is a preallocated ring buffer (stored twice over, so the newest ``capacity`` rows are
always one contiguous slice). When the steps are regular (spacing and duration both ``dt``) the
weights depend only on the lag, so the profile ``c`` for a given phase ``t_f - t_newest`` is
computed once and cached; with a constant phase (feedback taken at step boundaries, as sessions
do) an update costs one small matrix-vector product over the non-zero lags.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["CreditAssigner", "GammaDelay", "UniformDelay", "delay_from_dict"]


class UniformDelay:
    """Delay uniform on ``[low, high]`` seconds (TAMER's window; default 0.2-0.8 s).

    Parameters
    ----------
    low, high : float
        0 <= low < high, seconds.
    """

    def __init__(self, low: float = 0.2, high: float = 0.8):
        lo, hi = float(low), float(high)
        if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 <= lo < hi):
            raise ValueError(
                f"UniformDelay needs finite 0 <= low < high (seconds). Got low={low!r}, high={high!r} instead."
            )
        self.low, self.high = lo, hi

    @property
    def min_delay(self) -> float:
        return self.low

    @property
    def max_delay(self) -> float:
        return self.high

    def cdf(self, x):
        """P(delay <= x), vectorised."""
        return np.clip((np.asarray(x, dtype=np.float64) - self.low) / (self.high - self.low), 0.0, 1.0)

    def mean(self) -> float:
        return 0.5 * (self.low + self.high)

    def to_dict(self) -> dict:
        return {"type": "UniformDelay", "low": self.low, "high": self.high}

    def __eq__(self, other):
        return isinstance(other, UniformDelay) and (self.low, self.high) == (other.low, other.high)

    def __repr__(self):
        return f"UniformDelay({self.low}, {self.high})"


class GammaDelay:
    """Gamma(k, theta) delay (Knox & Stone's K-CAP 2009 choice: k = 2.0, theta = 0.28 s).

    The density has no upper end; it is truncated at its ``quantile`` quantile and renormalised,
    so that the credit weights of a long enough history still sum to exactly 1.

    Parameters
    ----------
    k : float, default 2.0
        Shape (> 0).
    theta : float, default 0.28
        Scale in seconds (> 0); the mean delay is k * theta.
    quantile : float, default 0.999
        Truncation point, in (0, 1).
    """

    def __init__(self, k: float = 2.0, theta: float = 0.28, quantile: float = 0.999):
        from scipy.special import gammaincinv

        k, theta, quantile = float(k), float(theta), float(quantile)
        if not (math.isfinite(k) and k > 0 and math.isfinite(theta) and theta > 0):
            raise ValueError(f"GammaDelay needs finite k > 0 and theta > 0. Got k={k!r}, theta={theta!r} instead.")
        if not 0.0 < quantile < 1.0:
            raise ValueError(f"The 'quantile' parameter of GammaDelay must be in (0, 1). Got {quantile!r} instead.")
        self.k, self.theta, self.quantile = k, theta, quantile
        self._xmax = float(theta * gammaincinv(k, quantile))

    @property
    def min_delay(self) -> float:
        return 0.0

    @property
    def max_delay(self) -> float:
        return self._xmax

    def cdf(self, x):
        """P(delay <= x) of the truncated, renormalised gamma, vectorised."""
        from scipy.special import gammainc

        x = np.asarray(x, dtype=np.float64)
        return np.minimum(gammainc(self.k, np.maximum(x, 0.0) / self.theta) / self.quantile, 1.0)

    def mean(self) -> float:
        return self.k * self.theta

    def to_dict(self) -> dict:
        return {"type": "GammaDelay", "k": self.k, "theta": self.theta, "quantile": self.quantile}

    def __eq__(self, other):
        return isinstance(other, GammaDelay) and (self.k, self.theta, self.quantile) == (
            other.k, other.theta, other.quantile)

    def __repr__(self):
        return f"GammaDelay({self.k}, {self.theta})"


def delay_from_dict(d: dict):
    """Rebuild a delay model from its ``to_dict``."""
    kind = d.get("type") if isinstance(d, dict) else None
    args = {k: v for k, v in d.items() if k != "type"} if kind else {}
    if kind == "UniformDelay":
        return UniformDelay(**args)
    if kind == "GammaDelay":
        return GammaDelay(**args)
    raise ValueError(f"Not a delay description (UniformDelay or GammaDelay): {d!r}")


def _check_delay(delay, owner):
    if delay is None:
        return UniformDelay()
    if isinstance(delay, dict):
        return delay_from_dict(delay)
    if isinstance(delay, (tuple, list)) and len(delay) == 2:
        return UniformDelay(*delay)
    if not all(hasattr(delay, a) for a in ("cdf", "min_delay", "max_delay", "to_dict")):
        raise ValueError(
            f"The 'delay' parameter of {owner} must be UniformDelay(...), GammaDelay(...) or a "
            f"(low, high) pair. Got {delay!r} instead."
        )
    return delay


class CreditAssigner:
    """Bounded history of ``(t_k, f_k)`` and the credited features of a feedback time.

    Parameters
    ----------
    delay : UniformDelay, GammaDelay or (low, high), default UniformDelay(0.2, 0.8)
        The teacher's delay model.
    dt : float
        The control period: the default duration of a recorded step, seconds.
    slack : float, default 1.0
        Extra history kept beyond the longest delay (seconds), so that feedback published late
        with its true time (a recogniser's latency) still finds the steps it is about.

    Examples
    --------
    >>> ca = CreditAssigner(UniformDelay(0.2, 0.4), dt=0.1)
    >>> for k in range(5):
    ...     ca.record(0.1 * k, np.eye(5)[k])
    >>> ca.credit(0.5).round(3).tolist()      # steps at 0.1, 0.2 are 0.2-0.4 s before 0.5
    [0.0, 0.5, 0.5, 0.0, 0.0]
    """

    def __init__(self, delay=None, dt: float = 0.02, slack: float = 1.0):
        self.delay = _check_delay(delay, "CreditAssigner")
        try:
            self.dt = float(dt)
        except (TypeError, ValueError):
            self.dt = math.nan
        if not (math.isfinite(self.dt) and self.dt > 0):
            raise ValueError(f"The 'dt' parameter of CreditAssigner must be a float > 0. Got {dt!r} instead.")
        self.slack = float(slack)
        if not (math.isfinite(self.slack) and self.slack >= 0):
            raise ValueError(f"The 'slack' parameter of CreditAssigner must be a float >= 0. Got {slack!r} instead.")
        self.capacity = int(math.ceil((self.delay.max_delay + self.slack) / self.dt)) + 2
        self.n_features: int | None = None
        self._profiles: dict[int, tuple[int, int, np.ndarray]] = {}
        self._alloc_done = False
        self.clear()

    # ------------------------------------------------------------------ history
    def _alloc(self, n: int) -> None:
        self.n_features = n
        self._buf = np.zeros((2 * self.capacity, n))
        self._alloc_done = True

    def clear(self) -> None:
        """Forget the history (call at the end of an episode)."""
        cap = self.capacity
        self._pos = 0
        self._count = 0
        self._regular = 0  # how many of the newest steps are evenly spaced by dt, duration dt
        self._t_last = -math.inf
        # Per-step scalars in ring order (not doubled): Python lists are the cheapest to write.
        self._times = [-math.inf] * cap
        self._durs = [self.dt] * cap
        self._tags = [0] * cap
        if self._alloc_done:
            self._buf.fill(0.0)

    def __len__(self) -> int:
        return self._count

    def record(self, t: float, features: np.ndarray, tag: int = 0, dt: float | None = None) -> None:
        """Remember that the step starting at ``t`` (lasting ``dt``, default the ctor's) had
        ``features``; ``tag`` is an int kept with it (TAMER: the action index)."""
        if not self._alloc_done:
            self._alloc(int(np.shape(features)[0]))
        t = float(t)
        dur = self.dt if dt is None else float(dt)
        cap, p = self.capacity, self._pos
        buf = self._buf
        buf[p] = features
        buf[p + cap] = features
        self._times[p] = t
        self._durs[p] = dur
        self._tags[p] = tag
        self._pos = p + 1 if p + 1 < cap else 0
        if self._count < cap:
            self._count += 1
        if dur == self.dt and self._regular > 0 and abs(t - self._t_last - self.dt) <= 1e-6 * self.dt:
            self._regular += 1
        else:
            self._regular = 1 if dur == self.dt else 0
        self._t_last = t

    # ------------------------------------------------------------------ credit
    def _window(self) -> slice:
        """The newest ``capacity`` rows of the doubled buffer, oldest first (empty rows are 0)."""
        a = self._pos
        return slice(a, a + self.capacity)

    def _ordered(self, values: list) -> list:
        """A ring-ordered list in window order, oldest first."""
        p = self._pos
        return values[p:] + values[:p]

    def _profile(self, phase: float) -> tuple[int, int, np.ndarray]:
        """Weights by window position for regular steps, when ``t_f - t_newest == phase``;
        returned as the non-zero span ``(j0, j1, c[j0:j1])``."""
        key = round(phase * 1e9)
        hit = self._profiles.get(key)
        if hit is not None:
            return hit
        cap = self.capacity
        lag = phase + self.dt * np.arange(cap - 1, -1, -1)  # oldest .. newest
        c = self.delay.cdf(lag) - self.delay.cdf(lag - self.dt)
        nz = np.flatnonzero(c > 0)
        j0, j1 = (int(nz[0]), int(nz[-1]) + 1) if nz.size else (0, 0)
        if len(self._profiles) > 256:
            self._profiles.clear()
        hit = (j0, j1, np.ascontiguousarray(c[j0:j1]))
        self._profiles[key] = hit
        return hit

    def weights(self, t_f: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Credit of every stored step for a feedback at ``t_f``.

        Returns
        -------
        c : (n,) float array
            Weights, oldest step first (n = steps stored, at most ``capacity``).
        times : (n,) float array
            The steps' start times.
        tags : (n,) int array
        """
        n, cap = self._count, self.capacity
        times = np.array(self._ordered(self._times)[cap - n:], dtype=np.float64)
        durs = np.array(self._ordered(self._durs)[cap - n:], dtype=np.float64)
        tags = np.array(self._ordered(self._tags)[cap - n:], dtype=np.int64)
        lag = float(t_f) - times
        c = self.delay.cdf(lag) - self.delay.cdf(lag - durs)
        return c, times, tags

    def mass(self, t_f: float) -> float:
        """Total credit a feedback at ``t_f`` gives the stored steps (1 when fully covered)."""
        return float(self.weights(t_f)[0].sum())

    def credit(self, t_f: float, out: np.ndarray | None = None) -> np.ndarray:
        """The credited features ``f_cred = sum_k c_k f_k`` for a feedback at ``t_f``.

        Zeros when the history is empty (nothing to credit). ``out``: a float64 vector of
        ``n_features`` to write into (the learners' preallocated buffers)."""
        n = self._count
        if n == 0:
            if out is None:
                return np.zeros(self.n_features or 0)
            out.fill(0.0)
            return out
        if self._regular >= n:  # the hot path of `_span`, inlined
            phase = float(t_f) - self._t_last
            hit = self._profiles.get(round(phase * 1e9)) or self._profile(phase)
            a = self._pos
            return np.dot(hit[2], self._buf[a + hit[0]: a + hit[1]], out=out)
        rows, c = self._span(t_f)
        return np.dot(c, rows, out=out)

    def credit_by_tag(self, t_f: float, n_tags: int) -> np.ndarray:
        """Credited features split by tag: row ``a`` is ``sum_{k: tag_k = a} c_k f_k``.

        Returns an ``(n_tags, n_features)`` array (TAMER: one row per discrete action)."""
        if self._count == 0:
            return np.zeros((n_tags, self.n_features or 0))
        c, _, tags = self.weights(t_f)
        rows = self._buf[self._window()][self.capacity - self._count:]
        split = np.zeros((n_tags, c.size))  # one-hot of the tags, weighted by the credit
        split[tags, np.arange(c.size)] = c
        return split @ rows

    def _span(self, t_f: float) -> tuple[np.ndarray, np.ndarray]:
        """(rows, weights) over the steps with non-zero credit; cached profile when regular."""
        cap, n = self.capacity, self._count
        a = self._pos
        if self._regular >= n:
            j0, j1, c = self._profile(float(t_f) - self._t_last)
            # Empty slots (fewer than cap steps stored) are zero rows: they add nothing.
            return self._buf[a + j0: a + j1], c
        lag = float(t_f) - np.array(self._ordered(self._times), dtype=np.float64)
        c = self.delay.cdf(lag) - self.delay.cdf(lag - np.array(self._ordered(self._durs), dtype=np.float64))
        c[np.isnan(c)] = 0.0  # inf - inf: never-written slots when t_f is infinite
        return self._buf[a: a + cap], c

    def to_dict(self) -> dict:
        return {"type": "CreditAssigner", "delay": self.delay.to_dict(), "dt": self.dt, "slack": self.slack}

    def __repr__(self):
        return f"CreditAssigner(delay={self.delay!r}, dt={self.dt})"
