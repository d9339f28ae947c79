"""A small convolutional network over the hand window: `WindowCNN`, and `PixelWindow` to feed it.

The paper reads the hand window through LBP histograms and one linear SVM per gesture
(`descriptor`, `classifier`); that pair is the default. `WindowCNN` is the opt-in alternative
(``train-gestures --classifier cnn``): three 3 x 3/5 x 5 convolutions with max pooling and two
dense layers, learnt from the windows' pixels with PyTorch, over the same tracked, background-
blanked windows, behind the same decoder. Measured on held-out renders (issue 5: trained on the
40 default clips, `evaluate-gestures` on five sets of other seeds, 245 segments in 11.1 minutes,
pooled): at the threshold its cross-validation chose, 68.4 % of the gestures detected with 4.95
false alarms per minute, against the SVMs' 66.5 % with 8.28; at equal false alarms between 2
and 8 per minute 4-6 points more (at about 4 per minute 64.6 % against 60.7 %), about what the
SVMs gain from five times the training clips; at 0.8 per minute 1 point. It costs speed: 0.56
ms a window on one core against 0.1 for LBP and the SVMs (`benchmarks/bench_gestures.py`: 200
frames/s at 320x240 and 163 at 640x480 for the whole pipeline, against 356 and 245).

Training needs PyTorch (``pip install 'handcoach[cnn]'``, see README); running a trained model
does not: its weights are plain arrays (batch norms folded into the convolutions) and the
forward pass is numpy (`forward`), so a model file stays data and the recogniser runs wherever
handcoach does.

The network sees two channels of the window: its grey levels standardised over the hand's
pixels (non-zero: the pipeline blanks the subtracted background) and that mask itself. Its
score for gesture g is the logit of g minus the logit of "none" (log p(g) / p(none)), so the
"none" threshold is 0 where the network finds g as likely as no gesture.
"""
from __future__ import annotations

import math

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin, TransformerMixin
from sklearn.utils.multiclass import check_classification_targets
from sklearn.utils.validation import check_is_fitted, validate_data

from handcoach.gestures.classifier import ThresholdedNone

__all__ = ["PixelWindow", "WindowCNN", "LAYERS", "forward", "window_inputs", "view_inputs"]

LAYERS = ("conv1", "conv2", "conv3", "dense", "out")
"""The network's layers; each has ``<layer>.w`` and ``<layer>.b`` in `WindowCNN.weights_`."""

_KERNELS = (5, 3, 3)

TORCH_MISSING = (
    "train-gestures --classifier cnn needs PyTorch, which handcoach does not install by default: "
    "`.venv/bin/pip install torch --index-url https://download.pytorch.org/whl/cpu` "
    "(the CPU build, about 200 MB). Running a trained CNN model does not need it."
)


def valid_channels(ch) -> bool:
    """Whether ``ch`` is the filters of the network's three convolutions: three ints > 0."""
    return (isinstance(ch, (tuple, list)) and len(ch) == 3
            and all(isinstance(c, int) and not isinstance(c, bool) and c > 0 for c in ch))


def _window_shape(n_features, window_shape):
    if window_shape is not None:
        h, w = (int(v) for v in window_shape)
        if h * w != n_features:
            raise ValueError(f"window_shape {(h, w)} holds {h * w} pixels but X has {n_features} values per row.")
        return h, w
    side = math.isqrt(n_features)
    if side * side != n_features:
        raise ValueError(
            f"WindowCNN takes flattened square windows when window_shape is None; rows of "
            f"{n_features} values are not square."
        )
    return side, side


INPUT_CHUNK = 8192
"""`window_inputs` and `view_inputs` standardise this many windows at a time into their one
output array, so a training's windows need no float temporaries of their size:
`benchmarks/bench_cnn_memory.py`, 100,000 windows, 2.1 GB at the peak beyond the input against
3.7 GB in one pass (and 10 times faster); 2.1 GB against 4.6 GB for a grey-view localiser's.
A training of 400 clips (330,071 windows) peaked at 20.0 GB before and 10.7 GB with
it (`/usr/bin/time -v`, issue 5's closing note)."""


LOGIT_CHUNK = 512
"""`WindowCNN.logits` reads this many windows at a time: the forward pass's im2col copies hold
about 0.5 MB a window of 48 x 48 (the first convolution's 5 x 5 columns of both channels), so a
cross-validation fold of 16,000 windows read at once held 7 GB of them; in chunks of 512, 0.24
GB, at the same speed (each window is its own matrix product either way)."""

_WINDOW_DTYPES = [np.float32, np.uint8]
"""What `WindowCNN` and `PixelWindow` keep their windows as: uint8 as they are (a quarter of
float32's memory), anything else as float32. With each batch's inputs made as it is drawn, a
one-epoch fit on 100,000 windows of 48 x 48 peaked at 1.59 GB resident against 3.51 GB for the
float32 rows and all the inputs made up front (`benchmarks/bench_cnn_memory.py --fit --windows
100000`, each in a fresh process; 324 s against 251, the two run one after the other beside
other work, so the times are not comparable)."""


def window_inputs(X, window_shape) -> np.ndarray:
    """Flattened windows ``(n, h*w)`` (grey levels, 0 = background) -> network input
    ``(n, 2, h, w)`` float32: grey standardised over the non-zero pixels, and the mask."""
    h, w = window_shape
    X = np.asarray(X).reshape(-1, h, w)
    out = np.empty((len(X), 2, h, w), np.float32)
    for i in range(0, len(X), INPUT_CHUNK):
        x = X[i:i + INPUT_CHUNK].astype(np.float32, copy=False)
        m = (x > 0).astype(np.float32)
        n = m.sum(axis=(1, 2), keepdims=True) + 1e-3
        mu = (x * m).sum(axis=(1, 2), keepdims=True) / n
        sd = np.sqrt((((x - mu) ** 2) * m).sum(axis=(1, 2), keepdims=True) / n) + 5.0
        out[i:i + INPUT_CHUNK, 0] = (x - mu) / sd * m
        out[i:i + INPUT_CHUNK, 1] = m
    return out


def view_inputs(greys, masks) -> np.ndarray:
    """Unblanked squares (`HandFinder.view`: grey levels and moving masks, ``(n, h, w)`` uint8)
    -> network input ``(n, 2, h, w)`` float32: grey standardised over the whole square, and
    the mask (1 = moving)."""
    G, M = np.asarray(greys), np.asarray(masks)
    out = np.empty((len(G), 2, *G.shape[1:]), np.float32)
    for i in range(0, len(G), INPUT_CHUNK):  # a localiser's training set: no whole float32 copies
        x = G[i:i + INPUT_CHUNK].astype(np.float32)
        mu = x.mean(axis=(1, 2), keepdims=True)
        sd = x.std(axis=(1, 2), keepdims=True) + 5.0
        out[i:i + INPUT_CHUNK, 0] = (x - mu) / sd
        out[i:i + INPUT_CHUNK, 1] = M[i:i + INPUT_CHUNK] >= 128
    return out


def _conv(x, w, b):
    """Same-padded convolution of NCHW ``x`` with ``w`` ``(c_out, c_in*k*k)`` (PyTorch's order of
    a kernel's values): im2col by k*k slice copies, then one matrix product per window."""
    n, c, h, wd = x.shape
    k = math.isqrt(w.shape[1] // c)
    p = k // 2
    xp = np.zeros((n, c, h + 2 * p, wd + 2 * p), np.float32)
    xp[:, :, p:p + h, p:p + wd] = x
    cols = np.empty((n, c, k, k, h, wd), np.float32)
    for dy in range(k):
        for dx in range(k):
            cols[:, :, dy, dx] = xp[:, :, dy:dy + h, dx:dx + wd]
    out = np.matmul(w, cols.reshape(n, c * k * k, h * wd))
    out += b[:, None]
    return out.reshape(n, -1, h, wd)


def _relu_pool(x):
    """2 x 2 max pooling, then ReLU (they commute), by pairwise maxima (a reduction over two
    axes at once is twenty times slower in numpy)."""
    n, c, h, w = x.shape
    y = x.reshape(n, c, h // 2, 2, w)
    y = np.maximum(y[:, :, :, 0], y[:, :, :, 1]).reshape(n, c, h // 2, w // 2, 2)
    y = np.maximum(y[..., 0], y[..., 1])
    return np.maximum(y, 0.0, out=y)


SMALL_BATCH = 32
"""Up to this many windows, `WindowCNN.logits` runs BLAS on one thread: a frame's few windows
make matrix products too small to share, and the second thread cost more than it saved (the
recogniser with the 200-clip CNN model on the five held-out sets: 85 frames/s with OpenBLAS's
two threads on this machine's two cores; issue 5's closing note)."""

_BLAS = None  # threadpoolctl's controller of the loaded BLAS, made on first use


def _one_blas_thread():
    global _BLAS
    if _BLAS is None:
        from threadpoolctl import ThreadpoolController

        _BLAS = ThreadpoolController()  # finds the libraries once (ms); .limit() is ~20 us
    return _BLAS.limit(limits=1, user_api="blas")


def forward(weights: dict, inputs: np.ndarray) -> np.ndarray:
    """Logits ``(n, n_classes)`` of the network ``weights`` on ``inputs`` ``(n, 2, h, w)`` (up
    to `SMALL_BATCH` windows on one BLAS thread)."""
    if len(inputs) > SMALL_BATCH:
        return _forward(weights, inputs)
    with _one_blas_thread():
        return _forward(weights, inputs)


def _forward(weights, inputs):
    x = inputs
    for name in LAYERS[:3]:
        x = _relu_pool(_conv(x, weights[f"{name}.w"], weights[f"{name}.b"]))
    x = x.reshape(len(x), -1)
    x = np.maximum(x @ weights["dense.w"] + weights["dense.b"], 0.0)
    return x @ weights["out.w"] + weights["out.b"]


def weight_shapes(channels, hidden, window_shape, n_classes) -> dict:
    """The shape every array of `WindowCNN.weights_` must have (PyTorch's layout, the dense
    layers transposed: ``x @ w``)."""
    c1, c2, c3 = channels
    h, w = window_shape
    shapes = {}
    for name, k, cin, cout in zip(LAYERS, _KERNELS, (2, c1, c2), (c1, c2, c3)):
        shapes[f"{name}.w"] = (cout, cin * k * k)
        shapes[f"{name}.b"] = (cout,)
    shapes["dense.w"] = (c3 * (h // 8) * (w // 8), hidden)
    shapes["dense.b"] = (hidden,)
    shapes["out.w"] = (hidden, n_classes)
    shapes["out.b"] = (n_classes,)
    return shapes


class PixelWindow(TransformerMixin, BaseEstimator):
    """The descriptor of a `WindowCNN` model: the window's pixels, flattened, as they are.

    Parameters
    ----------
    window_shape : (height, width) or None
        None: square, from the row length.
    """

    def __init__(self, window_shape=None):
        self.window_shape = window_shape

    def fit(self, X, y=None):
        X = validate_data(self, X, dtype=_WINDOW_DTYPES)
        self.window_shape_ = _window_shape(X.shape[1], self.window_shape)
        self._prepare()
        return self

    def _prepare(self):
        self.n_output_features = self.window_shape_[0] * self.window_shape_[1]

    def transform(self, X):
        check_is_fitted(self, "window_shape_")
        return validate_data(self, X, reset=False, dtype=_WINDOW_DTYPES)  # uint8 windows stay uint8

    def describe(self, window: np.ndarray) -> np.ndarray:
        """One window (already the model's size) -> its row."""
        return np.asarray(window, dtype=np.float32).reshape(-1)


class WindowCNN(ThresholdedNone, ClassifierMixin, BaseEstimator):
    """A convolutional network over hand windows, with a thresholded "none" like `GestureSVMs`.

    Parameters
    ----------
    channels : (int, int, int), default=(16, 32, 64)
        Filters of the three convolutions (5 x 5, 3 x 3, 3 x 3, each followed by ReLU and 2 x 2
        max pooling: the window's sides must be multiples of 8).
    hidden : int, default=128
        Units of the dense layer.
    epochs : int, default=12
        Passes over the training windows (one-cycle learning-rate schedule).
    batch_size : int, default=128
    learning_rate : float, default=3e-3
        Peak learning rate of Adam.
    weight_decay : float, default=1e-4
    augment : bool, default=True
        Random affine warps (scale +-15 %, rotation +-0.2 rad, shift +-15 %), contrast and
        noise on every batch: the training clips' hands are few against the footage it will see.
    mirror : bool, default=True
        With ``augment``, also mirror a random half of every batch left to right. The paper's
        five gestures point up or down and read the same mirrored (a left hand is the mirror
        image of a right one), so the mirror doubles the hands the network sees; set False for
        gestures that point sideways (``train-gestures --no-mirror``). Measured (issue 5: 400 of
        renderer 3's clips, with the localiser, five held-out sets): 88.0 % of the gestures
        detected with 2.25 false alarms per minute at threshold 6, without it 85.1 % with 2.16;
        at k = 10 and threshold 4, 86.4 % with 0.18 against 86.0 % with 0.63.
    threshold : float, default=0.0
        A window whose best gesture score (logit minus the none logit) is below this is
        ``none_label``.
    none_label : str, default="none"
    window_shape : (height, width) or None, default=None
    random_state : int, default=0
        Seeds the initial weights, the batches and the augmentation.
    progress : bool, default=False
        A tqdm bar over the epochs.
    init : dict or None, default=None
        Fine-tuning: the trained network a fit starts from, as `as_init` gives it (``{"weights":
        a fitted WindowCNN's weights_, "classes": its classes}``), its channels, hidden units and
        window shape this one's. The fit begins where that network is (its batch norms set so it
        computes what that one does) and learns on, at ``learning_rate``; a class it lacks
        starts at random. None: random initial weights.

    Attributes
    ----------
    classes_, gestures_ : ndarray
    weights_ : dict of str -> float32 ndarray
        `LAYERS`' weights and biases, batch norms folded in (see `weight_shapes`).
    """

    _fitted_attr = "weights_"
    _dtype = np.float32

    def __init__(self, channels=(16, 32, 64), hidden=128, epochs=12, batch_size=128, learning_rate=3e-3,
                 weight_decay=1e-4, augment=True, mirror=True, threshold=0.0, none_label="none", window_shape=None,
                 random_state=0, progress=False, init=None):
        self.channels = channels
        self.hidden = hidden
        self.epochs = epochs
        self.batch_size = batch_size
        self.learning_rate = learning_rate
        self.weight_decay = weight_decay
        self.augment = augment
        self.mirror = mirror
        self.threshold = threshold
        self.none_label = none_label
        self.window_shape = window_shape
        self.random_state = random_state
        self.progress = progress
        self.init = init

    def _check_params(self):
        ch = self.channels
        if not valid_channels(ch):
            raise ValueError(f"The 'channels' parameter of WindowCNN must be three ints > 0. Got {ch!r} instead.")
        for name in ("hidden", "epochs", "batch_size"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"The '{name}' parameter of WindowCNN must be an int >= 1. Got {v!r} instead.")
        for name in ("learning_rate", "weight_decay", "threshold"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                    or (name != "threshold" and v < 0):
                raise ValueError(f"The '{name}' parameter of WindowCNN must be a finite number"
                                 f"{' >= 0' if name != 'threshold' else ''}. Got {v!r} instead.")
        for name in ("augment", "mirror"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"The '{name}' parameter of WindowCNN must be True or False. "
                                 f"Got {getattr(self, name)!r} instead.")
        init = self.init
        if init is not None and not (isinstance(init, dict) and isinstance(init.get("weights"), dict)
                                     and isinstance(init.get("classes"), list)):
            raise ValueError("The 'init' parameter of WindowCNN must be None or a dict with 'weights' (a fitted "
                             "WindowCNN's weights_) and 'classes' (a list): WindowCNN.as_init() gives one. "
                             f"Got {type(init).__name__} instead.")

    def _check_init(self, shape):
        """The `init` weights' shapes against this network's for windows of ``shape``."""
        classes = self.init["classes"]
        want = weight_shapes(tuple(self.channels), int(self.hidden), shape, len(classes))
        got = {k: tuple(np.shape(v)) for k, v in self.init["weights"].items()}
        if got != want:
            bad = sorted(k for k in set(want) | set(got) if want.get(k) != got.get(k))
            raise ValueError(f"WindowCNN's init does not fit this network (channels {tuple(self.channels)}, hidden "
                             f"{self.hidden}, windows {shape}, {len(classes)} classes): "
                             + ", ".join(f"{k} is {got.get(k, 'missing')}, expected {want.get(k, 'none')}"
                                         for k in bad[:4]) + ". Fine-tune with the started network's settings.")

    def as_init(self) -> dict:
        """What `init` takes to start a new fit from this fitted network (copies of its arrays)."""
        check_is_fitted(self, "weights_")
        return {"weights": {k: np.array(v, np.float32) for k, v in self.weights_.items()},
                "classes": [str(c) for c in self.classes_.tolist()]}

    def fit(self, X, y, checkpoint=None):
        """Learn the network from flattened windows ``X`` and labels ``y`` (needs PyTorch).

        ``checkpoint``: a ``.npz`` path where the training's state is kept after every epoch
        (plain arrays and JSON, no pickle); a fit stopped part way and started again with the
        same path, settings and data goes on from its last epoch to the same weights."""
        self._check_params()
        X, y = validate_data(self, X, y, dtype=_WINDOW_DTYPES)  # uint8 windows stay uint8
        check_classification_targets(y)
        shape = _window_shape(X.shape[1], self.window_shape)
        if shape[0] % 8 or shape[1] % 8:
            raise ValueError(f"WindowCNN needs window sides that are multiples of 8. Got {shape}.")
        self.classes_ = np.unique(y)
        if len(self.classes_) < 2:
            raise ValueError(f"WindowCNN needs at least 2 classes in y. Got {self.classes_.tolist()}.")
        if self.init is not None:
            self._check_init(shape)
        try:
            import torch
        except ImportError:
            raise ImportError(TORCH_MISSING) from None
        from handcoach.gestures import _cnn_torch

        self.window_shape_ = shape
        y_idx = np.searchsorted(self.classes_, y)
        self.weights_ = _cnn_torch.train(self, X, y_idx, len(self.classes_), torch, checkpoint=checkpoint)
        self._prepare()
        return self

    def _prepare(self):
        has_none = self.classes_.dtype.kind in "US" and bool(np.any(self.classes_ == self.none_label))
        self._has_none = has_none
        self.gestures_ = self.classes_[self.classes_ != self.none_label] if has_none else self.classes_
        self._gesture_cols = np.flatnonzero(self.classes_ != self.none_label) if has_none \
            else np.arange(len(self.classes_))
        self._none_col = int(np.flatnonzero(self.classes_ == self.none_label)[0]) if has_none else None

    def logits(self, X) -> np.ndarray:
        """The network's logits ``(n, n_classes)`` of flattened windows (no validation), `LOGIT_CHUNK`
        windows at a time."""
        return np.concatenate([forward(self.weights_, window_inputs(X[i:i + LOGIT_CHUNK], self.window_shape_))
                               for i in range(0, len(X), LOGIT_CHUNK)])

    def scores(self, X) -> np.ndarray:
        """Gesture scores ``(n, n_gestures)``: each gesture's logit minus the none logit (without a
        none class, the log-probability of each gesture)."""
        z = self.logits(X)
        if self._none_col is not None:
            return z[:, self._gesture_cols] - z[:, [self._none_col]]
        z = z - z.max(axis=1, keepdims=True)
        return z - np.log(np.exp(z).sum(axis=1, keepdims=True))

    def decision_function(self, X):
        """Per-class scores ``(n, n_classes)``; the none column is ``threshold``."""
        return self._full_decision(X)
