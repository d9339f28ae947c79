"""Displays for the annotation tool: scripted keys, a terminal, an OpenCV window.

Each one feeds keys to an `handcoach.gestures.annotate.Annotator` and shows its state; none
edits anything itself.
"""
from __future__ import annotations

import os
import select
import sys
from collections import OrderedDict

import cv2
import numpy as np

from handcoach.datasets import GESTURES
from handcoach.gestures.annotate import KEY_HELP, Annotator

__all__ = ["FrameCache", "run_keys", "run_terminal", "run_window", "read_terminal_key"]

_COLOURS = dict(zip(GESTURES, [(0, 200, 0), (0, 0, 230), (230, 160, 0), (180, 0, 200),
                               (0, 200, 230)]))


class FrameCache:
    """Random access to a clip's frames: decoded in order, the last ``size`` kept.

    Stepping back inside the cache is free; a jump further back reopens the clip and reads
    forward (exact for every codec, unlike seeking).
    """

    def __init__(self, clip, size: int = 240):
        self.clip = clip
        self.size = int(size)
        self._cache: OrderedDict[int, np.ndarray] = OrderedDict()
        self._iter = None
        self._next = 0

    def __getitem__(self, i: int) -> np.ndarray:
        if i in self._cache:
            self._cache.move_to_end(i)
            return self._cache[i]
        if self._iter is None or i < self._next:
            self._iter = self.clip.frames()
            self._next = 0
        for j, _, frame in self._iter:
            self._next = j + 1
            if j >= i - self.size:
                self._cache[j] = frame
                while len(self._cache) > self.size:
                    self._cache.popitem(last=False)
            if j == i:
                return frame
        raise IndexError(f"{self.clip.path}: frame {i} does not exist.")


def run_keys(annotator: Annotator, keys, out=None, verbose: bool = False) -> Annotator:
    """Apply a scripted key sequence; print messages (every status line with ``verbose``)."""
    out = out if out is not None else sys.stdout
    for key in keys:
        if annotator.done:
            break
        annotator.press(key)
        annotator.tick()
        if verbose or annotator.message:
            print(annotator.status(), file=out)
    if annotator.dirty and not annotator.done:
        print("the keys ended with unsaved changes (add s to save them).", file=out)
    return annotator


_ESCAPES = {"[A": "up", "[B": "down", "[C": "right", "[D": "left", "[H": "home", "[F": "end",
            "[1~": "home", "[4~": "end", "OH": "home", "OF": "end", "[5~": "<", "[6~": ">"}


def read_terminal_key(fd: int, timeout: float | None) -> str | None:
    """One key from a terminal in cbreak mode (arrow keys decoded), or None on timeout."""
    ready, _, _ = select.select([fd], [], [], timeout)
    if not ready:
        return None
    ch = os.read(fd, 1).decode("utf-8", "replace")
    if ch == "\x1b":
        seq = ""
        while select.select([fd], [], [], 0.02)[0] and len(seq) < 4:
            seq += os.read(fd, 1).decode("utf-8", "replace")
            if seq in _ESCAPES:
                return _ESCAPES[seq]
        return "esc" if not seq else "?"
    if ch == " ":
        return "space"
    if ch in ("\r", "\n"):
        return "enter"
    if ch == "\x03":
        raise KeyboardInterrupt
    return ch


def _timeline(annotator: Annotator, width: int = 60) -> str:
    cells = []
    n = annotator.n_frames
    for c in range(width):
        i = int((c + 0.5) * n / width)
        k = annotator.index_at(i)
        ch = annotator.segments[k].gesture[0] if k is not None else "."
        if int(annotator.frame * width / n) == c:
            ch = "|"
        cells.append(ch)
    return "".join(cells)


def run_terminal(annotator: Annotator, stdin=None, out=None) -> Annotator:
    """Edit from a terminal: keys read raw, one status line and a timeline after each key."""
    import termios
    import tty

    stdin = stdin if stdin is not None else sys.stdin
    out = out if out is not None else sys.stdout
    fd = stdin.fileno()
    if not os.isatty(fd):
        raise ValueError("annotate: stdin is not a terminal; use --keys to script the keys.")
    old = termios.tcgetattr(fd)
    print(KEY_HELP, file=out)
    try:
        tty.setcbreak(fd)
        print(f"{_timeline(annotator)}\n{annotator.status()}", file=out, flush=True)
        while not annotator.done:
            key = read_terminal_key(fd, 1.0 / annotator.fps if annotator.playing else None)
            if key is None:
                annotator.tick()
            else:
                annotator.press(key)
            print(f"{_timeline(annotator)}\n{annotator.status()}", file=out, flush=True)
    finally:
        termios.tcsetattr(fd, termios.TCSADRAIN, old)
    return annotator


_CV_KEYS = {81: "left", 83: "right", 82: "up", 84: "down", 80: "home", 87: "end",
            65361: "left", 65363: "right", 65362: "up", 65364: "down", 65360: "home",
            65367: "end", 2424832: "left", 2555904: "right", 2490368: "up", 2621440: "down",
            2359296: "home", 2293760: "end", 27: "esc", 32: "space", 13: "enter"}


def _draw(annotator: Annotator, frame: np.ndarray) -> np.ndarray:
    view = frame.copy()
    h, w = view.shape[:2]
    seg = annotator.current
    if seg is not None and seg.box is not None:
        x, y, bw, bh = seg.box
        cv2.rectangle(view, (x, y), (x + bw, y + bh), _COLOURS[seg.gesture], 2)
    bar = np.full((24, w, 3), 40, np.uint8)
    n = annotator.n_frames
    for s in annotator.segments:
        cv2.rectangle(bar, (int(s.start * w / n), 4), (max(int(s.end * w / n) - 1, 0), 19),
                      _COLOURS[s.gesture], -1)
    if annotator.open is not None:
        g, start = annotator.open
        cv2.rectangle(bar, (int(start * w / n), 8), (int(annotator.frame * w / n), 15),
                      _COLOURS[g], 1)
    x = int(annotator.frame * w / n)
    cv2.line(bar, (x, 0), (x, 23), (255, 255, 255), 1)
    text = annotator.status()
    scale = max(w / 900.0, 0.35)
    cv2.putText(view, text[:110], (4, int(14 * scale / 0.35 * 0.5) + 8), cv2.FONT_HERSHEY_SIMPLEX,
                scale, (255, 255, 255), 1, cv2.LINE_AA)
    return np.vstack([view, bar])


def run_window(annotator: Annotator, frames: FrameCache, title: str = "handcoach annotate"):
    """Edit in an OpenCV window; drag with the mouse to draw the hand box of the segment here."""
    cv2.namedWindow(title, cv2.WINDOW_NORMAL)
    drag = {}

    def on_mouse(event, x, y, flags, param):
        if event == cv2.EVENT_LBUTTONDOWN:
            drag["from"] = (x, y)
        elif event == cv2.EVENT_LBUTTONUP and "from" in drag:
            x0, y0 = drag.pop("from")
            if abs(x - x0) > 2 and abs(y - y0) > 2:
                annotator.set_box((min(x, x0), min(y, y0), abs(x - x0), abs(y - y0)))

    cv2.setMouseCallback(title, on_mouse)
    print(KEY_HELP)
    try:
        while not annotator.done:
            cv2.imshow(title, _draw(annotator, frames[annotator.frame]))
            code = cv2.waitKeyEx(max(1, int(1000 / annotator.fps)) if annotator.playing else 50)
            if code == -1:
                annotator.tick()
                continue
            key = _CV_KEYS.get(code) or (chr(code & 0xFF) if 32 < (code & 0xFF) < 127 else None)
            if key is not None:
                annotator.press(key)
                if annotator.message:
                    print(annotator.status())
            if cv2.getWindowProperty(title, cv2.WND_PROP_VISIBLE) < 1:
                annotator.done = True  # closed: the command keeps unsaved edits aside
    finally:
        cv2.destroyWindow(title)
    return annotator
