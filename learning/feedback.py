"""The feedback bus: what teachers say, in time order, to whoever learns from it.

A teacher (a person at the keyboard, a hand gesture read by the recogniser, a simulated
teacher, a log being replayed) *means* a `Signal` at an instant; a `FeedbackChannel` turns
that into `Feedback` events on a `FeedbackBus`; each control step the session `take`\\ s the
events that arrived up to the current time and gives them to the learner.

Holds are expanded by the publisher (a documented choice: there are no start/stop pairs on the
bus). A held *correction* is one `Feedback` per control step or per video frame while it lasts,
as in the paper's keyboard interface and COACH-gym (h = +-1 on every step while the arrow key is
down). A held *evaluation* counts once, at the start of the hold, as TAMER's reward keys do.

The bus carries the session clock (`Feedback.t`, seconds): simulated time in experiments and
video replays, wall time only in live sessions.
"""
from __future__ import annotations

import heapq
import itertools
import math
import threading
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

__all__ = [
    "FEEDBACK_KINDS",
    "Feedback",
    "FeedbackBus",
    "FeedbackChannel",
    "KeyboardChannel",
    "Signal",
]

FEEDBACK_KINDS = ("correction", "evaluation")


def _check_kind(kind, owner: str, allow_none: bool) -> None:
    allowed = FEEDBACK_KINDS + ((None,) if allow_none else ())
    if kind not in allowed:
        raise ValueError(
            f"The 'kind' field of {owner} must be one of {allowed}. Got {kind!r} instead."
        )


def _check_value(value, owner: str, allowed: tuple[int, ...]) -> None:
    # bool is an int subclass; True as a value is a bug at the caller, not +1.
    if isinstance(value, bool) or not isinstance(value, int) or value not in allowed:
        raise ValueError(
            f"The 'value' field of {owner} must be an int in {allowed}. Got {value!r} instead."
        )


@dataclass(frozen=True)
class Feedback:
    """One piece of human feedback on the session clock.

    Parameters
    ----------
    t : float
        Session time in seconds at which the feedback was given (finite).
    kind : {"correction", "evaluation"}
        A correction says which way the action should change (COACH's h); an evaluation says
        whether what the agent did was good (TAMER's reward/punishment).
    value : {-1, +1}
        The sign: decrease/increase the action, or punishment/reward.
    source : str
        Who published it: "keyboard", "gestures", "teacher", "replay", ...
    dim : int or None, default None
        For corrections on a multi-dimensional action: the action dimension the advice is
        about. None means every dimension (the 1-D actions of both handcoach problems).

    Raises
    ------
    ValueError
        If a field is outside the values above.
    """

    t: float
    kind: str
    value: int
    source: str = "unknown"
    dim: int | None = None

    def __post_init__(self):
        try:
            t = float(self.t)
        except (TypeError, ValueError):
            raise ValueError(
                f"The 't' field of Feedback must be a finite number of seconds. Got {self.t!r} instead."
            ) from None
        if not math.isfinite(t):
            raise ValueError(
                f"The 't' field of Feedback must be a finite number of seconds. Got {self.t!r} instead."
            )
        object.__setattr__(self, "t", t)
        _check_kind(self.kind, "Feedback", allow_none=False)
        # numpy ints come from vectorised teachers; store a plain int.
        value = self.value
        if hasattr(value, "item") and not isinstance(value, bool):
            value = value.item()
        _check_value(value, "Feedback", (-1, 1))
        object.__setattr__(self, "value", int(value))
        if not isinstance(self.source, str):
            raise ValueError(
                f"The 'source' field of Feedback must be a str. Got {self.source!r} instead."
            )
        if self.dim is not None:
            dim = self.dim.item() if hasattr(self.dim, "item") else self.dim
            if isinstance(dim, bool) or not isinstance(dim, int) or dim < 0:
                raise ValueError(
                    f"The 'dim' field of Feedback must be None or an int >= 0. Got {self.dim!r} instead."
                )
            object.__setattr__(self, "dim", int(dim))

    def to_dict(self) -> dict:
        """The event as a JSON-ready dict (``t``, ``kind``, ``value``, ``source``, [``dim``])."""
        d = {"t": self.t, "kind": self.kind, "value": self.value, "source": self.source}
        if self.dim is not None:
            d["dim"] = self.dim
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "Feedback":
        """Inverse of `to_dict`; fields are validated as in the constructor."""
        if not isinstance(d, dict):
            raise ValueError(f"A Feedback record must be a JSON object. Got {d!r} instead.")
        missing = [k for k in ("t", "kind", "value") if k not in d]
        if missing:
            raise ValueError(f"A Feedback record lacks the field(s) {missing}. Got {d!r}.")
        return cls(
            t=d["t"], kind=d["kind"], value=d["value"], source=d.get("source", "unknown"),
            dim=d.get("dim"),
        )


class FeedbackBus:
    """Thread-safe, lossless, time-ordered queue of `Feedback`.

    Publishers (threads of their own or not) call `publish`; the session calls `take(until)`
    each control step. Events are held in a heap keyed by ``(t, arrival number)``, so
    `take` returns them sorted by time, ties in publication order. Nothing is ever dropped: an
    event published late (with a ``t`` older than a previous ``until``) is delivered by the next
    `take`, still in time order within that batch.

    Examples
    --------
    >>> bus = FeedbackBus()
    >>> bus.publish(Feedback(0.30, "correction", +1, "keyboard"))
    >>> bus.publish(Feedback(0.10, "correction", -1, "keyboard"))
    >>> [fb.t for fb in bus.take(until=0.2)]
    [0.1]
    >>> bus.pending()
    1
    """

    def __init__(self):
        self._heap: list[tuple[float, int, Feedback]] = []
        self._counter = itertools.count()
        self._lock = threading.Lock()

    def publish(self, fb: Feedback) -> None:
        """Queue one event. Safe to call from any thread."""
        if not isinstance(fb, Feedback):
            raise TypeError(f"FeedbackBus.publish takes a Feedback. Got {type(fb).__name__} instead.")
        with self._lock:
            heapq.heappush(self._heap, (fb.t, next(self._counter), fb))

    def take(self, until: float) -> list[Feedback]:
        """Remove and return every queued event with ``t <= until``, sorted by time."""
        until = float(until)
        if math.isnan(until):
            raise ValueError("The 'until' argument of FeedbackBus.take must not be NaN.")
        out = []
        with self._lock:
            heap = self._heap
            while heap and heap[0][0] <= until:
                out.append(heapq.heappop(heap)[2])
        return out

    def pending(self) -> int:
        """Number of events queued and not yet taken."""
        with self._lock:
            return len(self._heap)

    def __len__(self) -> int:
        return self.pending()


@dataclass(frozen=True)
class Signal:
    """What a teacher means at one instant (before any channel carries it).

    Parameters
    ----------
    kind : {"correction", "evaluation", None}
        None means no feedback is meant (then ``value`` is 0).
    value : {-1, 0, +1}
        The sign; 0 exactly when ``kind`` is None.
    """

    kind: str | None = None
    value: int = 0

    def __post_init__(self):
        _check_kind(self.kind, "Signal", allow_none=True)
        value = self.value
        if hasattr(value, "item") and not isinstance(value, bool):
            value = value.item()
        if self.kind is None:
            _check_value(value, "Signal with kind None", (0,))
        else:
            _check_value(value, f"Signal with kind {self.kind!r}", (-1, 1))
        object.__setattr__(self, "value", int(value))

    @property
    def active(self) -> bool:
        """True when some feedback is meant."""
        return self.kind is not None


NO_SIGNAL = Signal()


@runtime_checkable
class FeedbackChannel(Protocol):
    """How an intended `Signal` reaches the bus (keyboard: at once; camera: through pixels)."""

    def send(self, t: float, signal: Signal) -> None:
        """Called at every control step (and/or video frame) with what the teacher means."""
        ...

    def close(self) -> None:
        """Flush whatever is in flight and release resources."""
        ...


class KeyboardChannel:
    """The signal itself at its time, no pixels: what a keyboard gives.

    A held correction publishes one `Feedback` per `send` (a held arrow key is feedback at every
    step); an evaluation publishes one `Feedback` at the start of each hold (the first `send` of
    a run of equal evaluation signals), as TAMER's reward keys do. Switching key, or releasing
    it, ends a hold.

    Parameters
    ----------
    bus : FeedbackBus
        Where events go.
    source : str, default "keyboard"
        The ``source`` field of the published events.
    """

    def __init__(self, bus: FeedbackBus, source: str = "keyboard"):
        if not isinstance(bus, FeedbackBus):
            raise TypeError(f"KeyboardChannel needs a FeedbackBus. Got {type(bus).__name__} instead.")
        self.bus = bus
        self.source = source
        self._held: Signal = NO_SIGNAL
        self._closed = False

    def send(self, t: float, signal: Signal) -> None:
        """Publish what ``signal`` amounts to at time ``t`` (see the class docstring)."""
        if self._closed:
            raise RuntimeError("KeyboardChannel.send called after close().")
        if not isinstance(signal, Signal):
            raise TypeError(f"KeyboardChannel.send takes a Signal. Got {type(signal).__name__} instead.")
        if signal.kind == "correction":
            self.bus.publish(Feedback(t, "correction", signal.value, self.source))
        elif signal.kind == "evaluation" and signal != self._held:
            self.bus.publish(Feedback(t, "evaluation", signal.value, self.source))
        self._held = signal

    def close(self) -> None:
        """End any hold; later `send` calls raise."""
        self._held = NO_SIGNAL
        self._closed = True
