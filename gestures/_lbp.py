"""Compiled (numba) LBP histograms: scikit-image's ``local_binary_pattern``, code for code.

`LBPTransformer.describe` runs once per tracked window and frame, and scikit-image's LBP took
~0.55 ms of it on a 48 x 48 window (every neighbour of every pixel interpolated with its bounds
checked): most of the recogniser's time per frame. This is the same computation: the same
neighbour offsets ``round(-R sin(2 pi p / P), 5)``, ``round(R cos(2 pi p / P), 5)``, the same
bilinear interpolation in float64 with zeros outside the window, operation for operation, the
same ``neighbour - centre >= 0`` bits and the codes scikit-image gives them for "default",
"ror", "uniform" and "nri_uniform" (`code_table`). What differs is the bookkeeping: the
interpolation's rows, columns and weights are computed once per row and column, not per pixel;
a neighbour on the pixel grid is read, not interpolated (its weights are 0, so the
interpolation returns the pixel exactly); the window is zero-padded instead of bounds-checked;
the per-cell histograms are counted in the same call. The tests compare its counts with
scikit-image's on random, tie-heavy, blanked and constant windows: equal, not close. Windows
with more than `MAX_P` neighbours go to scikit-image itself.
"""
from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["MAX_P", "code_table", "lbp_histograms", "neighbour_tables"]

MAX_P = 16
"""Most neighbours the compiled path takes (its code table has ``2**P`` entries); scikit-image
itself computes larger ``P``."""


def neighbour_tables(shape, P: int, R: float):
    """Per row and per column of a ``shape`` window, for each of the ``P`` neighbours: the two
    rows (columns) the interpolation reads, shifted by the zero padding, and the weight of the
    second, exactly as scikit-image computes them for each pixel.

    Returns ``(rows, drs, cols, dcs, pad)``: int arrays (P, h, 2) and (P, w, 2), float arrays
    (P, h) and (P, w), and the padding width.
    """
    h, w = shape
    k = np.arange(P, dtype=np.double)
    rp = np.round(-R * np.sin(2 * np.pi * k / P), 5)
    cp = np.round(R * np.cos(2 * np.pi * k / P), 5)
    pad = int(np.ceil(R)) + 1
    rows, drs = _axis_tables(rp, h, pad)
    cols, dcs = _axis_tables(cp, w, pad)
    return rows, drs, cols, dcs, pad


def _axis_tables(offsets, n, pad):
    where = np.arange(n, dtype=np.double)[None, :] + offsets[:, None]  # r + rp[i], as skimage adds
    lo = np.floor(where)
    hi = np.ceil(where)
    idx = np.stack([lo, hi], axis=-1).astype(np.intp) + pad
    return idx, where - lo


def code_table(P: int, method: str) -> np.ndarray:
    """``table[v]``: the ``method`` code of the neighbour bits ``v`` (bit ``i`` set when
    neighbour ``i`` is >= the centre), for every ``v < 2**P``, as scikit-image assigns them."""
    v = np.arange(2 ** P)
    bits = (v[:, None] >> np.arange(P)[None, :]) & 1
    if method == "default":
        return v.astype(np.int64)
    if method == "ror":  # the smallest of the P rotations
        rot = [(v >> k) | ((v << (P - k)) & (2 ** P - 1)) for k in range(P)]
        return np.min(rot, axis=0).astype(np.int64)
    changes = np.count_nonzero(bits[:, :-1] != bits[:, 1:], axis=1)  # not across the wrap
    n_ones = bits.sum(axis=1)
    if method == "uniform":
        return np.where(changes <= 2, n_ones, P + 1).astype(np.int64)
    # nri_uniform: 0 and P (P - 1) + 1 for the constant patterns, P (P - 1) + 2 for the
    # non-uniform ones, else 1 + (n_ones - 1) P + the rotation from the first one / first zero
    first_one = np.argmax(bits == 1, axis=1)
    first_zero = np.argmax(bits == 0, axis=1)
    rot = np.where(first_one == 0, n_ones - first_zero, P - first_one)
    code = 1 + (n_ones - 1) * P + rot
    code = np.where(n_ones == 0, 0, np.where(n_ones == P, P * (P - 1) + 1, code))
    return np.where(changes <= 2, code, P * (P - 1) + 2).astype(np.int64)


@njit(cache=True, nogil=True)
def lbp_histograms(window, padded, rows, drs, cols, dcs, pad, table, offset, mask_zero, bits, hist,
                   t, bits_lo, hist_lo):  # pragma: no cover - compiled
    """Count the LBP code of every pixel of ``window`` into ``hist[offset[pixel] + code]``.

    ``padded``: a float64 scratch of shape ``(h + 2 pad, w + 2 pad)`` whose border is zero
    (scikit-image's constant mode with cval 0); ``rows``, ``drs``, ``cols``, ``dcs``, ``pad``:
    from `neighbour_tables`; ``table``: from `code_table`; ``offset``: the (h w,) first bin of
    each pixel's cell; ``mask_zero``: leave pixels of value 0 out; ``bits``: (h w,) int64
    scratch. ``hist`` is zeroed first.

    With ``bits_lo`` and ``hist_lo`` the sizes of ``bits`` and ``hist`` (local ternary patterns,
    threshold ``t`` > 0), a bit of the upper code is set when the neighbour is >= centre + t and
    one of the lower code (counted into ``hist_lo``) when it is <= centre - t. With empty ones
    and ``t`` = 0, the codes are scikit-image's LBP.
    """
    h, w = window.shape
    P = rows.shape[0]
    W = padded.shape[1]
    flat = padded.ravel()
    for r in range(h):
        for c in range(w):
            flat[(r + pad) * W + c + pad] = window[r, c]
    lower = bits_lo.shape[0] > 0
    for k in range(h * w):
        bits[k] = 0
        if lower:
            bits_lo[k] = 0
    for i in range(P):  # neighbour by neighbour: rows of contiguous reads, no branch per bit
        on_grid = True
        for r in range(h):
            if drs[i, r] != 0.0:
                on_grid = False
        for c in range(w):
            if dcs[i, c] != 0.0:
                on_grid = False
        for r in range(h):
            o0 = rows[i, r, 0] * W
            o1 = rows[i, r, 1] * W
            dr = drs[i, r]
            centre = (r + pad) * W + pad
            base = r * w
            if on_grid:  # both weights 0: the interpolation returns the pixel itself, exactly
                for c in range(w):
                    d = flat[o0 + cols[i, c, 0]] - flat[centre + c]
                    bits[base + c] |= np.int64(d >= t) << i
                    if lower:
                        bits_lo[base + c] |= np.int64(-d >= t) << i
                continue
            for c in range(w):
                c0 = cols[i, c, 0]
                c1 = cols[i, c, 1]
                dc = dcs[i, c]
                top = (1 - dc) * flat[o0 + c0] + dc * flat[o0 + c1]
                bottom = (1 - dc) * flat[o1 + c0] + dc * flat[o1 + c1]
                d = (1 - dr) * top + dr * bottom - flat[centre + c]
                bits[base + c] |= np.int64(d >= t) << i
                if lower:
                    bits_lo[base + c] |= np.int64(-d >= t) << i
    for k in range(hist.shape[0]):
        hist[k] = 0.0
        if lower:
            hist_lo[k] = 0.0
    for r in range(h):
        for c in range(w):
            if mask_zero and window[r, c] == 0:
                continue
            k = r * w + c
            hist[offset[k] + table[bits[k]]] += 1.0
            if lower:
                hist_lo[offset[k] + table[bits_lo[k]]] += 1.0
