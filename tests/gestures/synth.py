"""Tiny hand-like drawings for the stage unit tests (no renderer needed).

A "hand" is a skin-coloured palm with fingers whose layout depends on the gesture, drawn with
cv2 over a textured background. The shapes are crude on purpose: the stage tests pin the
mechanics (moving blobs, held blobs, tracking, windows), not the appearance of real hands.
"""
from __future__ import annotations

import cv2
import numpy as np

GESTURES = ("positive", "negative", "reward", "punishment", "neutral")


def background(size=(160, 120), seed=0):
    """A textured BGR background (blurred noise plus a few rectangles)."""
    rng = np.random.default_rng(seed)
    w, h = size
    img = rng.integers(60, 140, (h, w, 3)).astype(np.uint8)
    img = cv2.GaussianBlur(img, (0, 0), 2)
    for _ in range(6):
        x, y = int(rng.integers(0, w)), int(rng.integers(0, h))
        col = tuple(int(v) for v in rng.integers(30, 200, 3))
        cv2.rectangle(img, (x, y), (x + int(rng.integers(5, w // 3)), y + int(rng.integers(5, h // 3))), col, -1)
    return img


def draw_hand(img, gesture, cx, cy, s, colour=(80, 130, 200)):
    """Draw ``gesture`` centred at (cx, cy) with palm radius ``s``; returns the hand box."""
    mask = np.zeros(img.shape[:2], np.uint8)
    c = (int(cx), int(cy))
    r = int(s)
    cv2.circle(mask, c, r, 255, -1)
    f = max(2, r // 3)
    if gesture == "positive":
        cv2.rectangle(mask, (c[0] - f // 2, c[1] - 3 * r), (c[0] + f // 2, c[1]), 255, -1)
    elif gesture == "negative":
        cv2.rectangle(mask, (c[0] - f // 2, c[1]), (c[0] + f // 2, c[1] + 3 * r), 255, -1)
    elif gesture == "reward":
        cv2.rectangle(mask, (c[0] - r - f, c[1] - 2 * r), (c[0] - r + f // 2, c[1]), 255, -1)
    elif gesture == "punishment":
        cv2.rectangle(mask, (c[0] - r - f, c[1]), (c[0] - r + f // 2, c[1] + 2 * r), 255, -1)
    elif gesture == "neutral":
        for k in range(4):
            x = c[0] - r + f // 2 + k * (2 * r - f) // 3
            cv2.rectangle(mask, (x - f // 3, c[1] - 2 * r), (x + f // 3, c[1]), 255, -1)
    img[mask > 0] = colour
    # a little shading so the hand has texture
    ys, xs = np.nonzero(mask)
    img[ys, xs] = np.clip(img[ys, xs].astype(int) + ((xs + ys) % 7)[:, None] * 3, 0, 255).astype(np.uint8)
    x, y, w, h = cv2.boundingRect(mask)
    return (x, y, w, h)


def stream(gesture, size=(160, 120), seed=0, n_enter=10, n_hold=25, n_leave=10, n_before=8,
           colour=(80, 130, 200), scale=1.0):
    """Frames of a hand entering from the right, holding ``gesture`` still, and leaving.

    Returns ``(frames, boxes, hold)`` with ``hold = (start, end)`` frame indices (end exclusive).
    """
    w, h = size
    bg = background(size, seed)
    s = 0.08 * w * scale
    frames, boxes = [], []
    hold_x, hold_y = 0.5 * w, 0.55 * h
    path = [(w + 3 * s, hold_y)] * n_before
    path += [(w + 3 * s - (w + 3 * s - hold_x) * (i + 1) / n_enter, hold_y) for i in range(n_enter)]
    path += [(hold_x, hold_y)] * n_hold
    path += [(hold_x - (hold_x + 3 * s) * (i + 1) / n_leave, hold_y) for i in range(n_leave)]
    for x, y in path:
        img = bg.copy()
        boxes.append(draw_hand(img, gesture, x, y, s, colour) if -3 * s < x < w + 3 * s else None)
        frames.append(img)
    start = n_before + n_enter
    return frames, boxes, (start, start + n_hold)


def write_clip(path, gestures, seed=0, size=(160, 120), colour=(80, 130, 200), scale=1.0,
               n_hold=20, fps=30.0, meta=None):
    """A clip with one hold per gesture in ``gestures`` (hand enters, holds, leaves), written
    with `handcoach.datasets.write_clip`; ``gestures=()`` writes a no-hand clip."""
    from handcoach.datasets import Annotation, Box, Segment, write_clip as _write

    frames, segments, boxes = [], [], []
    if not gestures:
        bg = background(size, seed)
        rng = np.random.default_rng(seed)
        frames = [np.clip(bg.astype(int) + rng.integers(-2, 3, bg.shape), 0, 255).astype(np.uint8)
                  for _ in range(40)]
    for k, g in enumerate(gestures):
        f, b, (s, e) = stream(g, size=size, seed=seed, n_hold=n_hold, colour=colour, scale=scale,
                              n_before=8 if k == 0 else 2)
        off = len(frames)
        frames += f
        segments.append(Segment(off + s, off + e, g))
        boxes += [Box(off + i, *bb) for i, bb in enumerate(b) if bb is not None and bb[2] > 0
                  and bb[0] >= 0 and bb[1] >= 0 and bb[0] + bb[2] <= size[0] and bb[1] + bb[3] <= size[1]]
    ann = Annotation(1, fps, size, tuple(segments), tuple(boxes), meta or {"seed": seed})
    return _write(path, frames, ann)
