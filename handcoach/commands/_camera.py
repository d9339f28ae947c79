"""Wiring shared by the commands that teach through the camera channel (simulate, demo)."""
from __future__ import annotations

from pathlib import Path


def env_dt(config) -> float:
    """The control period of the session's env (s)."""
    import gymnasium as gym

    import handcoach.sims  # noqa: F401  (registers the ids)

    env = gym.make(config.env_id, disable_env_checker=True, **config.env_kwargs)
    try:
        return float(env.unwrapped.dt)
    finally:
        env.close()


def camera_studio(config, model_path, recorder=None, size=(320, 240), fps: float = 30.0):
    """A `CameraStudio` for a simulated-teacher session: the subject's look, the session seed.

    Raises
    ------
    FileNotFoundError, ValueError
        When ``model_path`` is missing or not a gesture model (the message names it).
    """
    from handcoach.gestures import load_model
    from handcoach.gestures.camera_channel import CameraStudio

    model = load_model(Path(model_path))
    subject = config.subject if config.subject is not None else 0
    return CameraStudio(model, dt=env_dt(config), subject=subject, seed=config.seed,
                        size=size, fps=fps, recorder=recorder,
                        vocabulary=learner_vocabulary(config.learner))


def learner_vocabulary(learner: str):
    """The gestures a session teaching ``learner`` reads: those of the feedback it learns from
    (`handcoach.gestures.gestures_for`), so that a correction is never lost to being read as an
    evaluation gesture nobody shows, and the other way round."""
    from handcoach.gestures import gestures_for
    from handcoach.learning.base import _class_of

    klass = _class_of(learner, "the session's learner")  # a ValueError naming it when unknown
    return gestures_for(klass.listens_to)


def describe_costs(studio) -> str:
    """One line: frames shown, render and recognise seconds per simulated second."""
    s = studio.stats()
    if not s["frames"]:
        return "camera channel: no frame shown"
    shown = ", ".join(f"{g} {n}" for g, n in sorted(s["shown"].items()))
    seen = ", ".join(f"{g} {n}" for g, n in sorted(s["recognised"].items())) or "none"
    return (f"camera channel: {s['frames']} frames ({s['seconds']:.1f} s); per simulated second "
            f"render {s['render_s_per_s']:.3f} s + recognise {s['recognise_s_per_s']:.3f} s; "
            f"gestures shown: {shown}; recognised: {seen}")


GESTURE_AFTER_END_S = 0.8
"""How long a teacher's reaction to an episode's end counts when teaching by gestures (s)."""


def gesture_defaults(config, model, fps: float, after_end=None, say=print):
    """A gesture session's defaults where the user gave none.

    The learner's credit window moved later by the gesture channel's own delay (forming the
    gesture plus the recogniser's hold decoder, on top of the teacher's reaction), and the
    teacher's reaction to an episode's end counted for `GESTURE_AFTER_END_S`. Measured with an
    oracle recogniser, COACH learned cart-pole through the camera channel for subjects 0-2 only
    with both (issue 6's note). A ``delay`` already in the learner's parameters (``--credit``)
    and ``after_end`` given by the user win.
    """
    import dataclasses

    from handcoach.gestures.camera_channel import gesture_credit_window
    from handcoach.learning.credit import UniformDelay

    changes = {}
    if config.learner in ("coach", "tamer", "actamer") and "delay" not in config.learner_params:
        low, high = gesture_credit_window(model, fps)
        changes["learner_params"] = {**config.learner_params, "delay": UniformDelay(low, high).to_dict()}
        say(f"gestures: credit window {low:.1f}-{high:.1f} s (the keyboard's 0.2-0.8 s moved by "
            "the gesture channel's delay; --credit overrides)")
    if after_end is not None:
        changes["after_end_s"] = float(after_end)
    else:
        changes["after_end_s"] = GESTURE_AFTER_END_S
        say(f"gestures: the teacher's reaction up to {GESTURE_AFTER_END_S:g} s after an episode "
            "ends counts (--after-end overrides)")
    return dataclasses.replace(config, **changes)
