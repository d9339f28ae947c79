"""Validation shared by the envs: actions, start states, render arguments."""
from __future__ import annotations

import math

import numpy as np


def check_action(env_name: str, action) -> tuple[float, bool]:
    """Return ``(value clipped to [-1, 1], whether it was clipped)`` for a shape-(1,) action.

    Raises ``ValueError`` naming the env and the value for NaN, inf, non-numbers and any
    shape other than (1,). Kept lean: it runs on every step.
    """
    if type(action) is np.ndarray and action.shape == (1,) and action.dtype.kind == "f":
        u = action.item()                       # fast path: the usual float32 (1,) array
        if u > 1.0 or u < -1.0 or u != u or math.isinf(u):
            return _check_slow(env_name, action)
        return u, False
    return _check_slow(env_name, action)


def _check_slow(env_name: str, action) -> tuple[float, bool]:
    try:
        a = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(
            f"{env_name}.step: the action must be a number array of shape (1,) in [-1, 1]. "
            f"Got {action!r} instead."
        ) from None
    if a.shape != (1,):
        raise ValueError(
            f"{env_name}.step: the action must have shape (1,). Got shape {a.shape} "
            f"({action!r}) instead."
        )
    u = float(a[0])
    if not math.isfinite(u):
        raise ValueError(
            f"{env_name}.step: the action must be finite. Got {action!r} instead."
        )
    if u > 1.0:
        return 1.0, True
    if u < -1.0:
        return -1.0, True
    return u, False


def check_state(env_name: str, state, size: int) -> np.ndarray:
    """Validate a start state given through ``reset(options={"state": ...})``."""
    try:
        s = np.asarray(state, dtype=np.float64)
    except (TypeError, ValueError):
        s = None
    if s is None or s.shape != (size,) or not np.all(np.isfinite(s)):
        raise ValueError(
            f"{env_name}.reset: options['state'] must be {size} finite numbers. "
            f"Got {state!r} instead."
        )
    return s.copy()


def check_render_args(env_name: str, metadata: dict, render_mode, width, height) -> None:
    """Validate ``render_mode`` and the frame size against the 640 x 480 offscreen buffer."""
    if render_mode is not None and render_mode not in metadata["render_modes"]:
        raise ValueError(
            f"The 'render_mode' parameter of {env_name} must be one of "
            f"{metadata['render_modes']} or None. Got {render_mode!r} instead."
        )
    for name, value, limit in (("width", width, 640), ("height", height, 480)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not 16 <= value <= limit:
            raise ValueError(
                f"The '{name}' parameter of {env_name} must be an int in [16, {limit}] "
                f"(the model's offscreen buffer). Got {value!r} instead."
            )
