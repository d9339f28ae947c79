"""How record-clips tells the person what to do: terminal lines or an OpenCV window.

A prompter's ``show(frame, t, phase, box) -> bool`` is called on every recorded frame with the
schedule's `handcoach.gestures.recording.Phase`; returning False stops the recording.
"""
from __future__ import annotations

import os
import sys

import cv2
import numpy as np

__all__ = ["TerminalPrompter", "WindowPrompter", "window_available"]


class TerminalPrompter:
    """Prompts as text lines: one at each phase change, and each second of a countdown."""

    def __init__(self, stream=None):
        self.stream = stream if stream is not None else sys.stdout
        self._last = None

    def show(self, frame, t: float, phase: Phase, box) -> bool:
        key = (phase.kind, phase.index,
               int(np.ceil(phase.remaining)) if phase.kind in ("countdown", "ready") else 0)
        if key != self._last:
            self._last = key
            print(f"[{t:6.1f} s] {phase.text}", file=self.stream, flush=True)
        return True

    def close(self) -> None:
        pass


def window_available() -> bool:
    """True when OpenCV can open a window here (a display and a GUI-enabled OpenCV build)."""
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY") or sys.platform in ("win32", "darwin")):
        return False
    try:
        cv2.namedWindow("handcoach-probe")
        cv2.destroyWindow("handcoach-probe")
        return True
    except cv2.error:  # opencv-python-headless: no highgui
        return False


class WindowPrompter:
    """Prompts drawn over the live picture in an OpenCV window; q or Esc stops the recording."""

    COLOURS = {"countdown": (200, 200, 200), "ready": (0, 200, 255), "hold": (0, 220, 0),
               "rest": (200, 120, 0), "done": (200, 200, 200)}

    def __init__(self, title: str = "handcoach record-clips"):
        self.title = title
        cv2.namedWindow(title, cv2.WINDOW_NORMAL)

    def show(self, frame, t: float, phase: Phase, box) -> bool:
        view = frame.copy()
        colour = self.COLOURS.get(phase.kind, (255, 255, 255))
        if box is not None:
            x, y, w, h = (int(round(v)) for v in box)
            cv2.rectangle(view, (x, y), (x + w, y + h), colour, 2)
        scale = max(view.shape[1] / 640.0, 0.4)
        cv2.rectangle(view, (0, 0), (view.shape[1], int(34 * scale) + 6), (0, 0, 0), -1)
        cv2.putText(view, phase.text, (6, int(26 * scale)), cv2.FONT_HERSHEY_SIMPLEX, 0.8 * scale,
                    colour, max(1, int(2 * scale)), cv2.LINE_AA)
        cv2.imshow(self.title, view)
        key = cv2.waitKey(1) & 0xFF
        return key not in (ord("q"), 27)

    def close(self) -> None:
        cv2.destroyWindow(self.title)
