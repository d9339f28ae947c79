"""Synthetic clips of the five gestures: `render_clip`, `render_clips`, `contact_sheet`.

A clip is a `GestureStream` (one subject, one room, one camera) told to show a shuffled
sequence of gestures, each held 0.5-2 s, with the hand moving straight on to the next gesture
or leaving and coming back; its frames are written losslessly with an annotation whose
segments are exactly the held frames and whose boxes come from the render's hand mask.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .clips import Clip, write_clip
from .format import FORMAT_VERSION, GESTURES, Annotation, Box, Segment
from .sprites import Appearance
from .stream import GestureStream

__all__ = ["RENDER_VERSION", "render_clip", "render_clips", "schedule", "contact_sheet"]

RENDER_VERSION = "3"
"""Bumped whenever the renderer draws differently (cached fixtures key on it)."""


def _check_size(size) -> tuple[int, int]:
    if isinstance(size, str):
        parts = size.lower().split("x")
        if len(parts) != 2 or not all(p.isdigit() for p in parts):
            raise ValueError(f"The 'size' parameter must look like 320x240. Got {size!r}.")
        size = (int(parts[0]), int(parts[1]))
    w, h = size
    if not (isinstance(w, (int, np.integer)) and isinstance(h, (int, np.integer))
            and 32 <= w <= 4096 and 32 <= h <= 4096):
        raise ValueError(f"The 'size' parameter must be (width, height) with integers in "
                         f"32..4096. Got {size!r} instead.")
    return int(w), int(h)


def schedule(rng: np.random.Generator, gestures, fps: float, approach: float = 0.5,
             max_gap: float = 1.2, hold=(0.5, 2.0)) -> tuple[list[tuple[str, float, float]],
                                                            float]:
    """Holds ``(gesture, start, duration)`` on frame times for ``gestures``, and the length.

    Between two holds the hand either moves straight on (a gap of 0.25-0.8 s) or leaves and
    comes back (a gap longer than two approaches).
    """
    def frames(seconds):
        return max(int(round(seconds * fps)), 1)

    t = frames(approach + rng.uniform(0.1, 0.8))
    out = []
    for k, g in enumerate(gestures):
        d = frames(rng.uniform(*hold))
        out.append((g, t / fps, d / fps))
        t += d
        if k + 1 < len(gestures):
            if rng.uniform() < 0.6:
                t += frames(rng.uniform(0.25, min(0.8, max_gap)))
            else:
                t += frames(rng.uniform(max(max_gap, 2 * approach) + 0.2,
                                        max(max_gap, 2 * approach) + 1.2))
    t += frames(approach + rng.uniform(0.2, 0.8))
    return out, t / fps


def render_clip(path: str | os.PathLike, seed: int, size=(320, 240), fps: float = 30.0,
                gestures=None, no_hand: bool = False, duration: float | None = None,
                appearance: Appearance | None = None, hold=(0.5, 2.0)) -> Clip:
    """Render one clip to ``path`` (.mkv, or a folder of PNGs without a suffix).

    Parameters
    ----------
    seed : int
        Everything follows from it: subject, room, camera, gesture order and timing.
    gestures : sequence of str, optional
        The gestures to show, in this order; by default all five, shuffled, plus up to two
        repeats.
    no_hand : bool
        A clip of the room only (``duration`` seconds, default 4-8 s), no segments.
    duration : float, optional
        For ``no_hand`` clips; hand clips last as long as their schedule.
    hold : (min, max) seconds
        How long each gesture is held, drawn uniformly.

    Returns
    -------
    Clip
        The clip as written (opened from disk).
    """
    size = _check_size(size)
    if not fps > 0:
        raise ValueError(f"The 'fps' parameter must be > 0. Got {fps!r} instead.")
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0xC11F]))
    stream = GestureStream(seed=int(seed), size=size, fps=fps, appearance=appearance)
    if no_hand:
        length = duration if duration is not None else rng.uniform(4.0, 8.0)
        holds = []
    else:
        if gestures is None:
            gestures = list(rng.permutation(GESTURES))
            gestures += list(rng.choice(GESTURES, int(rng.integers(0, 3))))
        unknown = [g for g in gestures if g not in GESTURES]
        if unknown:
            raise ValueError(f"Unknown gesture {unknown[0]!r}; expected one of "
                             f"{', '.join(GESTURES)}.")
        holds, length = schedule(rng, gestures, fps, stream.approach, stream.max_gap, hold)
        for g, start, d in holds:
            stream.show(g, start, d)
    n = max(int(round(length * fps)), 1)
    drawn: list[str | None] = []
    boxes: list[Box] = []

    def frames():
        for i in range(n):
            out = stream.render(i / fps)
            drawn.append(out.pose if isinstance(out.pose, str) and out.pose in GESTURES
                         else None)
            if out.box is not None:
                boxes.append(Box(i, *out.box))
            yield out.image

    meta = {"subject": f"synthetic-{seed}", "background": stream.scene.kind,
            "renderer": RENDER_VERSION, "seed": int(seed), "no_hand": bool(no_hand),
            "appearance": stream.appearance.describe(), "camera": stream.camera.describe()}
    path = Path(path)

    def finish(ann):
        # segments: the frames held by the schedule, which must be exactly the frames the
        # renderer drew a gesture pose on (anything else is a renderer bug, not the user's)
        held = _segments([stream.gesture_at(i / fps) for i in range(n)])
        if _segments(drawn) != held:
            raise RuntimeError(f"{path}: the frames drawn in a gesture pose "
                               f"{_segments(drawn)} differ from the held frames {held}.")
        return Annotation(FORMAT_VERSION, float(fps), size, tuple(held), tuple(boxes), meta)

    start = Annotation(FORMAT_VERSION, float(fps), size, (), (), meta)
    return write_clip(path, frames(), start, finish)


def _segments(labels) -> list[Segment]:
    out, start = [], None
    for i, g in enumerate(list(labels) + [None]):
        if start is not None and g != labels[start]:
            out.append(Segment(start, i, labels[start]))
            start = None
        if g is not None and start is None:
            start = i
    return out


def render_clips(out: str | os.PathLike, n: int, seed: int = 0, no_hand: int = 0,
                 size=(320, 240), fps: float = 30.0, progress: bool = True) -> list[Clip]:
    """Render ``n`` clips into folder ``out`` (``clip-000.mkv`` + ``clip-000.json``, ...).

    Every clip with a hand shows all five gestures (shuffled, with repeats), so any set of
    clips covers every gesture. ``no_hand`` of the clips, at seeded positions, show the room
    only. The same arguments write the same bytes.

    Raises
    ------
    ValueError
        When ``n`` < 1 or ``no_hand`` is not in 0..n.
    """
    if not (isinstance(n, (int, np.integer)) and n >= 1):
        raise ValueError(f"The 'clips' parameter must be an integer >= 1. Got {n!r} instead.")
    if not (isinstance(no_hand, (int, np.integer)) and 0 <= no_hand <= n):
        raise ValueError(f"The 'no_hand' parameter must be an integer in 0..{n} (the number "
                         f"of clips). Got {no_hand!r} instead.")
    size = _check_size(size)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ss = np.random.SeedSequence([int(seed), 0xC1195])
    rng = np.random.default_rng(ss.spawn(1)[0])
    empty = set(int(i) for i in rng.choice(n, size=no_hand, replace=False))
    seeds = [int(c.generate_state(1)[0]) for c in ss.spawn(n)]
    clips = []
    from tqdm import tqdm

    bar = tqdm(range(n), desc="render-clips", unit="clip", disable=not progress)
    for i in bar:
        clips.append(render_clip(out / f"clip-{i:03d}.mkv", seeds[i], size, fps,
                                 no_hand=i in empty))
        bar.set_postfix_str(f"{clips[-1].n_frames} frames")
    return clips


def contact_sheet(path: str | os.PathLike, seed: int = 0, columns: int = 6,
                  cell=(200, 150)) -> Path:
    """A PNG grid: each gesture (rows) across skin tones and rooms (columns).

    Each cell is a real frame of a `GestureStream` halfway through a hold, at full frame
    (the room, the person and the camera's effects included), scaled to ``cell``.
    """
    import cv2

    path = Path(path)
    tones = np.linspace(0, 9, columns)
    label_w = 96
    sheet = np.full((cell[1] * len(GESTURES) + 24, label_w + cell[0] * columns, 3), 255,
                    np.uint8)
    for c, tone in enumerate(tones):
        s = int(seed) * 1000 + c
        app = Appearance.sample(np.random.default_rng([s, 0xA77]), tone=tone)
        stream = GestureStream(seed=s, size=(320, 240), appearance=app)
        for r, g in enumerate(GESTURES):
            stream.show(g, 1.0 + 3.0 * r, 1.0)
            img = stream.frame(1.5 + 3.0 * r)
            img = cv2.resize(img, cell, interpolation=cv2.INTER_AREA)
            y, x = 24 + r * cell[1], label_w + c * cell[0]
            sheet[y:y + cell[1], x:x + cell[0]] = img
        cv2.putText(sheet, f"tone {tone:.1f}", (label_w + c * cell[0] + 6, 17),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
    for r, g in enumerate(GESTURES):
        cv2.putText(sheet, g, (6, 24 + r * cell[1] + cell[1] // 2), cv2.FONT_HERSHEY_SIMPLEX,
                    0.5, (0, 0, 0), 1, cv2.LINE_AA)
    path.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(path), sheet, [cv2.IMWRITE_PNG_COMPRESSION, 9]):
        raise OSError(f"{path}: cannot write the contact sheet.")
    return path
