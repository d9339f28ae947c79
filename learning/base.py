"""The one learner protocol, `make_learner`, and save/load shared by the four learners.

Every learner (COACH, TAMER, ACTAMER, SARSA(lambda)) is driven the same way by a session::

    a = learner.act(obs)                      # continuous action in env units
    obs2, r, term, trunc, info = env.step(a)
    learner.update(obs, a, r, bus.take(t + dt), obs2, term, t)
    ...
    learner.end_episode()

A saved learner is two files side by side, never a pickle: ``<stem>.npz`` (the weights, plain
float arrays, loaded with ``allow_pickle=False``) and ``<stem>.json`` (class, constructor
parameters, counters and random state, format version).
"""
from __future__ import annotations

import importlib
import json
import math
from pathlib import Path
from typing import ClassVar, Protocol, Sequence, runtime_checkable

import numpy as np

from .feedback import Feedback

__all__ = [
    "LEARNERS",
    "Learner",
    "LearnerFileError",
    "decode_params",
    "encode_params",
    "load_learner",
    "make_learner",
]

FORMAT = "handcoach-learner"
FORMAT_VERSION = 1

# name -> "module:Class", imported on demand so that one learner's module is not needed by another.
LEARNERS: dict[str, str] = {
    "coach": "coach:COACH",
    "tamer": "tamer:TAMER",
    "actamer": "actamer:ACTAMER",
    "sarsa": "sarsa:SARSALambda",
}


@runtime_checkable
class Learner(Protocol):
    """What a session needs from a learner.

    Attributes
    ----------
    listens_to : {"correction", "evaluation", None}
        The feedback kind the learner learns from (COACH: corrections; TAMER and ACTAMER:
        evaluations; SARSA: none, it learns from the env's reward). Other kinds are ignored.
    """

    listens_to: str | None

    def act(self, obs: np.ndarray) -> np.ndarray:
        """The action for ``obs`` in env units, shape (action_dim,)."""
        ...

    def update(self, obs, action, reward: float, feedback: Sequence[Feedback],
               next_obs, terminated: bool, t: float) -> None:
        """Learn from one step: ``action`` taken in ``obs`` at session time ``t`` for ``dt`` s."""
        ...

    def end_episode(self) -> None:
        """Forget the episode's credit history / eligibility traces."""
        ...

    def save(self, path) -> None:
        """Write ``<stem>.npz`` + ``<stem>.json``."""
        ...

    @classmethod
    def load(cls, path) -> "Learner":
        """Read what `save` wrote."""
        ...


class LearnerFileError(ValueError):
    """A saved learner that cannot be read (missing, corrupt, wrong class, NaN weights)."""


# ----------------------------------------------------------------------------- validation
def check_obs(obs, n_dim: int, owner: str) -> np.ndarray:
    """``obs`` as a float64 vector of length ``n_dim``; NaN or a wrong shape raises ValueError."""
    x = np.asarray(obs, dtype=np.float64).reshape(-1)
    if x.shape[0] != n_dim:
        raise ValueError(
            f"{owner}: the observation must have {n_dim} value(s). Got shape {np.shape(obs)} instead."
        )
    if np.isnan(x).any():
        raise ValueError(f"{owner}: the observation contains NaN: {x.tolist()}.")
    return x


def check_action(action, n_dim: int, owner: str) -> np.ndarray:
    """``action`` as a float64 vector of length ``n_dim``; NaN or a wrong shape raises ValueError."""
    a = np.asarray(action, dtype=np.float64).reshape(-1)
    if a.shape[0] != n_dim:
        raise ValueError(
            f"{owner}: the action must have {n_dim} value(s). Got shape {np.shape(action)} instead."
        )
    if not np.isfinite(a).all():
        raise ValueError(f"{owner}: the action must be finite. Got {a.tolist()}.")
    return a


def check_positive(value, name: str, owner: str, strict: bool = True) -> float:
    """A finite float > 0 (or >= 0 when not ``strict``), else ValueError naming the parameter."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = math.nan
    ok = math.isfinite(v) and (v > 0 if strict else v >= 0)
    if not ok:
        rel = "> 0" if strict else ">= 0"
        raise ValueError(f"The '{name}' parameter of {owner} must be a finite float {rel}. Got {value!r} instead.")
    return v


def check_unit(value, name: str, owner: str) -> float:
    """A float in [0, 1]."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = math.nan
    if not (0.0 <= v <= 1.0):
        raise ValueError(f"The '{name}' parameter of {owner} must be a float in [0, 1]. Got {value!r} instead.")
    return v


# ----------------------------------------------------------------------------- JSON encoding
def _encode(value):
    """Constructor parameters to JSON: features/delays by their ``to_dict``, arrays as lists."""
    if hasattr(value, "to_dict"):
        return value.to_dict()
    if isinstance(value, np.ndarray):
        return {"type": "ndarray", "data": value.tolist()}
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, (list, tuple)):
        return [_encode(v) for v in value]
    return value


def _decode(value):
    if isinstance(value, dict) and "type" in value:
        kind = value["type"]
        if kind == "ndarray":
            return np.asarray(value["data"], dtype=np.float64)
        from .credit import delay_from_dict
        from .features import RBFFeatures

        if kind == "RBFFeatures":
            return RBFFeatures.from_dict(value)
        if kind in ("UniformDelay", "GammaDelay"):
            return delay_from_dict(value)
        raise ValueError(f"unknown encoded type {kind!r}")
    return value


def encode_params(params: dict) -> dict:
    """Learner constructor parameters as JSON-ready values (features, delays, arrays)."""
    return {k: _encode(v) for k, v in params.items()}


def decode_params(params: dict) -> dict:
    """Inverse of `encode_params`: rebuild RBFFeatures, delays and arrays from their dicts."""
    return {k: _decode(v) for k, v in params.items()}


def _stem(path) -> Path:
    p = Path(path)
    return p.with_suffix("") if p.suffix in (".npz", ".json") else p


def learner_paths(path) -> tuple[Path, Path]:
    """The ``(.npz, .json)`` pair a learner saved at ``path`` occupies."""
    stem = _stem(path)
    return stem.with_name(stem.name + ".npz"), stem.with_name(stem.name + ".json")


class LearnerBase:
    """Save/load and parameter bookkeeping shared by the learners.

    Subclasses set ``name`` and ``listens_to``, implement ``get_params`` (the constructor's
    keyword arguments), ``_arrays`` / ``_set_arrays`` (the learned weights) and optionally
    ``_state`` / ``_set_state`` (JSON-ready counters and random state).
    """

    name: ClassVar[str] = ""
    listens_to: ClassVar[str | None] = None

    # -- to be provided by subclasses
    def get_params(self) -> dict:  # pragma: no cover - abstract
        raise NotImplementedError

    def _arrays(self) -> dict[str, np.ndarray]:  # pragma: no cover - abstract
        raise NotImplementedError

    def _set_arrays(self, arrays: dict[str, np.ndarray]) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def _state(self) -> dict:
        return {}

    def _set_state(self, state: dict) -> None:
        pass

    def end_episode(self) -> None:
        pass

    def __repr__(self) -> str:
        params = ", ".join(
            f"{k}={v!r}" for k, v in self.get_params().items() if not hasattr(v, "to_dict")
        )
        return f"{type(self).__name__}({params})"

    # -- files
    def save(self, path) -> None:
        """Write the weights to ``<stem>.npz`` and class, parameters and state to ``<stem>.json``.

        The in-episode credit history / traces are not saved: save between episodes.
        """
        npz_path, json_path = learner_paths(path)
        npz_path.parent.mkdir(parents=True, exist_ok=True)
        from handcoach._version import __version__

        meta = {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "handcoach_version": __version__,
            "class": type(self).__name__,
            "learner": self.name,
            "params": {k: _encode(v) for k, v in self.get_params().items()},
            "state": self._state(),
        }
        # Write to temporary names and rename, so a crash never leaves half a checkpoint.
        tmp_npz = npz_path.with_name(npz_path.name + ".tmp.npz")
        tmp_json = json_path.with_name(json_path.name + ".tmp")
        np.savez(tmp_npz, **self._arrays())
        tmp_json.write_text(json.dumps(meta, indent=1))
        tmp_npz.replace(npz_path)
        tmp_json.replace(json_path)

    @classmethod
    def load(cls, path) -> "LearnerBase":
        """Read a learner written by `save`.

        Raises
        ------
        LearnerFileError
            Missing or corrupt files, a file of another learner class, or non-finite weights;
            the message names the file.
        """
        npz_path, json_path = learner_paths(path)
        for p in (json_path, npz_path):
            if not p.is_file():
                raise LearnerFileError(f"{p}: no such learner file (a saved learner is a .npz + .json pair).")
        try:
            meta = json.loads(json_path.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise LearnerFileError(f"{json_path}: not a readable learner description ({exc}).") from None
        if not isinstance(meta, dict) or meta.get("format") != FORMAT:
            raise LearnerFileError(f"{json_path}: not a handcoach learner file (no 'format': '{FORMAT}').")
        if meta.get("format_version") != FORMAT_VERSION:
            raise LearnerFileError(
                f"{json_path}: learner format version {meta.get('format_version')!r}; "
                f"this handcoach reads version {FORMAT_VERSION}."
            )
        target = _class_of(meta.get("learner"), json_path)
        if cls is not LearnerBase and not issubclass(target, cls):
            raise LearnerFileError(
                f"{json_path}: holds a {meta.get('class')} learner, not a {cls.__name__}."
            )
        try:
            params = {k: _decode(v) for k, v in dict(meta.get("params", {})).items()}
            learner = target(**params)
        except (TypeError, ValueError) as exc:
            raise LearnerFileError(f"{json_path}: bad learner parameters: {exc}") from None
        try:
            with np.load(npz_path, allow_pickle=False) as data:
                arrays = {k: np.array(data[k]) for k in data.files}
        except Exception as exc:  # zipfile/OSError/ValueError: all mean "corrupt"
            raise LearnerFileError(f"{npz_path}: not a readable weights file ({type(exc).__name__}: {exc}).") from None
        expected = learner._arrays()
        for k, ref in expected.items():
            if k not in arrays:
                raise LearnerFileError(f"{npz_path}: the weights '{k}' are missing.")
            if arrays[k].shape != ref.shape:
                raise LearnerFileError(
                    f"{npz_path}: the weights '{k}' have shape {arrays[k].shape}; "
                    f"the parameters in {json_path.name} need {ref.shape}."
                )
            if not np.isfinite(arrays[k]).all():
                raise LearnerFileError(f"{npz_path}: the weights '{k}' contain NaN or infinity.")
        learner._set_arrays({k: arrays[k].astype(np.float64) for k in expected})
        try:
            learner._set_state(dict(meta.get("state", {})))
        except (TypeError, ValueError, KeyError) as exc:
            raise LearnerFileError(f"{json_path}: bad learner state: {exc}") from None
        return learner


def _class_of(name, where) -> type:
    if name not in LEARNERS:
        raise LearnerFileError(
            f"{where}: unknown learner {name!r}; expected one of {sorted(LEARNERS)}."
        )
    module, cls = LEARNERS[name].split(":")
    return getattr(importlib.import_module(f"{__package__}.{module}"), cls)


def load_learner(path) -> LearnerBase:
    """Load any saved learner; its class is read from ``<stem>.json``."""
    return LearnerBase.load(path)


# ----------------------------------------------------------------------------- construction
def env_dt(env) -> float:
    """The control period of ``env`` (``env.unwrapped.dt``), validated."""
    dt = getattr(getattr(env, "unwrapped", env), "dt", None)
    if dt is None:
        raise ValueError(
            f"{env!r} has no 'dt' (control period); pass dt=... to make_learner."
        )
    return check_positive(dt, "dt", "the environment")


def env_features(env):
    """The paper's RBF features for a handcoach env (cart-pole 256, dribbling 30)."""
    from .features import cartpole_features, dribble_features

    spec = getattr(env, "spec", None)
    env_id = getattr(spec, "id", "") or ""
    shape = getattr(getattr(env, "observation_space", None), "shape", None)
    if "CartPole" in env_id or shape == (4,):
        return cartpole_features()
    if "Dribble" in env_id or shape == (1,):
        return dribble_features()
    raise ValueError(
        f"No default features for env {env_id or env!r} (observation shape {shape}); "
        "pass features=RBFFeatures(...) to make_learner."
    )


def env_action_bounds(env) -> tuple[np.ndarray, np.ndarray]:
    """``(low, high)`` of the env's continuous action space (through any Discrete wrapper)."""
    space = getattr(env, "action_space", None)
    inner = env
    # A DiscreteActions wrapper hides the Box; the unwrapped env still has it.
    if not hasattr(space, "low"):
        inner = getattr(env, "unwrapped", env)
        space = getattr(inner, "action_space", None)
    if not hasattr(space, "low"):
        raise ValueError(f"{env!r} has no continuous (Box) action space to learn in.")
    return np.asarray(space.low, dtype=np.float64).reshape(-1), np.asarray(space.high, dtype=np.float64).reshape(-1)


def env_discrete_actions(env) -> np.ndarray:
    """The discrete action levels for TAMER/SARSA: the env's own if it is a DiscreteActions
    wrapper, else ``handcoach.sims.make_discrete(env).actions`` (the one place the learners
    touch sims, and only to read the levels)."""
    actions = getattr(env, "actions", None)
    if actions is None:
        from handcoach.sims import make_discrete

        actions = make_discrete(env).actions
    return np.asarray(actions, dtype=np.float64).reshape(len(actions), -1)


def make_learner(name: str, env, **params) -> LearnerBase:
    """Build a learner for ``env`` with the paper's features and the literature's defaults.

    Parameters
    ----------
    name : {"coach", "tamer", "actamer", "sarsa"}
    env : gymnasium.Env
        Supplies ``dt`` (``env.unwrapped.dt``), the action range and, for TAMER/SARSA, the
        discrete levels. Any of these can be overridden by ``params``.
    **params
        Constructor parameters of the learner class (``features``, ``dt``, ``delay``, ...).

    Raises
    ------
    ValueError
        Unknown ``name`` (the message lists the choices) or a bad parameter.
    """
    if name not in LEARNERS:
        raise ValueError(f"Unknown learner {name!r}. Choose one of: {', '.join(LEARNERS)}.")
    cls = _class_of(name, "make_learner")
    if "features" not in params:
        # A learner may have features of its own (SARSA's for cart-pole); else the paper's.
        own = getattr(cls, "default_features", None)
        params["features"] = own(env) if own is not None else env_features(env)
    if "dt" not in params:
        params["dt"] = env_dt(env)
    return cls.from_env(env, **params)


# ----------------------------------------------------------------------------- shared helpers
def check_actions(actions, owner: str) -> np.ndarray:
    """Discrete action levels as an ``(n, action_dim)`` float array, n >= 2, finite."""
    try:
        a = np.asarray(actions, dtype=np.float64)
    except (TypeError, ValueError):
        a = np.array([np.nan])
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2 or a.shape[0] < 2 or not np.isfinite(a).all():
        raise ValueError(
            f"The 'actions' parameter of {owner} must be an (n, action_dim) array of finite "
            f"levels with n >= 2. Got {actions!r} instead."
        )
    return a


def nearest_level(levels: np.ndarray, action: np.ndarray) -> int:
    """Index of the level closest to ``action`` (a session passes back what `act` returned)."""
    return int(np.argmin(np.abs(levels - action).sum(axis=1)))


def greedy(values: np.ndarray, rng: np.random.Generator) -> int:
    """argmax with ties broken at random (all-zero initial weights would otherwise always pick
    level 0, e.g. full force left)."""
    best = np.flatnonzero(values == values.max())
    return int(best[0]) if best.size == 1 else int(best[rng.integers(best.size)])


def greedy_scalar(values: np.ndarray, rng: np.random.Generator) -> int:
    """`greedy` for a handful of values, without numpy calls: the same level and the same
    random draw (a tie draws ``rng.integers(n_ties)`` as `greedy` does)."""
    v = values.tolist()
    top = max(v)
    if v.count(top) == 1:
        return v.index(top)
    best = [k for k, x in enumerate(v) if x == top]
    return best[int(rng.integers(len(best)))]


def make_rng(seed) -> np.random.Generator:
    """A Generator from an int, a SeedSequence, or a Generator (used as is)."""
    if isinstance(seed, np.random.Generator):
        return seed
    if isinstance(seed, (np.random.SeedSequence, int, np.integer)) and not isinstance(seed, bool):
        return np.random.default_rng(seed)
    raise ValueError(f"A seed must be an int or a numpy SeedSequence. Got {seed!r} instead.")


class RandomLearnerMixin:
    """Seeded randomness that survives save/load: the Generator's state goes into the JSON, so
    a learner restored from a checkpoint continues with the same random numbers."""

    rng_: np.random.Generator

    def reset_rng(self, seed) -> None:
        """Replace the Generator (int, SeedSequence or Generator); sessions may reseed per episode."""
        self.rng_ = make_rng(seed)

    def _rng_state(self) -> dict:
        return self.rng_.bit_generator.state

    def _set_rng_state(self, state: dict) -> None:
        if state:
            name = state.get("bit_generator")
            if name not in ("PCG64", "PCG64DXSM", "MT19937", "Philox", "SFC64"):
                raise ValueError(f"unknown bit generator {name!r} in the random state")
            bg = getattr(np.random, name)()
            bg.state = state
            self.rng_ = np.random.Generator(bg)
