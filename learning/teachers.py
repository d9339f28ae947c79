"""Simulated teachers: people who are not there, for experiments and tests.

A simulated teacher watches the agent *late*: at session time ``t`` it sees what the agent did
one reaction delay ago, asks the env's reference controller for the right action ``a*`` in the
state it sees, and answers like a person at a keyboard:

- **COACH** (``learner_kind="correction"``): when the seen action is off by more than a dead band
  it presses and *holds* the key for ``h = sign(a* - a)`` until what it sees is right again. A
  held key is feedback at every control step (the paper's keyboard interface; COACH-gym sets
  ``h = ±1`` on every step while an arrow key is down).
- **TAMER / ACTAMER** (``learner_kind="evaluation"``): it presses reward when the seen action is
  within its tolerance of ``a*`` and punishment otherwise; a press counts once, at its start.

What keeps it a person rather than an oracle (all in :class:`Traits`, drawn per subject by
:func:`subject_traits`):

- a reaction delay of a few hundred milliseconds (never below 0.2 s), redrawn at every decision
  (press or release) — it decides on a state that is already gone;
- a refractory time between presses (a few presses a second at most) and a minimum hold (a key
  press lasts at least a tap);
- attention lapses (no feedback for a second or so) that grow more frequent as training goes on;
- now and then the wrong key; a mistaken press is released once the teacher sees its own
  press act, one reaction delay later.
"""
from __future__ import annotations

import bisect
import math
from dataclasses import asdict, dataclass, fields
from typing import Callable

import numpy as np

from handcoach.learning.feedback import Signal

__all__ = ["Traits", "SimulatedTeacher", "subject_traits"]

_NO_SIGNAL = Signal(None, 0)
_CORRECTION = {1: Signal("correction", 1), -1: Signal("correction", -1)}
_EVALUATION = {1: Signal("evaluation", 1), -1: Signal("evaluation", -1)}

# The shortest reaction a person has to a visual event (simple reaction time ~190-220 ms).
MIN_REACTION_S = 0.2
# Longest delay the teacher ever looks back (mean + several sd is far below this).
_HISTORY_S = 3.0


@dataclass(frozen=True)
class Traits:
    """One simulated person's timing, attention and accuracy.

    Times are in seconds, actions in the env's normalised action units ([-1, 1]).
    """

    reaction_mean: float = 0.30
    """Mean reaction delay: from an event to the key press (or release) it causes."""
    reaction_sd: float = 0.05
    """Spread of the reaction delay between decisions (redrawn at every press and release)."""
    max_press_rate: float = 3.0
    """Presses per second at most: two press starts are at least ``1 / max_press_rate`` apart."""
    min_hold: float = 0.15
    """Shortest a key is held (a tap)."""
    dead_band: float = 0.10
    """COACH: the teacher corrects only when ``|a* - a|`` exceeds this."""
    tolerance: float = 0.25
    """TAMER/ACTAMER: an action within this of ``a*`` earns reward, otherwise punishment."""
    lapse_start: float = 0.03
    """Fraction of time the teacher is not paying attention, at the start of training."""
    lapse_end: float = 0.20
    """Fraction of time not paying attention after long training (fatigue, boredom)."""
    lapse_tau: float = 900.0
    """Time constant (session seconds) of the growth from ``lapse_start`` to ``lapse_end``."""
    lapse_duration: float = 1.0
    """Mean length of one lapse."""
    mistake_rate: float = 0.05
    """Probability that a press is the wrong key."""

    def __post_init__(self):
        checks = {
            "reaction_mean": self.reaction_mean >= MIN_REACTION_S,
            "reaction_sd": self.reaction_sd >= 0,
            "max_press_rate": 0 < self.max_press_rate <= 10,
            "min_hold": 0.05 <= self.min_hold,
            "dead_band": self.dead_band >= 0,
            "tolerance": self.tolerance >= 0,
            "lapse_start": 0 <= self.lapse_start < 1,
            "lapse_end": 0 <= self.lapse_end < 1,
            "lapse_tau": self.lapse_tau > 0,
            "lapse_duration": self.lapse_duration > 0,
            "mistake_rate": 0 <= self.mistake_rate <= 0.5,
        }
        expected = {
            "reaction_mean": f">= {MIN_REACTION_S} s (no person reacts faster)",
            "reaction_sd": ">= 0",
            "max_press_rate": "in (0, 10] presses per second",
            "min_hold": ">= 0.05 s",
            "dead_band": ">= 0",
            "tolerance": ">= 0",
            "lapse_start": "in [0, 1)",
            "lapse_end": "in [0, 1)",
            "lapse_tau": "> 0",
            "lapse_duration": "> 0",
            "mistake_rate": "in [0, 0.5]",
        }
        for name, ok in checks.items():
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and ok):
                raise ValueError(
                    f"The '{name}' trait must be {expected[name]}. Got {value!r} instead."
                )

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> "Traits":
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ValueError(f"Unknown teacher traits {unknown}; expected some of {sorted(names)}.")
        return cls(**data)

    def lapse_fraction(self, t: float) -> float:
        """Fraction of time lapsing at session time ``t`` (grows over training)."""
        return self.lapse_end + (self.lapse_start - self.lapse_end) * math.exp(-t / self.lapse_tau)


def subject_traits(n: int, seed: int = 0) -> Traits:
    """Traits of simulated subject ``n`` of the population drawn with ``seed``.

    Deterministic: the same ``(n, seed)`` always gives the same person. The ranges are those of
    people at a keyboard (reaction 0.25-0.40 s, 2.5-4 presses/s, taps of 0.12-0.20 s, 2-8 % wrong
    keys, 2-5 % inattentive at first growing to 10-25 %).

    Parameters
    ----------
    n : int >= 0
        Subject number (``--subject N``).
    seed : int, default 0
        Population seed.
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise ValueError(f"The subject number must be an int >= 0. Got {n!r} instead.")
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(int(n),)))
    u = rng.uniform(size=11)
    return Traits(
        reaction_mean=float(0.25 + 0.15 * u[0]),
        reaction_sd=float(0.03 + 0.05 * u[1]),
        max_press_rate=float(2.5 + 1.5 * u[2]),
        min_hold=float(0.12 + 0.08 * u[3]),
        dead_band=float(0.08 + 0.07 * u[4]),
        tolerance=float(0.15 + 0.15 * u[5]),
        lapse_start=float(0.02 + 0.03 * u[6]),
        lapse_end=float(0.10 + 0.15 * u[7]),
        lapse_tau=float(600.0 + 600.0 * u[8]),
        lapse_duration=float(0.6 + 0.8 * u[9]),
        mistake_rate=float(0.02 + 0.06 * u[10]),
    )


class SimulatedTeacher:
    """A person at a keyboard, watching the agent with a reaction delay.

    Parameters
    ----------
    env_id : str or None
        Gymnasium id of the env; its reference controller is the teacher's idea of the right
        action (``handcoach.sims.reference_controller``). May be None when ``controller`` is
        given.
    traits : Traits
        The person (see :func:`subject_traits`).
    rng : numpy.random.Generator
        Source of the teacher's randomness (delays, lapses, mistakes).
    controller : callable, optional
        ``obs -> a*`` (array of shape (1,) or scalar), replacing the env's reference controller.
    action_low, action_high : float
        The action range; ``a`` and ``a*`` are clipped to it before comparing (a saturated
        action that the reference also saturates is right).

    Notes
    -----
    Call :meth:`signal` once per control step, in time order; call :meth:`reset` at the start of
    each episode (the teacher forgets what it saw, releases any key and takes a fresh ``rng``).
    Only the first action dimension is judged (both envs have one).
    """

    def __init__(
        self,
        env_id: str | None,
        traits: Traits,
        rng: np.random.Generator,
        *,
        controller: Callable[[np.ndarray], np.ndarray] | None = None,
        action_low: float = -1.0,
        action_high: float = 1.0,
    ):
        if not isinstance(traits, Traits):
            raise TypeError(f"traits must be a Traits instance. Got {type(traits).__name__}.")
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy.random.Generator. Got {type(rng).__name__}.")
        if controller is None:
            if env_id is None:
                raise ValueError("SimulatedTeacher needs an env_id or a controller.")
            from handcoach.sims import reference_controller  # sessions may import sims

            controller = reference_controller(env_id)
        self.env_id = env_id
        self.traits = traits
        self.controller = controller
        self.action_low = float(action_low)
        self.action_high = float(action_high)
        self.reset(rng)

    # ------------------------------------------------------------------ state
    def reset(self, rng: np.random.Generator | None = None) -> None:
        """Forget the past (new episode); optionally take a new random generator."""
        if rng is not None:
            self.rng = rng
        self._times: list[float] = []
        self._errors: list[float] = []
        self._held = 0  # key currently down: +1, -1, or 0
        self._held_kind: str | None = None
        self._hold_start = -math.inf
        self._release_at = math.inf  # forced release time of a mistaken press
        self._next_press = -math.inf  # refractory: no new press before this
        self._delay = self._draw_delay()
        self._lapse_from = math.nan  # scheduled lazily at the first signal (needs t)
        self._lapse_until = -math.inf
        self.presses = 0
        """Number of presses so far in this episode (for reports)."""

    def _draw_delay(self) -> float:
        tr = self.traits
        return max(MIN_REACTION_S, float(self.rng.normal(tr.reaction_mean, tr.reaction_sd)))

    def _schedule_lapse(self, t: float) -> None:
        # Two-state attention process whose long-run inattentive fraction is p(t):
        # onset hazard lambda = p / ((1 - p) * mean_duration).
        tr = self.traits
        p = tr.lapse_fraction(t)
        if p <= 0:
            self._lapse_from = math.inf
            return
        rate = p / ((1.0 - p) * tr.lapse_duration)
        self._lapse_from = t + float(self.rng.exponential(1.0 / rate))
        self._lapse_until = self._lapse_from + float(self.rng.exponential(tr.lapse_duration))

    def _seen_error(self, t: float) -> float | None:
        """``a* - a`` of the last step taken at or before ``t - delay`` (None: nothing yet)."""
        i = bisect.bisect_right(self._times, t - self._delay) - 1
        return self._errors[i] if i >= 0 else None

    def _press(self, t: float, value: int, kind: str) -> int:
        tr = self.traits
        self.presses += 1
        if self.rng.random() < tr.mistake_rate:
            value = -value
            # The teacher notices its wrong key when it sees the press act, a reaction later.
            self._release_at = t + max(tr.min_hold, self._draw_delay())
        else:
            self._release_at = math.inf
        self._held, self._held_kind, self._hold_start = value, kind, t
        self._next_press = t + 1.0 / tr.max_press_rate
        self._delay = self._draw_delay()
        return value

    def _release(self) -> None:
        self._held, self._held_kind = 0, None
        self._delay = self._draw_delay()

    # ------------------------------------------------------------------ the step
    def signal(self, t: float, obs: np.ndarray, action: np.ndarray, learner_kind: str | None) -> Signal:
        """What the teacher means at session time ``t``, where the agent in ``obs`` took ``action``.

        Parameters
        ----------
        t : float
            Session time (s) at which ``action`` was taken; calls must come in time order.
        obs, action : ndarray
            The state the agent acted in and its action (env units).
        learner_kind : {"correction", "evaluation", None}
            What the learner listens to (``learner.listens_to``); None -> no feedback.

        Returns
        -------
        Signal
            ``Signal("correction", ±1)`` while a correction key is held, ``Signal("evaluation",
            ±1)`` while a reward/punishment key is held, else ``Signal(None, 0)``.
        """
        lo, hi = self.action_low, self.action_high
        # Arrays index directly (np.ravel costs more than the rest of the step).
        a = float(action[0] if type(action) is np.ndarray and action.ndim == 1 else np.ravel(action)[0])
        # A controller with ``action_value(obs) -> float`` (`CartPoleLQR`) gives a* without
        # building the array.
        value_of = getattr(self.controller, "action_value", None)
        if value_of is not None and type(obs) is np.ndarray and obs.ndim == 1:
            a_star = value_of(obs)
        else:
            a_star = self.controller(obs)
            a_star = float(a_star[0] if type(a_star) is np.ndarray and a_star.ndim == 1 else np.ravel(a_star)[0])
        a = lo if a < lo else hi if a > hi else a
        a_star = lo if a_star < lo else hi if a_star > hi else a_star
        times = self._times
        times.append(t)
        self._errors.append(a_star - a)
        if len(times) > 2048:
            cut = bisect.bisect_left(times, t - _HISTORY_S)
            if cut > 1024:
                del times[:cut], self._errors[:cut]
        return self.watch(t, learner_kind)

    def watch(self, t: float, learner_kind: str | None) -> Signal:
        """What the teacher means at ``t`` when the agent takes no new step (the episode has
        ended, and the teacher is still reacting to what it saw last)."""
        if learner_kind is None:
            return _NO_SIGNAL

        # Attention lapses: no new presses, and a held key is let go.
        if self._lapse_from != self._lapse_from:  # NaN: first call of the episode
            self._schedule_lapse(t)
        if t >= self._lapse_from:
            if t < self._lapse_until:
                if self._held:
                    if t - self._hold_start < self.traits.min_hold:  # a tap is not cut short
                        kinds = _CORRECTION if self._held_kind == "correction" else _EVALUATION
                        return kinds[self._held]
                    self._release()
                return _NO_SIGNAL
            self._schedule_lapse(t)

        if learner_kind == "correction":
            return self._correct(t)
        if learner_kind == "evaluation":
            return self._evaluate(t)
        raise ValueError(
            f"learner_kind must be 'correction', 'evaluation' or None. Got {learner_kind!r} instead."
        )

    def _correct(self, t: float) -> Signal:
        tr = self.traits
        held = self._held
        if held and self._held_kind == "correction":
            if t - self._hold_start < tr.min_hold:
                return _CORRECTION[held]
            if self._release_at != math.inf:  # a mistaken key: released once noticed
                if t < self._release_at:
                    return _CORRECTION[held]
                self._release()
                return _NO_SIGNAL
            seen = self._seen_error(t)
            if seen is not None and seen * held > tr.dead_band:
                return _CORRECTION[held]  # still wrong the same way: keep holding
            self._release()
            # fall through: the teacher may press the other key at once if it sees the need
        elif held:
            self._release()
        if t < self._next_press:
            return _NO_SIGNAL
        seen = self._seen_error(t)
        if seen is None or abs(seen) <= tr.dead_band:
            return _NO_SIGNAL
        return _CORRECTION[self._press(t, 1 if seen > 0 else -1, "correction")]

    def _evaluate(self, t: float) -> Signal:
        tr = self.traits
        held = self._held
        if held:
            if self._held_kind == "evaluation" and t - self._hold_start < tr.min_hold:
                return _EVALUATION[held]
            self._release()
            return _NO_SIGNAL  # a key goes up before the next press comes down
        if t < self._next_press:
            return _NO_SIGNAL
        seen = self._seen_error(t)
        if seen is None:
            return _NO_SIGNAL
        value = 1 if abs(seen) <= tr.tolerance else -1
        return _EVALUATION[self._press(t, value, "evaluation")]
