"""LBP histograms over a grid of cells of the normalised hand window (the paper's features).

A hand window is a square grey image (the tracked box resized to ``side x side``). Each pixel
gets its local binary pattern (scikit-image, ``P`` neighbours on a circle of radius ``R``); the
window is cut into ``grid`` cells and each cell contributes a histogram of its codes. Pixels of
value 0 are "not hand" (the pipeline blanks the background it subtracted) and are left out of
the histograms when ``mask_zero`` is set, so the features describe the hand's texture and
outline, not the wall behind it. Histograms are divided by the cell area (so the mass of a
cell is how much of it the hand fills — a coarse shape cue) and square-rooted (Hellinger), which
suits linear SVMs.

With ``hog_cell`` the histograms of oriented gradients of the window (cells of ``hog_cell``
pixels, 2 x 2-cell blocks, L2-Hys) follow the LBP histograms: the blanked background makes the
hand's outline a strong gradient, and the outline is what tells a raised finger from a fist
(measured on held-out renders, issue 5: `train-gestures --hog-cell 8` on 40 clips, two test sets
of other subjects and rooms: detection 49.5 % / 60.5 % -> 55.3 % / 54.8 %, false alarms 2.53 /
4.32 -> 0.42 / 2.16 per minute).

With ``ternary`` the codes are local ternary patterns (Tan and Triggs, 2010): a neighbour sets
a bit of the upper code when it is at least ``ternary`` grey levels brighter than the centre,
of the lower code when that much darker, and neither within it, so the sensor noise of a dim
camera no longer flips bits on the flat parts of the hand. Measured (issue 5, `train-gestures
--ternary 3` on 40 clips, five held-out sets of other seeds, 601 segments in 25.6 minutes,
pooled): at the threshold cross-validation picks, as LBP (67.5 % against 67.0 % of the
gestures, 8.1 against 7.8 false alarms per minute); at stricter "none" thresholds 2-8 points
more at equal false alarms between 0.5 and 4 per minute (at threshold 1: 49.7 % with 1.76 per
minute, where LBP's curve, interpolated, gives 41.5 %; LBP at 1: 39.2 % with 1.53).
"""
from __future__ import annotations

import math
import warnings

import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.utils.validation import check_is_fitted, validate_data

from . import _lbp

__all__ = ["LBPTransformer", "lbp_bins"]

_METHODS = ("uniform", "nri_uniform", "default", "ror")
_HOG_BINS = 9


def lbp_bins(P: int, method: str) -> int:
    """Number of distinct codes ``local_binary_pattern`` yields for ``P`` and ``method``."""
    if method == "uniform":
        return P + 2
    if method == "nri_uniform":
        return P * (P - 1) + 3
    return 2 ** P


class LBPTransformer(TransformerMixin, BaseEstimator):
    """Windows -> concatenated per-cell LBP histograms.

    Parameters
    ----------
    P : int, default=8
        Circularly symmetric neighbours.
    R : float, default=1.0
        Radius of the circle.
    method : {"nri_uniform", "uniform", "default", "ror"}, default="nri_uniform"
        scikit-image's LBP variant. "nri_uniform" (59 codes for P=8) keeps the edge direction,
        which tells "pointing up" from "pointing down"; "uniform" is rotation invariant.
    grid : (rows, cols), default=(4, 4)
        Cells of the window.
    window_shape : (height, width) or None, default=None
        Shape of one window when X rows are flattened images. None: square if the row length
        is a perfect square, else a single row.
    mask_zero : bool, default=True
        Leave pixels of value 0 out of the histograms (the blanked background).
    hog_cell : int, default=0
        Side (pixels) of the cells of the HOG appended to the LBP histograms (9 unsigned
        orientation bins, 2 x 2-cell blocks, L2-Hys normalised); 0: LBP only (the paper's).
    ternary : float, default=0.0
        Local ternary patterns (Tan and Triggs, 2010) with this threshold (grey levels): each
        pixel gets two codes, one with a bit for each neighbour >= centre + ternary, one for
        each neighbour <= centre - ternary, histogrammed apart (twice the features); a neighbour
        within the threshold of the centre sets neither bit, so sensor noise smaller than it
        changes no code. 0: LBP (the paper's). Needs ``P`` <= 16.

    Attributes
    ----------
    window_shape_ : (int, int)
        The window shape used.
    n_features_in_ : int
        Pixels per window.

    Examples
    --------
    >>> import numpy as np
    >>> X = np.random.default_rng(0).integers(1, 256, (2, 32 * 32))
    >>> LBPTransformer(grid=(2, 2)).fit_transform(X).shape
    (2, 236)
    """

    def __init__(self, P=8, R=1.0, method="nri_uniform", grid=(4, 4), window_shape=None,
                 mask_zero=True, hog_cell=0, ternary=0.0):
        self.P = P
        self.R = R
        self.method = method
        self.grid = grid
        self.window_shape = window_shape
        self.mask_zero = mask_zero
        self.hog_cell = hog_cell
        self.ternary = ternary

    def _validate_params(self):
        if isinstance(self.P, bool) or not isinstance(self.P, (int, np.integer)) or self.P < 1:
            raise ValueError(f"The 'P' parameter of LBPTransformer must be an int >= 1. Got {self.P!r} instead.")
        if isinstance(self.R, bool) or not isinstance(self.R, (int, float)) or self.R <= 0:
            raise ValueError(f"The 'R' parameter of LBPTransformer must be a number > 0. Got {self.R!r} instead.")
        if self.method not in _METHODS:
            raise ValueError(
                f"The 'method' parameter of LBPTransformer must be one of {_METHODS}. Got {self.method!r} instead."
            )
        g = self.grid
        if (not isinstance(g, (tuple, list)) or len(g) != 2
                or not all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) and v >= 1 for v in g)):
            raise ValueError(
                f"The 'grid' parameter of LBPTransformer must be a pair of ints >= 1. Got {g!r} instead."
            )
        c = self.hog_cell
        if isinstance(c, bool) or not isinstance(c, (int, np.integer)) or c < 0:
            raise ValueError(
                f"The 'hog_cell' parameter of LBPTransformer must be an int >= 0 (0: no HOG). Got {c!r} instead."
            )

        t = self.ternary
        if isinstance(t, bool) or not isinstance(t, (int, float, np.integer, np.floating)) or not 0 <= t < 256:
            raise ValueError(
                f"The 'ternary' parameter of LBPTransformer must be a number in [0, 256) (0: LBP). Got {t!r} instead."
            )
        if t and self.P > _lbp.MAX_P:
            raise ValueError(
                f"LBPTransformer: ternary patterns need P <= {_lbp.MAX_P} neighbours. Got P={self.P}."
            )

    def _shape_for(self, n):
        if self.window_shape is not None:
            h, w = self.window_shape
            if h * w != n:
                raise ValueError(
                    f"LBPTransformer: window_shape {tuple(self.window_shape)} holds {h * w} pixels "
                    f"but X has {n} features per row."
                )
            return int(h), int(w)
        side = math.isqrt(n)
        return (side, side) if side * side == n else (1, n)

    def fit(self, X, y=None):
        """Check the parameters and fix the window shape from X."""
        self._validate_params()
        X = self._check_X(X, reset=True)
        self.window_shape_ = self._shape_for(X.shape[1])
        self._prepare()
        return self

    def _check_X(self, X, reset):
        X = np.asarray(X) if not hasattr(X, "shape") and not hasattr(X, "__array__") else X
        if hasattr(X, "ndim") and X.ndim == 3:  # a stack of images
            X = np.asarray(X).reshape(len(X), -1)
        return validate_data(self, X, reset=reset, dtype="numeric", ensure_min_samples=1)

    def _prepare(self):
        h, w = self.window_shape_
        rows, cols = (min(int(self.grid[0]), h), min(int(self.grid[1]), w))
        self._bins = lbp_bins(int(self.P), self.method)
        cy = (np.arange(h) * rows) // h
        cx = (np.arange(w) * cols) // w
        self._cell = (cy[:, None] * cols + cx[None, :]).ravel()
        self._n_cells = rows * cols
        self._area = np.bincount(self._cell, minlength=self._n_cells).astype(np.float64)
        # One bincount over (cell, code) pairs gives every cell's histogram at once.
        self._offset = self._cell * self._bins
        # The compiled LBP (`_lbp`, scikit-image's codes) with its tables for this window shape.
        self._hist = np.empty(self._n_cells * self._bins)
        lower = 1 if self.ternary else 0
        self._hist_lo = np.empty(lower * self._hist.size)
        self._area_per_bin = np.tile(np.repeat(self._area, self._bins), 1 + lower)
        self._lbp = None
        if int(self.P) <= _lbp.MAX_P:
            rows_, drs, cols_, dcs, pad = _lbp.neighbour_tables((h, w), int(self.P), float(self.R))
            self._lbp = (np.zeros((h + 2 * pad, w + 2 * pad)), rows_, drs, cols_, dcs, pad,
                         _lbp.code_table(int(self.P), self.method), self._offset.astype(np.int64),
                         np.empty(h * w, np.int64), np.empty(lower * h * w, np.int64))
            self._describe_lbp(np.ones((h, w), np.uint8))  # compiled (or loaded) now, not mid-stream
        self._hog = None
        c = int(self.hog_cell)
        if c:
            ny, nx = h // c, w // c
            if ny < 2 or nx < 2:
                raise ValueError(
                    f"LBPTransformer: hog_cell={c} leaves fewer than 2 x 2 cells in a {h}x{w} window "
                    f"(2 x 2-cell blocks need them); use hog_cell <= {min(h, w) // 2} or 0."
                )
            ry = (np.arange(ny * c) // c)[:, None]
            rx = (np.arange(nx * c) // c)[None, :]
            self._hog = (ny, nx, ((ry * nx + rx) * _HOG_BINS).ravel())

    @property
    def n_output_features(self) -> int:
        check_is_fitted(self, "window_shape_")
        n = self._n_cells * self._bins * (2 if self.ternary else 1)
        if self._hog is not None:
            ny, nx, _ = self._hog
            n += (ny - 1) * (nx - 1) * 4 * _HOG_BINS
        return n

    def _hog_of(self, window):
        """HOG of one window: per-cell orientation histograms weighted by the gradient
        magnitude, normalised over each 2 x 2-cell block (L2-Hys)."""
        import cv2

        ny, nx, offset = self._hog
        c = int(self.hog_cell)
        img = np.asarray(window[:ny * c, :nx * c], dtype=np.float32)
        gx = cv2.Sobel(img, cv2.CV_32F, 1, 0, ksize=1)
        gy = cv2.Sobel(img, cv2.CV_32F, 0, 1, ksize=1)
        mag, ang = cv2.cartToPolar(gx, gy, angleInDegrees=True)
        b = (ang.ravel() * (_HOG_BINS / 180.0)).astype(np.intp) % _HOG_BINS  # unsigned
        cells = np.bincount(offset + b, weights=mag.ravel(), minlength=ny * nx * _HOG_BINS)
        cells = cells.reshape(ny, nx, _HOG_BINS)
        blocks = np.concatenate([cells[:-1, :-1], cells[1:, :-1], cells[:-1, 1:], cells[1:, 1:]], axis=2)
        blocks /= np.sqrt(np.einsum("ijk,ijk->ij", blocks, blocks) + 1e-3)[:, :, None]
        np.minimum(blocks, 0.2, out=blocks)
        blocks /= np.sqrt(np.einsum("ijk,ijk->ij", blocks, blocks) + 1e-3)[:, :, None]
        return blocks.ravel()

    def _describe_lbp(self, window: np.ndarray) -> np.ndarray:
        """The per-cell LBP code counts of one window of ``window_shape_`` (a fresh array; with
        ``ternary``, the upper codes' counts, then the lower codes')."""
        hist = self._hist
        if self._lbp is None:  # more neighbours than the compiled path takes: scikit-image itself
            from skimage.feature import local_binary_pattern

            codes = local_binary_pattern(window, self.P, self.R, self.method).astype(np.intp).ravel()
            idx = self._offset + codes
            if self.mask_zero:
                idx = idx[window.ravel() != 0]
            return np.bincount(idx, minlength=hist.size).astype(np.float64)
        padded, rows, drs, cols, dcs, pad, table, offset, bits, bits_lo = self._lbp
        _lbp.lbp_histograms(window, padded, rows, drs, cols, dcs, pad, table, offset,
                            bool(self.mask_zero), bits, hist, float(self.ternary), bits_lo,
                            self._hist_lo)
        if self.ternary:
            return np.concatenate([hist, self._hist_lo])
        return hist.copy()

    def describe(self, window: np.ndarray) -> np.ndarray:
        """Features of one clean window ``(h, w)`` uint8 (no validation: the pipeline's fast path)."""
        if window.shape != self.window_shape_:
            raise ValueError(
                f"LBPTransformer.describe: a window of shape {window.shape}; this transformer was "
                f"fitted on windows of shape {self.window_shape_}."
            )
        hist = self._describe_lbp(window)
        hist /= self._area_per_bin
        np.sqrt(hist, out=hist)
        if self._hog is None:
            return hist
        return np.concatenate([hist, self._hog_of(window)])

    def transform(self, X):
        """Features ``(n_samples, n_cells * n_codes)`` of windows given as flattened rows
        (or an ``(n, h, w)`` stack)."""
        check_is_fitted(self, "window_shape_")
        X = self._check_X(X, reset=False)
        if not np.issubdtype(X.dtype, np.number):
            X = X.astype(np.float64)
        out = np.empty((X.shape[0], self.n_output_features))
        integral = np.issubdtype(X.dtype, np.integer) or (
            np.all(np.isfinite(X)) and np.array_equal(X, np.round(X)) and X.min() >= 0 and X.max() <= 255
        )
        with warnings.catch_warnings():
            # Floating images are fine for us: LBP only compares neighbours.
            warnings.simplefilter("ignore")
            for i, row in enumerate(X):
                # A fresh array: skimage's kernel needs writable memory (X may be a read-only memmap).
                img = np.array(row.reshape(self.window_shape_), dtype=np.uint8 if integral else np.float64)
                out[i] = self.describe(img)
        return out

    def __getstate__(self):
        # The compiled path's scratch buffers are rebuilt on unpickling, not carried: an
        # unpickled copy (from a read-only memmap, say) must own writable ones.
        state = dict(super().__getstate__())  # a copy: object's is the live __dict__
        for name in ("_lbp", "_hist", "_hist_lo"):
            state.pop(name, None)
        return state

    def __setstate__(self, state):
        super().__setstate__(state)
        if hasattr(self, "window_shape_"):
            self._prepare()

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.allow_nan = False
        return tags
