"""Compiled (numba) inner loops: the RBF features of every learner and SARSA(lambda)'s update.

Table 1's sessions are tens of millions of control steps (a cart-pole SARSA(lambda) run alone
is 0.25-1.3 M); in numpy every step is ~10 calls on arrays of 256 to 3,125 floats, and the
calls' fixed cost, not the arithmetic, is most of the learners' time. These functions do the
same arithmetic in one pass each:

- `rbf_into`: the normalised separable RBF features (`RBFFeatures._one`'s fast path: the
  exponentials ``exp(x B + G)`` on its domain and their outer product), into a given buffer;
- `sarsa_step`: Q(s, a), Q(s', .), the replacing-trace update and ``w += alpha delta e``.

They follow the numpy formulas but not numpy's order of summation (BLAS sums in its own order),
so they agree with a numpy evaluation to rounding (~1e-16 relative), not bit for bit; a long
run, being chaotic, then follows another but equally likely trajectory from the same seed.
Random draws stay in Python (the learners' ``np.random.Generator``), in the same order.

Imported on first use (numba's import costs ~0.5 s); compiled then and cached on disk
(``cache=True``), so later processes load the machine code (~5 s to compile on a new machine).
"""
from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["rbf_into", "sarsa_step"]


@njit(cache=True, nogil=True)
def rbf_into(x, B, G, mids, shift, lo, hi, m, out):  # pragma: no cover - compiled
    """Normalised separable RBF features of ``x`` into ``out``; False if outside the fast domain.

    ``B``, ``G`` (d, k): the per-dimension exponents' tables of `RBFFeatures`; ``lo``, ``hi``
    (d,): its fast domain; ``m`` (d, k): scratch. ``out`` gets the C-ordered outer product of the
    per-dimension memberships divided by their total (the features sum to 1).
    """
    d, k = B.shape
    for a in range(d):
        v = x[a]
        if not (lo[a] <= v <= hi[a]):  # NaN fails too
            return False
    total = 1.0
    for a in range(d):
        v = x[a] - mids[a] if shift else x[a]
        s = 0.0
        for j in range(k):
            e = np.exp(v * B[a, j] + G[a, j])
            m[a, j] = e
            s += e
        total *= s
    if not (1e-250 <= total <= 1e250):
        return False
    out[0] = 1.0 / total
    n = 1
    for a in range(d):  # expand out[:n] by m[a] into out[:n k], from the back (in place)
        for i in range(n - 1, -1, -1):
            v = out[i]
            base = i * k
            for j in range(k - 1, -1, -1):
                out[base + j] = v * m[a, j]
        n *= k
    return True


@njit(cache=True, nogil=True, inline="always")
def _dot(a, b):  # pragma: no cover - compiled
    """a . b with four running sums (fixed order, so deterministic; four chains, not one)."""
    n = a.shape[0]
    s0 = s1 = s2 = s3 = 0.0
    k = 0
    while k + 4 <= n:
        s0 += a[k] * b[k]
        s1 += a[k + 1] * b[k + 1]
        s2 += a[k + 2] * b[k + 2]
        s3 += a[k + 3] * b[k + 3]
        k += 4
    while k < n:
        s0 += a[k] * b[k]
        k += 1
    return (s0 + s1) + (s2 + s3)


@njit(cache=True, nogil=True)
def sarsa_step(wt, f, i, r, x2, f2, values, params, bg, dom, m):  # pragma: no cover - compiled
    """One SARSA(lambda) update in place; returns ``(a', number of greedy ties)``.

    ``wt`` (2, n_actions, n_features): the weights ``w`` and the traces ``e``; ``f``: f(s);
    ``params``: ``[has_next, decay, alpha, gamma, explore, shift]``; ``bg`` (2, d, k) and
    ``dom`` (3, d): `rbf_into`'s ``B, G`` and ``mids, lo, hi``; ``m``: its scratch.

    ``has_next`` 1: ``f2`` gets f(x2) (``-2`` is returned, nothing changed, when x2 is off the
    fast domain: the caller computes f2 itself and calls again with 2); 2: ``f2`` already holds
    f(x2). Then ``values = w f2`` before the update, and a' is ``explore`` if >= 0 (an
    exploratory level the caller drew), else the greedy level (the first of the ties; the
    caller re-draws among several, which leaves the target unchanged: tied values are equal).
    ``e *= decay``, ``e_i = max(e_i, f)``, ``w += alpha (r + gamma Q(s', a') - Q(s, a_i)) e``.
    ``has_next`` 0 (terminal, or no next state): the target is r and a' is -1.
    """
    has_next = int(params[0])
    if has_next == 1:
        if not rbf_into(x2, bg[0], bg[1], dom[0], params[5] != 0.0, dom[1], dom[2], m, f2):
            return -2, 0
    w = wt[0]
    traces = wt[1]
    n_a = w.shape[0]
    q = _dot(w[i], f)
    target = r
    j = -1
    ties = 0
    if has_next:
        for a in range(n_a):
            values[a] = _dot(w[a], f2)
        explore = int(params[4])
        if explore >= 0:
            j = explore
        else:
            j = 0
            top = values[0]
            ties = 1
            for a in range(1, n_a):
                if values[a] > top:
                    top, j, ties = values[a], a, 1
                elif values[a] == top:
                    ties += 1
        target = r + params[3] * values[j]
    decay = params[1]
    c = params[2] * (target - q)
    n_f = w.shape[1]
    for a in range(n_a):
        wa = w[a]
        ea = traces[a]
        if a == i:
            for k in range(n_f):
                e = ea[k] * decay
                if f[k] > e:
                    e = f[k]
                ea[k] = e
                wa[k] += c * e
        else:
            for k in range(n_f):
                e = ea[k] * decay
                ea[k] = e
                wa[k] += c * e
    return j, ties


def warm_up() -> None:
    """Compile (or load from the disk cache) both functions for the argument types the learners
    pass, so that a live session's clock does not start while numba compiles (~5 s on a new
    machine, ~0.3 s from the cache).

    A disk cache this process cannot load is dropped and the functions compiled again. numba
    keys its cache by this file, but the machine code it stores names the module that compiled
    it: code cached by a process that imported the file under another name (``learning._compiled``,
    from a shell in the checkout's folder) fails to load elsewhere with ``No module named
    'learning'``, and every session would fail with it.
    """
    try:
        _call_both()
    except Exception as exc:  # noqa: BLE001 - numba raises whatever unpickling the cache raised
        for function in (rbf_into, sarsa_step):
            function._cache.flush()  # numba's on-disk index for this function: forget every entry
        try:
            _call_both()
        except Exception as again:
            raise RuntimeError(
                f"handcoach.learning._compiled: numba could neither load its cache in {_cache_dir()} "
                f"({type(exc).__name__}: {exc}) nor compile the learners' inner loops "
                f"({type(again).__name__}: {again}); remove that folder and try again.") from again


def _cache_dir() -> str:
    """The folder of numba's disk cache for this file (numba's private attribute; a fallback)."""
    return str(getattr(getattr(rbf_into, "_cache", None), "_cache_path", "__pycache__ beside this file"))


def _call_both() -> None:
    tables = np.zeros((2, 1, 2))
    dom = np.array([[0.0], [-1.0], [1.0]])
    wt = np.zeros((2, 2, 2))
    f = np.full((2, 2), 0.5)
    scratch = np.empty((1, 2))
    x = np.zeros(1)
    rbf_into(x, tables[0], tables[1], dom[0], False, dom[1], dom[2], scratch, f[1])
    sarsa_step(wt, f[0], 0, 0.0, x, f[1], np.zeros(2), np.array([1.0, 0.9, 0.1, 0.9, -1.0, 0.0]),
               tables, dom, scratch)
