"""Live keyboard teaching, as in the paper: arrow keys correct, reward/punishment keys evaluate.

Keys (terminal and MuJoCo viewer alike):

=====================  ===========================================================
up / right arrow       correction +1 ("more": push right, walk faster)
down / left arrow      correction -1 ("less")
r or +                 reward (TAMER, ACTAMER)
p or -                 punishment
space                  pause / resume (the session clock stops while paused)
q                      quit: the session stops, the finished episodes are kept
=====================  ===========================================================

A held correction key is feedback at every control step while it is held (the paper's
interface; COACH-gym sets h = +-1 on every step while an arrow key is down). A held reward or
punishment key counts once, at the start of the press (`KeyboardChannel`).

**Held keys in a terminal.** A terminal sends no key-up events; a held key arrives as the
terminal's key repeat (after an initial delay of typically 0.25-0.6 s, then 25-40 presses a
second). `KeyHold` therefore treats a key as held from its first press until ``hold_s`` (0.15 s
by default) passes without a repeat of it. The terminal's initial repeat delay shows as a short
gap in a held correction after its first 0.15 s unless ``first_hold_s`` is raised to bridge it
(``handcoach teach --keyboard --repeat-delay 0.5``; a tap then corrects for that long). A key
pressed and released within one control step still counts for that step. Pressing another key
ends the hold at once.

Views: a terminal view (ANSI escapes, the terminal in cbreak mode via termios so keys arrive
one at a time and Ctrl-C still interrupts) showing time, episode, state, action, last feedback
and returns; and, when a display exists (``DISPLAY`` or ``WAYLAND_DISPLAY``), MuJoCo's passive
viewer on the env's model as well, whose key presses go through the same `KeyHold`.
"""
from __future__ import annotations

import os
import select
import sys
import threading
import time

import numpy as np

from .feedback import KeyboardChannel, Signal
from .live import SessionStopped

__all__ = [
    "KEY_SIGNALS",
    "KeyHold",
    "parse_keys",
    "TerminalKeys",
    "TerminalView",
    "ViewerKeys",
    "KeyboardSource",
    "has_display",
    "launch_viewer",
]

KEY_SIGNALS: dict[str, Signal] = {
    "up": Signal("correction", 1),
    "right": Signal("correction", 1),
    "down": Signal("correction", -1),
    "left": Signal("correction", -1),
    "r": Signal("evaluation", 1),
    "+": Signal("evaluation", 1),
    "p": Signal("evaluation", -1),
    "-": Signal("evaluation", -1),
}
"""Feedback keys -> the signal they mean. Control keys: "pause" (space), "quit" (q)."""

_ARROWS = {"A": "up", "B": "down", "C": "right", "D": "left"}
_PLAIN = {" ": "pause", "q": "quit", "Q": "quit", "r": "r", "R": "r", "p": "p", "P": "p",
          "+": "+", "=": "+", "-": "-", "_": "-"}
# GLFW key codes (the MuJoCo viewer's key callback).
_GLFW = {265: "up", 262: "right", 264: "down", 263: "left", 82: "r", 80: "p", 61: "+",
         334: "+", 45: "-", 333: "-", 32: "pause", 81: "quit"}


def parse_keys(buf: bytes) -> tuple[list[str], bytes]:
    """Split terminal input into key names; return them and the unfinished tail.

    Arrow keys arrive as ``ESC [ A`` (or ``ESC O A`` in application mode); other bytes map
    through the key table; anything else is ignored.

    Examples
    --------
    >>> parse_keys(b"\\x1b[A\\x1b[Dq")
    (['up', 'left', 'quit'], b'')
    >>> parse_keys(b"r\\x1b[")
    (['r'], b'\\x1b[')
    """
    keys = []
    i, n = 0, len(buf)
    while i < n:
        c = buf[i:i + 1]
        if c == b"\x1b":
            if i + 1 >= n:
                return keys, buf[i:]
            if buf[i + 1:i + 2] in (b"[", b"O"):
                if i + 2 >= n:
                    return keys, buf[i:]
                # CSI: parameters then one final byte in @..~
                j = i + 2
                while j < n and not (0x40 <= buf[j] <= 0x7E):
                    j += 1
                if j >= n:
                    return keys, buf[i:]
                final = chr(buf[j])
                if final in _ARROWS:
                    keys.append(_ARROWS[final])
                i = j + 1
                continue
            i += 1  # a lone ESC (or Alt+key): ignore the ESC
            continue
        name = _PLAIN.get(c.decode("latin-1"))
        if name is not None:
            keys.append(name)
        i += 1
    return keys, b""


class KeyHold:
    """Which feedback key is held, from presses and key repeats (no key-up events).

    Parameters
    ----------
    hold_s : float
        A key counts as held until this long after its last press or repeat.
    first_hold_s : float, optional
        Longer timeout right after the first press, to bridge the terminal's initial key-repeat
        delay (default ``hold_s``).

    Examples
    --------
    >>> h = KeyHold(hold_s=0.15)
    >>> h.press("right", 1.00); h.press("right", 1.05)
    >>> h.step(1.0, 1.1), h.step(1.1, 1.2), h.step(1.2, 1.3)
    ('right', 'right', None)
    """

    def __init__(self, hold_s: float = 0.15, first_hold_s: float | None = None):
        if not hold_s > 0:
            raise ValueError(f"The 'hold_s' parameter of KeyHold must be > 0 s. Got {hold_s!r} instead.")
        first = hold_s if first_hold_s is None else first_hold_s
        if not first >= hold_s:
            raise ValueError(
                f"The 'first_hold_s' parameter of KeyHold must be >= hold_s ({hold_s}). Got {first_hold_s!r} instead."
            )
        self.hold_s = float(hold_s)
        self.first_hold_s = float(first)
        self._lock = threading.Lock()
        self.key: str | None = None
        self._since = 0.0
        self._last = 0.0
        self._recent: list[tuple[float, str]] = []

    def press(self, key: str, t: float) -> None:
        """A press or key repeat of ``key`` at time ``t``."""
        with self._lock:
            if key != self.key or not self._held(t):
                self.key, self._since = key, t
            self._last = t
            self._recent.append((t, key))

    def release(self) -> None:
        """Forget the held key (pause, end of episode)."""
        with self._lock:
            self.key = None
            self._recent.clear()

    def _held(self, t: float) -> bool:
        if self.key is None:
            return False
        timeout = self.first_hold_s if self._last == self._since else self.hold_s
        return t - self._last <= timeout

    def held(self, t: float) -> str | None:
        """The key held at ``t``, or None."""
        with self._lock:
            return self.key if self._held(t) else None

    def step(self, t0: float, t1: float) -> str | None:
        """The key that counts for a control step ``(t0, t1]``: the one held at ``t1``, else the
        last one pressed during the step (a tap shorter than a step still counts)."""
        with self._lock:
            recent = [k for t, k in self._recent if t0 < t <= t1]
            self._recent = [(t, k) for t, k in self._recent if t > t1]
            if self._held(t1):
                return self.key
            return recent[-1] if recent else None


class TerminalKeys:
    """Keys from a terminal in cbreak mode, polled without a thread (select on the fd).

    Parameters
    ----------
    fd : int, optional
        File descriptor to read (default stdin). Must be a terminal unless ``raw=False``.
    raw : bool
        Put the terminal in cbreak mode (restored by `close`).

    Raises
    ------
    ValueError
        When ``fd`` is not a terminal (keyboard teaching needs one: run it in a terminal, not
        with input from a pipe).
    """

    def __init__(self, fd: int | None = None, raw: bool = True):
        self.fd = sys.stdin.fileno() if fd is None else fd
        self._saved = None
        self._buf = b""
        self._esc_t = None
        if raw:
            import termios
            import tty

            if not os.isatty(self.fd):
                raise ValueError(
                    "keyboard teaching reads keys from a terminal, but standard input is not one "
                    "(run `handcoach teach --keyboard` in a terminal window)."
                )
            self._saved = termios.tcgetattr(self.fd)
            tty.setcbreak(self.fd)

    def poll(self, timeout: float = 0.0) -> list[str]:
        """Key names typed since the last call (waiting up to ``timeout`` s for the first)."""
        keys = []
        r, _, _ = select.select([self.fd], [], [], max(timeout, 0.0))
        if r:
            try:
                data = os.read(self.fd, 256)
            except OSError:
                data = b""
            if not data:  # end of input (the terminal went away): treat as quit
                return ["quit"]
            got, self._buf = parse_keys(self._buf + data)
            keys.extend(got)
        if self._buf:
            # An ESC with nothing after it for 50 ms is the Esc key itself: drop it.
            now = time.monotonic()
            if self._esc_t is None:
                self._esc_t = now
            elif now - self._esc_t > 0.05:
                self._buf, self._esc_t = b"", None
        else:
            self._esc_t = None
        return keys

    def close(self) -> None:
        if self._saved is not None:
            import termios

            termios.tcsetattr(self.fd, termios.TCSADRAIN, self._saved)
            self._saved = None


class ViewerKeys:
    """Key presses from MuJoCo's passive viewer (called on the viewer's thread), queued."""

    def __init__(self):
        self._lock = threading.Lock()
        self._keys: list[str] = []

    def __call__(self, keycode: int) -> None:
        name = _GLFW.get(int(keycode))
        if name is not None:
            with self._lock:
                self._keys.append(name)

    def poll(self, timeout: float = 0.0) -> list[str]:
        with self._lock:
            keys, self._keys = self._keys, []
        return keys


_STATE_NAMES = {4: ("x", "x_dot", "theta", "theta_dot"), 1: ("rho",)}


class TerminalView:
    """A few lines redrawn in place: time, episode, state, action, last feedback, returns."""

    def __init__(self, title: str, out=None, every_s: float = 0.1):
        self.title = title
        self.out = out if out is not None else sys.stdout
        self.every_s = every_s
        self._last = -1.0
        self._started = False

    def draw(self, *, t: float, episode: int, steps: int, ret: float, obs, action,
             last_feedback: str, n_feedback: int, last_return, paused: bool, force: bool = False) -> None:
        now = time.monotonic()
        if not force and now - self._last < self.every_s:
            return
        self._last = now
        obs = np.asarray(obs, dtype=float).reshape(-1) if obs is not None else np.zeros(0)
        names = _STATE_NAMES.get(obs.size, tuple(f"s{i}" for i in range(obs.size)))
        state = "  ".join(f"{n}={v:+.3f}" for n, v in zip(names, obs))
        a = float(np.asarray(action, dtype=float).reshape(-1)[0]) if action is not None else 0.0
        k = int(round((np.clip(a, -1, 1) + 1) * 10))
        cells = ["."] * 21
        for i in range(min(k, 10), max(k, 10) + 1):
            cells[i] = "#"
        cells[10] = "|"
        bar = "".join(cells)
        last = "-" if last_return is None else f"{last_return:.1f}"
        lines = [
            f"{self.title}   t={t:7.2f} s   {'[PAUSED - space to resume]' if paused else '[running]'}",
            f"episode {episode}   step {steps}   return {ret:.1f}   last episode {last}",
            f"state   {state}",
            f"action  {a:+.3f}  [{bar}]",
            f"feedback  {last_feedback}   ({n_feedback} this episode)",
            "keys: up/right more  down/left less  r/+ reward  p/- punish  space pause  q quit",
        ]
        # Home the cursor once to a cleared screen, then rewrite the block in place.
        head = "\x1b[2J\x1b[H" if not self._started else f"\x1b[{len(lines)}F"
        self._started = True
        self.out.write(head + "".join(line + "\x1b[K\n" for line in lines))
        self.out.flush()

    def close(self) -> None:
        if self._started:
            self.out.write("\n")
            self.out.flush()


def launch_viewer(env, keys: ViewerKeys):
    """MuJoCo's passive viewer on ``env``'s model, its keys into ``keys``; None if it cannot open."""
    u = getattr(env, "unwrapped", env)
    if not (hasattr(u, "model") and hasattr(u, "data")):
        return None
    try:
        import mujoco.viewer

        return mujoco.viewer.launch_passive(u.model, u.data, key_callback=keys)
    except Exception as exc:  # no GLFW, a remote display without GL, ...: the terminal suffices
        print(f"(MuJoCo viewer not available: {exc}; using the terminal view only)", file=sys.stderr)
        return None


def has_display() -> bool:
    """True when a window can be opened (X11 or Wayland)."""
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


class KeyboardSource:
    """A session feedback source: a person at the keyboard, on the wall clock.

    Each control step ``[t, t + dt)`` it waits (reading keys and redrawing the views) until the
    clock passes ``t + dt``, then sends the signal of the key that counts for the step through
    a `KeyboardChannel` (corrections every step while held, evaluations once per press),
    stamped ``t + dt`` so that the step takes it. The space key pauses the clock; q raises
    `SessionStopped`.

    Parameters
    ----------
    bus : FeedbackBus
    clock : LiveClock
    dt : float
        The env's control period.
    inputs : list
        Key sources with ``poll(timeout) -> [key names]`` (`TerminalKeys`, `ViewerKeys`).
    hold : KeyHold, optional
    view : TerminalView, optional
    watch : EpisodeWatch, optional
        Supplies the return for the view.
    viewer : mujoco viewer handle, optional
        ``sync()`` after every step; closing its window ends the session.
    """

    def __init__(self, bus, clock, dt: float, inputs, hold: KeyHold | None = None,
                 view: TerminalView | None = None, watch=None, viewer=None):
        self.bus = bus
        self.clock = clock
        self.dt = float(dt)
        self.inputs = list(inputs)
        self.hold = hold if hold is not None else KeyHold()
        self.view = view
        self.watch = watch
        self.viewer = viewer
        self.channel = None
        self.episode = 0
        self.n_feedback = 0
        self.last_feedback = "-"
        self._obs = None
        self._action = None

    # -- keys
    def _handle(self, keys) -> None:
        now = self.clock()
        for key in keys:
            if key == "quit":
                raise SessionStopped("quit key pressed")
            if key == "pause":
                if self.clock.paused:
                    self.clock.resume()
                else:
                    self.clock.pause()
                    self.hold.release()
                self._draw(force=True)
            elif key in KEY_SIGNALS:
                self.hold.press(key, now)

    def _poll(self, timeout: float) -> None:
        first = True
        for inp in self.inputs:
            self._handle(inp.poll(timeout if first else 0.0))
            first = False
        if not self.inputs:
            time.sleep(max(timeout, 0.0))

    def _wait_until(self, t: float) -> None:
        while True:
            now = self.clock()
            if now >= t and not self.clock.paused:
                return
            self._poll(0.05 if self.clock.paused else min(max(t - now, 0.0), 0.01))
            self._draw()
            if self.viewer is not None and not self.viewer.is_running():
                raise SessionStopped("viewer window closed")

    def _draw(self, force: bool = False) -> None:
        if self.view is None:
            return
        w = self.watch
        self.view.draw(
            t=self.clock(), episode=self.episode,
            steps=w.steps if w is not None else 0, ret=w.ret if w is not None else 0.0,
            obs=self._obs, action=self._action, last_feedback=self.last_feedback,
            n_feedback=self.n_feedback, last_return=w.last_return if w is not None else None,
            paused=self.clock.paused, force=force,
        )

    # -- the FeedbackSource protocol
    def start_episode(self, episode, seeds, t0) -> None:
        self.episode = episode
        self.n_feedback = 0
        self.hold.release()
        self.channel = KeyboardChannel(self.bus, source="keyboard")
        self._wait_until(t0)

    def step(self, t, obs, action) -> None:
        self._obs, self._action = obs, action
        if self.viewer is not None:
            self.viewer.sync()
        t1 = t + self.dt
        self._wait_until(t1)
        self._poll(0.0)
        key = self.hold.step(t, t1)
        signal = KEY_SIGNALS[key] if key is not None else Signal()
        before = self.bus.pending()
        self.channel.send(t1, signal)
        if self.bus.pending() > before:
            self.n_feedback += 1
            self.last_feedback = f"{signal.kind} {signal.value:+d} ({key})"

    def end_episode(self) -> None:
        if self.channel is not None:
            self.channel.close()
            self.channel = None
        self._draw(force=True)
