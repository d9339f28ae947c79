"""The paper's Table 1 metrics: AP (average final performance) and EC (episodes to convergence).

The paper defines AP ("average of final performance of the last 5 episodes") but not EC. Two
definitions are offered; reports give both:

- :func:`episodes_to_convergence` (``"band"``, the default): the first episode from which every
  return stays within ``tol`` (10 %) of AP. Strict: one late collapse pushes EC past it.
- :func:`episodes_to_threshold` (``"smoothed"``): the first episode k at which the mean of the
  five episodes k..k+4 reaches ``frac`` (90 %) of AP — a smoothed-curve crossing of the kind
  Leottau's code (ref. [18]) uses, with the window looking forward so that a curve that jumps to
  its plateau at episode k gets EC = k: robust to a single bad episode, blind to a late collapse.

Episodes are numbered from 1, as in the paper's plots.
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

__all__ = [
    "average_performance",
    "episodes_to_convergence",
    "episodes_to_threshold",
    "first_episode_reaching",
]


def _returns(returns: Sequence[float], name: str = "returns") -> np.ndarray:
    r = np.asarray(returns, dtype=float)
    if r.ndim != 1 or r.size == 0:
        raise ValueError(f"{name} must be a non-empty 1-D sequence of numbers. Got shape {r.shape}.")
    if not np.all(np.isfinite(r)):
        raise ValueError(f"{name} must be finite; episode(s) {list(np.flatnonzero(~np.isfinite(r)) + 1)} are not.")
    return r


def average_performance(returns: Sequence[float], last: int = 5) -> float:
    """AP: mean of the last ``last`` returns (all of them if there are fewer).

    Examples
    --------
    >>> average_performance([1, 2, 3, 4, 5, 6, 7], last=5)
    5.0
    """
    if not isinstance(last, (int, np.integer)) or last < 1:
        raise ValueError(f"The 'last' parameter must be an int >= 1. Got {last!r} instead.")
    r = _returns(returns)
    return float(r[-last:].mean())


def episodes_to_convergence(returns: Sequence[float], tol: float = 0.10, last: int = 5) -> int | None:
    """EC ("band"): first episode (1-based) from which every return is within ``tol`` of AP.

    ``|r_k - AP| <= tol * |AP|`` for every episode k from EC on; None when even the last
    episode is outside the band (the curve has not settled).

    Examples
    --------
    >>> episodes_to_convergence([10, 50, 100, 95, 100, 102, 98])
    3
    """
    if not (isinstance(tol, (int, float)) and 0 <= tol and math.isfinite(tol)):
        raise ValueError(f"The 'tol' parameter must be a number >= 0. Got {tol!r} instead.")
    r = _returns(returns)
    ap = average_performance(r, last)
    outside = np.abs(r - ap) > tol * abs(ap)
    idx = np.flatnonzero(outside)
    if not idx.size:
        return 1
    return int(idx[-1] + 2) if idx[-1] + 1 < r.size else None


def episodes_to_threshold(returns: Sequence[float], frac: float = 0.90, window: int = 5,
                          last: int = 5) -> int:
    """EC ("smoothed"): first episode k whose forward moving average reaches ``frac`` of AP.

    The moving average at episode k is the mean of episodes ``k .. min(k + window - 1, n)``.
    For a negative AP the threshold is AP / frac (so "90 %" stays the harder side). Always
    defined: the last window's mean is AP when ``window == last``.

    Examples
    --------
    >>> episodes_to_threshold([0, 100, 100, 100, 100, 100], window=2)
    2
    """
    if not (isinstance(frac, (int, float)) and 0 < frac <= 1):
        raise ValueError(f"The 'frac' parameter must be in (0, 1]. Got {frac!r} instead.")
    if not isinstance(window, (int, np.integer)) or window < 1:
        raise ValueError(f"The 'window' parameter must be an int >= 1. Got {window!r} instead.")
    r = _returns(returns)
    ap = average_performance(r, last)
    csum = np.concatenate([[0.0], np.cumsum(r)])
    start = np.arange(r.size)
    stop = np.minimum(start + window, r.size)
    smooth = (csum[stop] - csum[start]) / (stop - start)
    threshold = frac * ap if ap >= 0 else ap / frac
    hit = np.flatnonzero(smooth >= threshold - 1e-12 * abs(threshold))
    return int(hit[0] + 1) if hit.size else int(r.size)


def first_episode_reaching(returns: Sequence[float], level: float) -> int | None:
    """First episode (1-based) whose return is at least ``level``; None if none does.

    Examples
    --------
    >>> first_episode_reaching([10, 5000, 20], 5000)
    2
    """
    r = _returns(returns)
    hit = np.flatnonzero(r >= level)
    return int(hit[0] + 1) if hit.size else None
