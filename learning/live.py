"""Sessions with a person: the wall clock, a watch on the env, and stopping cleanly.

A session taught from a video, a camera or the keyboard does not know in advance how many
episodes it will have: it ends when the video ends, the camera disappears, the person presses
the quit key or Ctrl-C. Its feedback source raises an exception then (`SessionStopped`, or the
frame stream's ``FramesEnded``), the session loop unwinds with the finished episodes already on
disk (each is checkpointed as it ends; the unfinished one is not counted), and
`run_until_stopped` writes the plot and the summary as an ordinary end would.

`LiveClock` is the session clock of a live session: wall time since it started, minus the time
spent paused. `EpisodeWatch` wraps the env without changing it, so views and progress bars can
show the running return and the episode number.
"""
from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import gymnasium as gym

from .metrics import average_performance, episodes_to_convergence, episodes_to_threshold
from .session import Session, SessionResult

__all__ = ["SessionStopped", "LiveClock", "EpisodeWatch", "StoppedResult", "run_until_stopped",
           "learner_kind", "check_teachable", "make_watched_env"]


class SessionStopped(Exception):
    """Raised by a live feedback source to end the session (quit key, window closed)."""


class LiveClock:
    """Session time of a live session: seconds since `start`, not counting pauses.

    Thread-safe; readers on other threads (a camera reader) see the same clock.
    """

    def __init__(self):
        self._lock = threading.Lock()
        self._t0 = time.monotonic()
        self._paused_at: float | None = None

    def start(self) -> None:
        """Set the clock to 0 now."""
        with self._lock:
            self._t0 = time.monotonic()
            self._paused_at = None

    def __call__(self) -> float:
        with self._lock:
            now = self._paused_at if self._paused_at is not None else time.monotonic()
            return now - self._t0

    @property
    def paused(self) -> bool:
        return self._paused_at is not None

    def pause(self) -> None:
        with self._lock:
            if self._paused_at is None:
                self._paused_at = time.monotonic()

    def resume(self) -> None:
        with self._lock:
            if self._paused_at is not None:
                self._t0 += time.monotonic() - self._paused_at
                self._paused_at = None

    def wait_until(self, t: float, poll: float = 0.002) -> None:
        """Sleep until the session time reaches ``t`` (returns at once when already past)."""
        while True:
            now = self()
            if now >= t and not self.paused:
                return
            time.sleep(poll if self.paused else min(max(t - now, 0.0), poll * 5))


class EpisodeWatch(gym.Wrapper):
    """The env, unchanged, with what a view shows: episode number, steps, return, last reward."""

    def __init__(self, env):
        super().__init__(env)
        self.episode = 0
        self.steps = 0
        self.ret = 0.0
        self.last_reward = 0.0
        self.last_return: float | None = None
        self.last_steps: int | None = None
        self.obs = None

    def reset(self, **kwargs):
        if self.steps:
            self.last_return, self.last_steps = self.ret, self.steps
        obs, info = self.env.reset(**kwargs)
        self.episode += 1
        self.steps, self.ret, self.last_reward = 0, 0.0, 0.0
        self.obs = obs
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.steps += 1
        self.ret += float(reward)
        self.last_reward = float(reward)
        self.obs = obs
        return obs, reward, terminated, truncated, info


@dataclass
class StoppedResult:
    """A session's result and why it ended (None: it ran all its episodes)."""

    result: SessionResult
    stopped: str | None


def run_until_stopped(session: Session, stop_on: tuple[type[BaseException], ...] = (), *,
                      progress: bool = False, resume: bool = False) -> StoppedResult:
    """Run ``session`` until its episodes are done or its source stops it.

    Parameters
    ----------
    session : Session
    stop_on : tuple of exception types
        Besides `SessionStopped` and KeyboardInterrupt, what ends the session cleanly (e.g.
        ``handcoach.gestures.FramesEnded``). Their message is the reason reported.

    Returns
    -------
    StoppedResult
        The finished episodes (as on disk), EC and AP on them, and the stop reason. The plot
        and summary.json are written either way.
    """
    stops = (SessionStopped, KeyboardInterrupt) + tuple(stop_on)
    try:
        return StoppedResult(session.run(progress=progress, resume=resume), None)
    except stops as exc:
        if isinstance(exc, KeyboardInterrupt):
            reason = "interrupted (Ctrl-C)"
        else:
            reason = getattr(exc, "reason", None) or str(exc) or type(exc).__name__
    cfg = session.config
    folder = session.folder
    rows = folder.read_rows()
    result = SessionResult(folder.path, rows, cfg.performance)
    if rows:
        values = result.returns
        result.ap = average_performance(values)
        result.ec = episodes_to_convergence(values)
        result.ec_smoothed = episodes_to_threshold(values)
        folder.plot(cfg, values, ec=result.ec, ap=result.ap)
        folder.write_summary(result, complete=len(rows) >= cfg.episodes)
    return StoppedResult(result, reason)


def learner_kind(name: str) -> str | None:
    """What the learner ``name`` listens to ("correction", "evaluation" or None).

    Raises
    ------
    ValueError
        For an unknown learner name (the message lists the choices).
    """
    import importlib

    from .base import LEARNERS

    if name not in LEARNERS:
        raise ValueError(f"Unknown learner {name!r}. Choose one of: {', '.join(LEARNERS)}.")
    module, cls = LEARNERS[name].split(":")
    return getattr(importlib.import_module(f"{__package__}.{module}"), cls).listens_to


def check_teachable(name: str, how: str = "a teacher") -> str:
    """The feedback kind learner ``name`` takes from a person; ValueError if it takes none."""
    kind = learner_kind(name)
    if kind is None:
        raise ValueError(
            f"The learner {name!r} learns from the environment's reward and takes no feedback "
            f"from {how}; choose coach (corrections), tamer or actamer (rewards/punishments), "
            f"or run it with `handcoach simulate --learner {name}`."
        )
    return kind


def make_watched_env(config) -> EpisodeWatch:
    """The session's env (as `Session` makes it) inside an `EpisodeWatch`, for views and bars."""
    from .session import _make_env

    return EpisodeWatch(_make_env(config))
