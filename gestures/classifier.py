"""Five SVMs, one per gesture (one-vs-rest), and a "none" decision.

Each gesture gets a linear SVM trained against everything else (the other gestures and the
"none" windows). A window is "none" when no gesture's score reaches ``threshold``; otherwise it
is the gesture with the highest score. Being linear, the five decisions are one matrix product
``X @ coef_.T + intercept_`` (REFERENCES.md: 0.002 ms against 1.1 ms for five RBF SVCs).

`decision_function` has one column per class in ``classes_``; the "none" column is the
constant ``threshold``, so ``argmax`` of the decision is always the prediction.
"""
from __future__ import annotations

import warnings

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.exceptions import ConvergenceWarning
from sklearn.svm import LinearSVC
from sklearn.utils.multiclass import check_classification_targets
from sklearn.utils.validation import check_is_fitted, validate_data

__all__ = ["GestureSVMs", "ThresholdedNone"]


class ThresholdedNone:
    """The "none" decision that `GestureSVMs` and `cnn.WindowCNN` share: a gesture score per
    gesture (``scores``), and "none" as a constant column at ``threshold``. A subclass names the
    attribute that marks it fitted and the dtype its input is validated to."""

    _fitted_attr = "coef_"
    _dtype = np.float64

    def _full_decision(self, X):
        check_is_fitted(self, self._fitted_attr)
        X = validate_data(self, X, reset=False, dtype=self._dtype)
        s = self.scores(X)
        D = np.empty((X.shape[0], len(self.classes_)))
        D[:, self._gesture_cols] = s
        if self._none_col is not None:
            D[:, self._none_col] = self.threshold
        return D

    def predict(self, X):
        """The gesture with the best score, or ``none_label`` when none reaches ``threshold``."""
        D = self._full_decision(X)  # first: unfitted raises NotFittedError, not AttributeError
        return self.classes_[np.argmax(D, axis=1)]


class GestureSVMs(ThresholdedNone, ClassifierMixin, BaseEstimator):
    """One linear SVM per gesture plus a thresholded "none".

    Parameters
    ----------
    C : float, default=1.0
        Regularisation of every SVM (smaller = smoother).
    threshold : float, default=0.0
        A window whose best gesture score is below this is ``none_label``. Only used when
        ``none_label`` is among the training labels.
    none_label : str, default="none"
        The label of windows that show no gesture.
    class_weight : "balanced", dict or None, default="balanced"
        "balanced": each one-vs-rest SVM weighs its two sides equally (a gesture is rare
        against the rest); a dict ``{label: weight}`` weighs the samples of each label.
    max_iter : int, default=5000
        Iterations of each LinearSVC.
    random_state : int, Generator or None, default=0
        Seed of the SVM solvers (their dual coordinate descent shuffles).

    Attributes
    ----------
    classes_ : ndarray
        Sorted labels seen in ``fit``.
    gestures_ : ndarray
        The labels that have an SVM (``classes_`` without ``none_label``).
    coef_ : (n_gestures, n_features) ndarray
    intercept_ : (n_gestures,) ndarray

    Examples
    --------
    >>> X = np.array([[0., 1], [0, 2], [3, 0], [4, 0], [0, 0], [.1, .1]])
    >>> y = ["up", "up", "down", "down", "none", "none"]
    >>> GestureSVMs(C=10).fit(X, y).predict([[0, 3], [5, 0], [0, 0]]).tolist()
    ['up', 'down', 'none']
    """

    def __init__(self, C=1.0, threshold=0.0, none_label="none", class_weight="balanced",
                 max_iter=5000, random_state=0):
        self.C = C
        self.threshold = threshold
        self.none_label = none_label
        self.class_weight = class_weight
        self.max_iter = max_iter
        self.random_state = random_state

    def fit(self, X, y):
        """Train one SVM per gesture label; returns self."""
        if isinstance(self.C, bool) or not isinstance(self.C, (int, float)) or not self.C > 0:
            raise ValueError(f"The 'C' parameter of GestureSVMs must be a number > 0. Got {self.C!r} instead.")
        if isinstance(self.threshold, bool) or not isinstance(self.threshold, (int, float)):
            raise ValueError(
                f"The 'threshold' parameter of GestureSVMs must be a number. Got {self.threshold!r} instead."
            )
        X, y = validate_data(self, X, y, dtype=np.float64)
        check_classification_targets(y)
        self.classes_ = np.unique(y)
        if len(self.classes_) < 2:
            raise ValueError(
                f"GestureSVMs needs at least 2 classes in y. Got {len(self.classes_)} class: {self.classes_.tolist()}."
            )
        self._has_none = bool(np.any(self.classes_ == self.none_label)) if self.classes_.dtype.kind in "OUS" else False
        self.gestures_ = self.classes_[self.classes_ != self.none_label] if self._has_none else self.classes_
        seed = self.random_state
        if isinstance(seed, np.random.Generator):
            seed = int(seed.integers(2 ** 31 - 1))
        cw = self.class_weight
        if not (cw is None or cw == "balanced" or isinstance(cw, dict)):
            raise ValueError(
                f"The 'class_weight' parameter of GestureSVMs must be 'balanced', a dict or None. Got {cw!r} instead."
            )
        # A dict weighs the original labels: it becomes per-sample weights of every binary SVM.
        sample_weight = np.array([cw.get(v, 1.0) for v in y], float) if isinstance(cw, dict) else None
        coefs, intercepts, n_iter = [], [], []
        for g in self.gestures_:
            target = (y == g).astype(int)
            svm = LinearSVC(C=self.C, class_weight=cw if cw == "balanced" else None,
                            max_iter=self.max_iter, random_state=seed, dual="auto")
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ConvergenceWarning)
                svm.fit(X, target, sample_weight=sample_weight)
            coefs.append(svm.coef_[0])
            intercepts.append(svm.intercept_[0])
            n_iter.append(int(np.max(svm.n_iter_)))
        self.coef_ = np.asarray(coefs)
        self.intercept_ = np.asarray(intercepts)
        self.n_iter_ = np.asarray(n_iter)
        self._prepare()
        return self

    def _prepare(self):
        """Column order of the full decision matrix (gestures, then none at its class index)."""
        self._gesture_cols = np.searchsorted(self.classes_, self.gestures_) if self.classes_.dtype.kind != "O" \
            else np.array([int(np.flatnonzero(self.classes_ == g)[0]) for g in self.gestures_])
        self._none_col = int(np.flatnonzero(self.classes_ == self.none_label)[0]) if self._has_none else None
        self._W = np.ascontiguousarray(self.coef_.T)

    def scores(self, X: np.ndarray) -> np.ndarray:
        """Raw gesture scores ``(n, n_gestures)`` — the one matrix product (no validation)."""
        return X @ self._W + self.intercept_

    def decision_function(self, X):
        """Per-class scores ``(n, n_classes)``; the none column is ``threshold``.
        For two classes, ``(n,)``: score of ``classes_[1]`` minus that of ``classes_[0]``."""
        D = self._full_decision(X)
        return D[:, 1] - D[:, 0] if len(self.classes_) == 2 else D

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.allow_nan = False
        return tags
