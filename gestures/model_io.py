"""A trained recogniser on disk: one ``.npz`` file holding arrays and a JSON header, no pickle.

The file at exactly the path given (no suffix added) holds:

- ``header``: the UTF-8 bytes of a JSON object — format name and version, the handcoach version
  that wrote it, the `RecognizerConfig`, the descriptor's and the classifier's parameters, and
  what training measured;
- ``coef``, ``intercept``: the five SVMs as float64 arrays;
- ``classes``, ``gestures``: labels as fixed-width unicode arrays;
- ``box_scorer`` (optional, SVM models trained with ``--box-choice``): the float64 weights and,
  last, the intercept of the box scorer (`handcoach.gestures.train.fit_box_scorer`);
- ``localiser.<layer>.w`` / ``localiser.<layer>.b`` (optional, models trained with
  ``--localiser``): the float32 weights of the box localiser (`localiser.BoxLocaliser`), its
  settings in the header's ``"localiser"``;
- or, for a CNN model (header ``"classifier": {"kind": "cnn", ...}``, descriptor ``"kind":
  "pixels"``), ``cnn.<layer>.w`` / ``cnn.<layer>.b`` float32 arrays (`cnn.weight_shapes`) in
  place of ``coef`` and ``intercept``.

`load_model` opens it with ``allow_pickle=False`` (nothing in it can execute), checks the format
name and version and every array's shape, and names the file in every error.

Models that come with handcoach live in this package's ``models/`` folder and are named
``builtin:NAME`` wherever a model file is asked for (`builtin_models`, `model_file`).
"""
from __future__ import annotations

import json
import os
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from handcoach.gestures.classifier import GestureSVMs
from handcoach.gestures.descriptor import LBPTransformer
from handcoach.gestures.pipeline import RecognizerConfig

__all__ = ["GestureModel", "save_model", "load_model", "model_file", "model_name", "builtin_models", "BUILTIN",
           "MODEL_FORMAT", "MODEL_VERSION"]

MODEL_FORMAT = "handcoach-gesture-model"
MODEL_VERSION = 1

BUILTIN = "builtin:"
"""The prefix that names a model which comes with handcoach: ``builtin:cnn800l``."""

_BUILTIN_DIR = Path(__file__).with_name("models")

_DESCRIPTOR_PARAMS = ("P", "R", "method", "grid", "mask_zero", "hog_cell", "ternary")
_CLASSIFIER_PARAMS = ("C", "threshold", "none_label", "class_weight", "max_iter")
_CNN_PARAMS = ("channels", "hidden", "epochs", "batch_size", "learning_rate", "weight_decay", "augment",
               "mirror", "threshold", "none_label", "random_state")


@dataclass
class GestureModel:
    """A trained recogniser: configuration + fitted descriptor + fitted SVMs.

    Attributes
    ----------
    config : RecognizerConfig
    descriptor : LBPTransformer (fitted)
    classifier : GestureSVMs (fitted)
    info : dict
        What training measured (CV scores, chosen hyper-parameters, clip list); JSON-ready.
    """

    config: RecognizerConfig
    descriptor: LBPTransformer
    classifier: GestureSVMs
    info: dict = field(default_factory=dict)
    box_scorer: np.ndarray | None = None
    """``(n_features + 1,)``: weights and intercept of the box scorer (`TrainConfig.box_choice`),
    or None: each track is read at its own box."""
    localiser: "BoxLocaliser | None" = None
    """`handcoach.gestures.localiser.BoxLocaliser` (``train-gestures --localiser``): each track is
    read at the box it moves the track's to; None: at the track's own."""


def save_model(model: GestureModel, path) -> Path:
    """Write ``model`` to ``path`` (exactly; atomic: a crash leaves no half file). Returns the path."""
    from handcoach._version import __version__

    if not isinstance(model, GestureModel):
        raise TypeError(f"save_model takes a GestureModel. Got {type(model).__name__} instead.")
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"{path}: is a folder; give a file path for the model.")
    from handcoach.gestures.cnn import WindowCNN

    d, c = model.descriptor, model.classifier
    if isinstance(c, WindowCNN):
        descriptor = {"kind": "pixels", "window_shape": list(d.window_shape_)}
        classifier = {"kind": "cnn", **{k: _jsonable(getattr(c, k)) for k in _CNN_PARAMS}}
        weights = {f"cnn.{k}": np.asarray(v, dtype=np.float32) for k, v in c.weights_.items()}
    else:
        descriptor = {**{k: _jsonable(getattr(d, k)) for k in _DESCRIPTOR_PARAMS},
                      "window_shape": list(d.window_shape_)}
        classifier = {k: _jsonable(getattr(c, k)) for k in _CLASSIFIER_PARAMS}
        weights = {"coef": np.asarray(c.coef_, dtype=np.float64),
                   "intercept": np.asarray(c.intercept_, dtype=np.float64)}
        if model.box_scorer is not None:
            weights["box_scorer"] = np.asarray(model.box_scorer, dtype=np.float64)
    loc = model.localiser
    if loc is not None:
        weights.update({f"localiser.{k}": np.asarray(v, dtype=np.float32) for k, v in loc.weights.items()})
    header = {
        "format": MODEL_FORMAT,
        "version": MODEL_VERSION,
        "handcoach_version": __version__,
        "config": model.config.to_dict(),
        "descriptor": descriptor,
        "classifier": classifier,
        "info": model.info,
    }
    if loc is not None:
        header["localiser"] = {"channels": [int(c) for c in loc.channels], "hidden": int(loc.hidden),
                               "window_side": int(loc.window_side), "grow": float(loc.grow), "steps": int(loc.steps),
                               "view": str(loc.view), "feedback": bool(loc.feedback), "info": loc.info}
    arrays = {
        "header": np.frombuffer(json.dumps(header).encode("utf-8"), dtype=np.uint8),
        **weights,
        "classes": np.asarray([str(v) for v in c.classes_]),
        "gestures": np.asarray([str(v) for v in c.gestures_]),
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, **arrays)  # a file object: numpy adds no ".npz" to the name
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def _jsonable(v):
    if isinstance(v, tuple):
        return list(v)
    if isinstance(v, np.generic):
        return v.item()
    return v


def builtin_models() -> dict[str, Path]:
    """The gesture models that come with handcoach: name -> file (``builtin:NAME`` names one).

    ``cnn800l``: ``cnn600l``'s network fine-tuned on 800 clips (its 600 and 200 more) through
    the same localiser, the one to use. ``cnn600l``: ``cnn600``'s network fine-tuned through a
    box localiser fitted on its 600 clips (``cnn600``'s was fitted on 200). ``cnn600``:
    ``cnn400``'s network fine-tuned on 600 clips (its 400 and 200 more), holding other tracks
    back while the hand's is tracked (``other_track_k``).
    ``cnn400``: ``cnn200``'s network fine-tuned on 400 clips (its 200 and 200 more). ``cnn200``:
    the CNN with its box localiser, trained on 200 of ``handcoach render-clips``' clips. How
    they were made, and what they detect on renders they were not trained on:
    ``docs/gestures.md``, "The built-in models". Running them needs only numpy.
    """
    return {p.stem: p for p in sorted(_BUILTIN_DIR.glob("*.npz"))}


def model_name(path) -> str:
    """``builtin:NAME`` for a built-in model's file, else the path as given (for a model's
    record of where it came from: not this machine's install folder).

    >>> model_name(builtin_models()["cnn200"])
    'builtin:cnn200'
    """
    p = Path(path)
    for name, f in builtin_models().items():
        if p.resolve() == f.resolve():
            return BUILTIN + name
    return str(path)


def model_file(spec) -> Path:
    """The file of a model given as a path or as ``builtin:NAME`` (`builtin_models`).

    Raises
    ------
    ValueError
        If ``spec`` names a built-in model that handcoach does not have (the message lists those
        it has).
    """
    text = os.fspath(spec)
    if not text.startswith(BUILTIN):
        return Path(spec)
    name = text[len(BUILTIN):]
    models = builtin_models()
    if name not in models:
        have = ", ".join(BUILTIN + n for n in models) or "none"
        raise ValueError(f"{text}: handcoach has no built-in gesture model of that name (it has: {have}).")
    return models[name]


def load_model(path) -> GestureModel:
    """Read a model written by `save_model` / ``handcoach train-gestures``, or a built-in one
    (``builtin:NAME``, `model_file`).

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    ValueError
        If the file is not a handcoach gesture model, comes from another format version, or is
        damaged, or ``path`` names a built-in model handcoach does not have; the message names
        the file.
    """
    path = model_file(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such model file (write one with `handcoach train-gestures`).")
    if path.is_dir():
        raise ValueError(f"{path}: is a folder, not a handcoach gesture model file.")
    not_model = f"{path}: not a handcoach gesture model (expected the .npz file `handcoach train-gestures` writes)."
    if not zipfile.is_zipfile(path):
        raise ValueError(not_model)
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError):
        # e.g. an object array inside: never unpickled, so not one of ours.
        raise ValueError(f"{not_model} (unreadable or holds objects)") from None
    if "header" not in arrays or arrays["header"].dtype != np.uint8:
        raise ValueError(not_model)
    try:
        header = json.loads(arrays["header"].tobytes().decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError):
        raise ValueError(f"{not_model} (its header is not JSON)") from None
    if not isinstance(header, dict) or header.get("format") != MODEL_FORMAT:
        raise ValueError(not_model)
    if header.get("version") != MODEL_VERSION:
        raise ValueError(
            f"{path}: gesture model format version {header.get('version')!r} (written by handcoach "
            f"{header.get('handcoach_version', '?')}); this handcoach reads version {MODEL_VERSION}. "
            f"Retrain it with `handcoach train-gestures`."
        )
    if isinstance(header.get("classifier"), dict) and header["classifier"].get("kind") == "cnn":
        model = _load_cnn(path, header, arrays)
    else:
        model = _load_svms(path, header, arrays)
    model.localiser = _load_localiser(path, header, arrays)
    return model


def _load_localiser(path, header, arrays):
    """The `BoxLocaliser` of a model file, or None when it has none."""
    from handcoach.gestures.localiser import VIEWS, BoxLocaliser

    if "localiser" not in header:
        return None
    try:
        lp = dict(header["localiser"])
        loc = BoxLocaliser(weights={}, channels=tuple(int(c) for c in lp["channels"]), hidden=int(lp["hidden"]),
                           window_side=int(lp["window_side"]), grow=float(lp["grow"]),
                           steps=int(lp.get("steps", 1)),  # files from before the setting: one step
                           feedback=lp.get("feedback", False),  # and no feedback
                           view=lp.get("view", "masked"),  # and the masked view
                           info=dict(lp.get("info", {})))
        if loc.view not in VIEWS:
            raise ValueError(f"'view' must be one of {list(VIEWS)}; got {loc.view!r}")
        if not isinstance(loc.feedback, bool):
            raise ValueError(f"'feedback' must be true or false; got {loc.feedback!r}")
        if (len(loc.channels) != 3 or min(loc.channels + (loc.hidden, loc.window_side, loc.steps)) < 1
                or not loc.grow > 0):
            raise ValueError(f"settings {lp!r} out of range")
        for name, shape in loc.shapes().items():
            a = arrays.get(f"localiser.{name}")
            if a is None or a.shape != shape or a.dtype != np.float32 or not np.all(np.isfinite(a)):
                got = "missing" if a is None else f"{a.dtype} {a.shape}"
                raise ValueError(f"weights 'localiser.{name}' must be finite float32 of shape {shape}; got {got}")
            loc.weights[name] = a
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"{path}: damaged gesture model (its box localiser; {type(exc).__name__}: {exc}).") from None
    return loc


def _load_svms(path, header, arrays) -> GestureModel:
    """The `GestureSVMs` model of `load_model` (its header and arrays already read)."""
    try:
        config = RecognizerConfig.from_dict(header["config"], where=str(path))
        dp = dict(header["descriptor"])
        window_shape = tuple(int(v) for v in dp.pop("window_shape"))
        dp["grid"] = tuple(dp["grid"])
        dp.setdefault("hog_cell", 0)  # models written before the settings: LBP only
        dp.setdefault("ternary", 0.0)
        descriptor = LBPTransformer(**dp, window_shape=window_shape)
        descriptor._validate_params()
        descriptor.window_shape_ = window_shape
        descriptor.n_features_in_ = window_shape[0] * window_shape[1]
        descriptor._prepare()
        classifier = GestureSVMs(**header["classifier"])
        coef, intercept = arrays["coef"], arrays["intercept"]
        classes, gestures = arrays["classes"], arrays["gestures"]
    except (KeyError, TypeError, ValueError) as exc:
        from handcoach._version import __version__

        written = header.get("handcoach_version", "?")
        if written != __version__:
            # settings this version does not know: most likely a newer handcoach, not a bad file
            raise ValueError(
                f"{path}: a gesture model written by handcoach {written}, which this handcoach "
                f"({__version__}) cannot read ({type(exc).__name__}: {exc}). Use the handcoach that "
                f"wrote it, or retrain it with `handcoach train-gestures`."
            ) from None
        raise ValueError(f"{path}: damaged gesture model ({type(exc).__name__}: {exc}).") from None
    n_feat = descriptor.n_output_features
    if (coef.ndim != 2 or coef.shape != (len(gestures), n_feat) or intercept.shape != (len(gestures),)
            or coef.dtype.kind != "f" or classes.dtype.kind != "U" or gestures.dtype.kind != "U"
            or not set(gestures.tolist()) <= set(classes.tolist())):
        raise ValueError(
            f"{path}: damaged gesture model (weights of shape {coef.shape} for {len(gestures)} gestures "
            f"and {n_feat} features)."
        )
    classifier.classes_ = classes
    classifier.gestures_ = gestures
    classifier.coef_ = coef
    classifier.intercept_ = intercept
    classifier.n_features_in_ = n_feat
    classifier._has_none = bool(np.any(classes == classifier.none_label))
    classifier._prepare()
    scorer = arrays.get("box_scorer")
    if scorer is not None and (scorer.shape != (n_feat + 1,) or scorer.dtype != np.float64
                               or not np.all(np.isfinite(scorer))):
        raise ValueError(f"{path}: damaged gesture model (its box scorer must be {n_feat + 1} finite float64 "
                         f"weights; got {scorer.dtype} {scorer.shape}).")
    return GestureModel(config, descriptor, classifier, header.get("info", {}), box_scorer=scorer)


def _load_cnn(path, header, arrays) -> GestureModel:
    """The `WindowCNN` model of `load_model` (its header and arrays already read)."""
    from handcoach.gestures.cnn import PixelWindow, WindowCNN, weight_shapes

    unknown = []  # classifier settings this handcoach does not know
    try:
        config = RecognizerConfig.from_dict(header["config"], where=str(path))
        dp = dict(header["descriptor"])
        if dp.pop("kind", None) != "pixels":
            raise ValueError("a CNN model's descriptor must be of kind 'pixels'")
        window_shape = tuple(int(v) for v in dp.pop("window_shape"))
        cp = dict(header["classifier"])
        cp.pop("kind")
        unknown = sorted(set(cp) - set(_CNN_PARAMS))
        cp["channels"] = tuple(cp["channels"])
        cp.setdefault("mirror", False)  # models from before the mirror were trained without it
        classifier = WindowCNN(**cp, window_shape=window_shape)
        classifier._check_params()
        classes, gestures = arrays["classes"], arrays["gestures"]
        if classes.dtype.kind != "U" or gestures.dtype.kind != "U" or not set(gestures.tolist()) <= set(classes.tolist()):
            raise ValueError("labels are not unicode arrays, or gestures not among the classes")
        shapes = weight_shapes(classifier.channels, classifier.hidden, window_shape, len(classes))
        weights = {}
        for name, shape in shapes.items():
            a = arrays.get(f"cnn.{name}")
            if a is None or a.shape != shape or a.dtype != np.float32 or not np.all(np.isfinite(a)):
                got = "missing" if a is None else f"{a.dtype} {a.shape}"
                raise ValueError(f"weights 'cnn.{name}' must be finite float32 of shape {shape}; got {got}")
            weights[name] = a
    except (KeyError, TypeError, ValueError) as exc:
        if unknown:
            from handcoach._version import __version__

            # most likely a file from a newer handcoach (or a development build), not a bad file
            raise ValueError(
                f"{path}: a CNN model with setting(s) {unknown} that this handcoach ({__version__}) does not "
                f"know (written by handcoach {header.get('handcoach_version', '?')}). Use the handcoach that "
                f"wrote it, or retrain it with `handcoach train-gestures`."
            ) from None
        raise ValueError(f"{path}: damaged gesture model (CNN; {type(exc).__name__}: {exc}).") from None
    descriptor = PixelWindow(window_shape=window_shape)
    descriptor.window_shape_ = window_shape
    descriptor.n_features_in_ = window_shape[0] * window_shape[1]
    descriptor._prepare()
    classifier.classes_ = classes
    classifier.window_shape_ = window_shape
    classifier.weights_ = weights
    classifier.n_features_in_ = descriptor.n_features_in_
    classifier._prepare()
    return GestureModel(config, descriptor, classifier, header.get("info", {}))
