"""The step loop and the feedback sources it listens to (the core a session folder is built around).

Each control step k of an episode, at session time ``t = t0 + k * dt``::

    a = learner.act(obs)
    next_obs, r, terminated, truncated, info = env.step(a)
    source.step(t, obs, a)                 # e.g. teacher -> channel -> bus
    taken = bus.take(until=t + dt)         # everything said before the step ends
    learner.update(obs, a, r, taken, next_obs, terminated, t)

The loop knows nothing of where feedback comes from: a :class:`FeedbackSource` is told what the
agent did at each step and puts whatever feedback exists by then on the bus.
:class:`TeacherSource` is a simulated teacher speaking through a channel (keyboard by default; a
``channel_factory`` plugs in the camera channel of ``handcoach.gestures``); a video replay with
a recogniser, or a live keyboard, is another source.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Protocol, runtime_checkable

import gymnasium as gym
import numpy as np
from gymnasium.wrappers import OrderEnforcing, PassiveEnvChecker, TimeLimit

from .feedback import FeedbackBus, FeedbackChannel, KeyboardChannel
from .teachers import SimulatedTeacher

__all__ = [
    "ChannelFactory",
    "EpisodeStats",
    "FeedbackSource",
    "NoSource",
    "TeacherSource",
    "keyboard_channel",
    "run_episode",
]


# ----------------------------------------------------------------------------- feedback sources
@runtime_checkable
class FeedbackSource(Protocol):
    """Where a session's feedback comes from; the step loop calls it once per control step.

    ``step(t, obs, action)`` is told that the agent, in ``obs``, took ``action`` at session time
    ``t`` (the step lasts ``dt``); it publishes on the bus every feedback given up to ``t + dt``
    (a simulated teacher: its signal through a channel; a video replay: the recogniser's
    events for the frames up to then).
    """

    def start_episode(self, episode: int, seeds: dict[str, np.random.SeedSequence], t0: float) -> None:
        ...

    def step(self, t: float, obs: np.ndarray, action: np.ndarray) -> None:
        ...

    def end_episode(self) -> None:
        ...


class NoSource:
    """No feedback at all (SARSA, or a learner that listens to nothing)."""

    def start_episode(self, episode, seeds, t0):
        pass

    def step(self, t, obs, action):
        pass

    def end_episode(self):
        pass


ChannelFactory = Callable[[FeedbackBus, np.random.SeedSequence], FeedbackChannel]
"""``factory(bus, seed_sequence) -> FeedbackChannel``; called at the start of every episode."""


def keyboard_channel(bus: FeedbackBus, seeds: np.random.SeedSequence | None = None) -> KeyboardChannel:
    """The default channel factory: a `KeyboardChannel` publishing as source "teacher"."""
    return KeyboardChannel(bus, source="teacher")


class TeacherSource:
    """A simulated teacher speaking through a channel (keyboard or camera).

    Parameters
    ----------
    teacher : SimulatedTeacher
    bus : FeedbackBus
    learner_kind : {"correction", "evaluation", None}
        What the learner listens to; the teacher gives that kind of feedback.
    channel_factory : callable, default `keyboard_channel`
        ``factory(bus, seed_sequence) -> FeedbackChannel``, one channel per episode.
    """

    def __init__(self, teacher: SimulatedTeacher, bus: FeedbackBus, learner_kind: str | None,
                 channel_factory: ChannelFactory | None = None):
        self.teacher = teacher
        self.bus = bus
        self.learner_kind = learner_kind
        self.channel_factory = channel_factory or keyboard_channel
        self.channel: FeedbackChannel | None = None

    def start_episode(self, episode, seeds, t0):
        self.teacher.reset(np.random.default_rng(seeds["teacher"]))
        self.channel = self.channel_factory(self.bus, seeds["channel"])
        # Bound once: these run 50 times a simulated second.
        self._signal = self.teacher.signal
        self._send = self.channel.send

    def step(self, t, obs, action):
        self._send(t, self._signal(t, obs, action, self.learner_kind))

    def after_end(self, t):
        """The episode has ended; the teacher still reacts to its last moments."""
        self._send(t, self.teacher.watch(t, self.learner_kind))

    def end_episode(self):
        if self.channel is not None:
            self.channel.close()
            self.channel = None


# ----------------------------------------------------------------------------- the step loop
@dataclass
class EpisodeStats:
    """What one episode did (a row of episodes.csv, plus the clock)."""

    episode: int
    steps: int = 0
    ret: float = 0.0
    feedbacks: int = 0
    positive: int = 0
    negative: int = 0
    terminated: bool = False
    t_start: float = 0.0
    t_end: float = 0.0

    @property
    def mean_reward(self) -> float:
        return self.ret / self.steps if self.steps else 0.0

    def row(self) -> dict:
        return {
            "episode": self.episode,
            "steps": self.steps,
            "return": self.ret,
            "feedbacks": self.feedbacks,
            "mean_reward": self.mean_reward,
            "positive": self.positive,
            "negative": self.negative,
            "terminated": int(self.terminated),
            "t_start": self.t_start,
            "t_end": self.t_end,
        }


def _late_feedback(learner) -> Callable | None:
    """How to hand ``learner`` one feedback that comes after its episode's last step.

    COACH's ``correct(h, t_f, dim)`` and TAMER/ACTAMER's ``evaluate(h, t_f)`` credit the
    recorded steps by the delay model, exactly as a feedback taken during the episode; None
    when the learner has no such method (then feedback after the end is not given).
    """
    kind = getattr(learner, "listens_to", None)
    if kind == "correction" and callable(getattr(learner, "correct", None)):
        correct = learner.correct
        return lambda fb: correct(fb.value, fb.t, fb.dim) if fb.kind == "correction" else None
    if kind == "evaluation" and callable(getattr(learner, "evaluate", None)):
        evaluate = learner.evaluate
        return lambda fb: evaluate(fb.value, fb.t) if fb.kind == "evaluation" else None
    return None


def run_episode(env, learner, bus: FeedbackBus, source, *, episode: int, env_seed: int | None,
                t0: float, dt: float, max_steps: int | None = None,
                on_feedback: Callable | None = None, after_end_s: float = 0.0) -> EpisodeStats:
    """Run one episode: act, step the env, let the source speak, take feedback, update.

    Parameters
    ----------
    env : gymnasium.Env
    learner : Learner
    bus : FeedbackBus
        The bus the source publishes on; events left on it at the end are dropped.
    source : FeedbackSource
        Already started for this episode (``source.start_episode``).
    episode : int
        Episode number, for the stats and ``on_feedback``.
    env_seed : int or None
        ``env.reset(seed=...)``.
    t0, dt : float
        Session time of the first step, and the control period (s).
    max_steps : int, optional
        Stop after this many steps even if the env has not ended the episode.
    on_feedback : callable, optional
        ``on_feedback(episode, step, taken)`` for every step that took feedback (the event log).
    after_end_s : float, default 0
        How long the teacher goes on reacting after the episode's last step (the fall it has
        just seen). The clock runs on in steps of ``dt`` with the world frozen: the source is
        called with ``source.after_end(t)`` if it has one, else ``source.step(t, last_obs,
        last_action)``; what it says is logged at step numbers after the last step and given to
        the learner before its credit history is cleared (credited to the episode's last steps
        by the delay model). 0: feedback after the last step is lost, as when a session resets
        the moment an episode ends.

    Returns
    -------
    EpisodeStats
    """
    stats = EpisodeStats(episode=episode, t_start=t0)
    obs, _ = env.reset(seed=env_seed)
    act, update, env_step, take, src_step = learner.act, learner.update, env.step, bus.take, source.step
    cap = max_steps if max_steps is not None else math.inf
    direct = _direct_step(env)
    time_limit = math.inf
    if direct is not None:
        # Only bookkeeping wrappers: step the env itself and apply their time limit here (the
        # same transitions; ~5 us a step less on cart-pole, where a step costs ~30-60 us).
        env_step, time_limit, limiters = direct
    if type(source) is NoSource:
        src_step = _no_step
    if type(bus) is FeedbackBus:
        # Most steps have nothing queued: look at the queue before taking its lock. A source
        # publishes synchronously in src_step, so nothing of this step is missed; an event a
        # thread queues meanwhile is taken at the next step, as if it had come a moment later.
        heap, take_locked = bus._heap, bus.take

        def take(until):
            return take_locked(until) if heap else ()
    ret = 0.0
    n_fb = n_pos = n_neg = 0
    k = 0
    terminated = False
    while k < cap:
        t = t0 + k * dt
        action = act(obs)
        next_obs, reward, terminated, truncated, _ = env_step(action)
        if k + 1 >= time_limit:
            truncated = True
        src_step(t, obs, action)
        taken = take(t + dt)
        if taken:
            pos = _positives(taken)
            n_fb += len(taken)
            n_pos += pos
            n_neg += len(taken) - pos
            if on_feedback is not None:
                on_feedback(episode, k, taken)
        update(obs, action, reward, taken, next_obs, terminated, t)
        ret += reward
        obs_taken, obs = obs, next_obs
        k += 1
        if terminated or truncated:
            break
    if direct is not None:
        for w in limiters:  # as if every step had gone through them
            w._elapsed_steps = k
    deliver = _late_feedback(learner) if after_end_s > 0 and k > 0 else None
    if deliver is not None:
        after_end = getattr(source, "after_end", None)
        last_obs, last_action = obs_taken, action
        n_steps = k
        j = 0
        while j * dt < after_end_s - 1e-9:
            t = t0 + (n_steps + j) * dt
            if after_end is not None:
                after_end(t)
            else:
                src_step(t, last_obs, last_action)
            taken = take(t + dt)
            if taken:
                pos = _positives(taken)
                n_fb += len(taken)
                n_pos += pos
                n_neg += len(taken) - pos
                for fb in taken:
                    deliver(fb)
                if on_feedback is not None:
                    on_feedback(episode, n_steps + j, taken)
            j += 1
    learner.end_episode()
    bus.take(math.inf)  # what arrives after the episode's last step belongs to no step
    stats.steps, stats.ret, stats.feedbacks = k, float(ret), n_fb
    stats.positive, stats.negative, stats.terminated = n_pos, n_neg, bool(terminated)
    stats.t_end = t0 + k * dt
    return stats


def _no_step(t, obs, action) -> None:
    pass


# Wrappers whose step only checks, orders or counts (what ``gym.make`` adds to our envs): the
# loop may step the env under them and do their counting itself.
_BOOKKEEPING = (TimeLimit, OrderEnforcing, PassiveEnvChecker)


def _direct_step(env):
    """``(env.unwrapped.step, time limit, the TimeLimit wrappers)`` when every wrapper around
    ``env`` is one of `_BOOKKEEPING` (None otherwise: then the loop steps the wrappers)."""
    limit, limiters = math.inf, []
    e = env
    while isinstance(e, gym.Wrapper):
        if type(e) not in _BOOKKEEPING:
            return None
        if type(e) is TimeLimit:
            limit = min(limit, e._max_episode_steps)
            limiters.append(e)
        e = e.env
    if e is env or not isinstance(e, gym.Env):
        return None  # an unwrapped env (or a stand-in) is stepped as given
    return e.step, limit, limiters


def _positives(taken) -> int:
    """How many of the feedback events taken at one step say +1 (the rest say -1)."""
    return sum(1 for fb in taken if fb.value > 0)
