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
                        size=size, fps=fps, recorder=recorder)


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
