"""LBP histograms over a grid of cells of the normalised hand window (the paper's features).

A hand window is a square grey image (the tracked box resized to ``side x side``). Each pixel
gets its local binary pattern (scikit-image, ``P`` neighbours on a circle of radius ``R``); the
window is cut into ``grid`` cells and each cell contributes a histogram of its codes. Pixels of
value 0 are "not hand" (the pipeline blanks the background it subtracted) and are left out of
the histograms when ``mask_zero`` is set, so the features describe the hand's texture and
outline, not the wall behind it. Histograms are divided by the cell area (so the mass of a
cell is how much of it the hand fills — a coarse shape cue) and square-rooted (Hellinger), which
suits linear SVMs.
"""
from __future__ import annotations

import math
import warnings

import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.utils.validation import check_is_fitted, validate_data

__all__ = ["LBPTransformer", "lbp_bins"]

_METHODS = ("uniform", "nri_uniform", "default", "ror")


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
                 mask_zero=True):
        self.P = P
        self.R = R
        self.method = method
        self.grid = grid
        self.window_shape = window_shape
        self.mask_zero = mask_zero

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

    @property
    def n_output_features(self) -> int:
        check_is_fitted(self, "window_shape_")
        return self._n_cells * self._bins

    def describe(self, window: np.ndarray) -> np.ndarray:
        """Features of one clean window ``(h, w)`` uint8 (no validation: the pipeline's fast path)."""
        from skimage.feature import local_binary_pattern

        codes = local_binary_pattern(window, self.P, self.R, self.method).astype(np.intp).ravel()
        idx = self._offset + codes
        if self.mask_zero:
            idx = idx[window.ravel() != 0]
        hist = np.bincount(idx, minlength=self._n_cells * self._bins).astype(np.float64)
        hist /= np.repeat(self._area, self._bins)
        return np.sqrt(hist, out=hist)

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

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.allow_nan = False
        return tags
