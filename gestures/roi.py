"""Regions of interest: the two branches of the paper's Fig. 2(b).

`MotionROI` finds moving blobs by background subtraction, merges and cleans them with
morphology and keeps the largest as the hand candidate. `ColourEdgeROI` runs in parallel on
colour edges (binary edges that carry the pixel colour): background subtraction and area
filtering in the edge domain, intersected with the current colour edges, so that a hand in
front of another moving thing keeps its own outline (occlusion).

Both work on frames at the *working resolution* (the pipeline downsizes once) and keep a
running-average background (`cv2.accumulateWeighted`) rather than MOG2, because a held gesture
is nearly still: the tracker passes the hand's box as ``freeze`` and the background is not
learned there (learning rate 0), so a held hand is not absorbed into the background.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

__all__ = ["RoiResult", "MotionROI", "ColourEdgeROI", "box_iou"]


@dataclass
class RoiResult:
    """What an ROI branch found on one frame.

    Attributes
    ----------
    box : (x, y, w, h) tuple of int or None
        Bounding box of the hand candidate (working-resolution pixels), None if nothing moved.
    mask : (H, W) uint8 array
        255 on the candidate's pixels (the largest blob, or the kept moving edges), 0 elsewhere.
    area : int
        Number of pixels in the candidate.
    """

    box: tuple[int, int, int, int] | None
    mask: np.ndarray
    area: int = 0


def box_iou(a, b) -> float:
    """Intersection over union of two ``(x, y, w, h)`` boxes; 0 if either is None."""
    if a is None or b is None:
        return 0.0
    ax, ay, aw, ah = a
    bx, by, bw, bh = b
    iw = min(ax + aw, bx + bw) - max(ax, bx)
    ih = min(ay + ah, by + bh) - max(ay, by)
    if iw <= 0 or ih <= 0:
        return 0.0
    inter = iw * ih
    return float(inter) / float(aw * ah + bw * bh - inter)


def _check_number(value, name, owner, low, high=None, integer=False):
    kind = "an int" if integer else "a number"
    ok = isinstance(value, (int, np.integer)) if integer else isinstance(value, (int, float, np.number))
    if isinstance(value, bool) or not ok or value < low or (high is not None and value > high):
        bound = f">= {low}" if high is None else f"in [{low}, {high}]"
        raise ValueError(
            f"The '{name}' parameter of {owner} must be {kind} {bound}. Got {value!r} instead."
        )


def _freeze_mask(shape, freeze, out):
    """255 where the background may learn, 0 inside the ``freeze`` box."""
    out.fill(255)
    if freeze is not None:
        x, y, w, h = freeze
        x0, y0 = max(int(x), 0), max(int(y), 0)
        x1, y1 = min(int(x + w), shape[1]), min(int(y + h), shape[0])
        if x1 > x0 and y1 > y0:
            out[y0:y1, x0:x1] = 0
    return out


def _channel_max(img):
    """Per-pixel max over channels (identity for a single channel)."""
    if img.ndim == 2:
        return img
    m = cv2.max(img[:, :, 0], img[:, :, 1])
    for c in range(2, img.shape[2]):
        m = cv2.max(m, img[:, :, c])
    return m


class MotionROI:
    """Moving blobs by background subtraction; the largest is the hand candidate.

    Parameters
    ----------
    alpha : float, default=0.05
        Learning rate of the running-average background where nothing moves.
    alpha_foreground : float, default=0.002
        Learning rate where something moves (slow, so an object left behind is absorbed in
        time, but a passing hand leaves no trail).
    threshold : float, default=22
        Grey-level difference (max over colour channels) above which a pixel moves.
    min_area : float, default=0.004
        Smallest blob kept, as a fraction of the frame area.
    open_size, close_size : int, default=3, 9
        Morphological opening (removes speckle) and closing (merges adjacent blobs) kernels.
    reset_fraction : float, default=0.6
        When more than this fraction of the frame moves at once (the camera moved, the light
        switched) the background is re-learnt from the current frame.

    Examples
    --------
    >>> roi = MotionROI()
    >>> bg = np.full((120, 160, 3), 90, np.uint8)
    >>> _ = roi(bg)
    >>> hand = bg.copy(); hand[40:80, 60:90] = (80, 140, 200)
    >>> roi(hand).box
    (60, 40, 30, 40)
    """

    def __init__(self, alpha=0.05, alpha_foreground=0.002, threshold=22.0, min_area=0.004,
                 open_size=3, close_size=9, reset_fraction=0.6):
        _check_number(alpha, "alpha", "MotionROI", 0.0, 1.0)
        _check_number(alpha_foreground, "alpha_foreground", "MotionROI", 0.0, 1.0)
        _check_number(threshold, "threshold", "MotionROI", 0.0, 255.0)
        _check_number(min_area, "min_area", "MotionROI", 0.0, 1.0)
        _check_number(open_size, "open_size", "MotionROI", 1, integer=True)
        _check_number(close_size, "close_size", "MotionROI", 1, integer=True)
        _check_number(reset_fraction, "reset_fraction", "MotionROI", 0.0, 1.0)
        self.alpha = alpha
        self.alpha_foreground = alpha_foreground
        self.threshold = threshold
        self.min_area = min_area
        self.open_size = open_size
        self.close_size = close_size
        self.reset_fraction = reset_fraction
        self._open = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (open_size, open_size))
        self._close = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (close_size, close_size))
        self.reset()

    def reset(self) -> None:
        """Forget the background (the next frame becomes it)."""
        self._bg = None
        self.foreground = None  # last cleaned foreground mask, all blobs (for the pipeline)

    def __call__(self, frame: np.ndarray, freeze=None) -> RoiResult:
        """Process one working-resolution frame ``(H, W)`` or ``(H, W, C)`` uint8.

        ``freeze`` is a box ``(x, y, w, h)`` where the background must not learn (the tracked
        hand). Returns the largest moving blob.
        """
        h, w = frame.shape[:2]
        if self._bg is None or self._bg.shape != frame.shape:
            self._bg = frame.astype(np.float32)
            self._bg_u8 = frame.copy()
            self._learn = np.empty((h, w), np.uint8)
            self.foreground = np.zeros((h, w), np.uint8)
            return RoiResult(None, self.foreground, 0)
        diff = _channel_max(cv2.absdiff(frame, self._bg_u8))
        _, raw = cv2.threshold(diff, self.threshold, 255, cv2.THRESH_BINARY)
        moving = cv2.countNonZero(raw)
        if moving > self.reset_fraction * h * w:
            self._bg[...] = frame
            self._bg_u8[...] = frame
            self.foreground = np.zeros((h, w), np.uint8)
            return RoiResult(None, self.foreground, 0)
        fg = cv2.morphologyEx(raw, cv2.MORPH_OPEN, self._open)
        fg = cv2.morphologyEx(fg, cv2.MORPH_CLOSE, self._close)
        self.foreground = fg
        # Background learning: fast where still, slow where moving, never inside `freeze`.
        learn = _freeze_mask((h, w), freeze, self._learn)
        still = cv2.bitwise_and(learn, cv2.bitwise_not(fg))
        cv2.accumulateWeighted(frame, self._bg, self.alpha, mask=still)
        if self.alpha_foreground > 0:
            cv2.accumulateWeighted(frame, self._bg, self.alpha_foreground, mask=cv2.bitwise_and(learn, fg))
        self._bg_u8 = cv2.convertScaleAbs(self._bg)
        return _largest_blob(fg, self.min_area * h * w)


def _largest_blob(mask, min_area):
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    if n <= 1:
        return RoiResult(None, np.zeros_like(mask), 0)
    areas = stats[1:, cv2.CC_STAT_AREA]
    i = int(np.argmax(areas)) + 1
    area = int(stats[i, cv2.CC_STAT_AREA])
    if area < min_area:
        return RoiResult(None, np.zeros_like(mask), 0)
    x, y, w, h = (int(v) for v in stats[i, :4])
    blob = cv2.compare(labels, i, cv2.CMP_EQ)
    return RoiResult((x, y, w, h), blob, area)


class ColourEdgeROI:
    """Moving colour edges: background subtraction and area filtering in the edge domain.

    Parameters
    ----------
    low, high : float, default=40, 110
        Canny hysteresis thresholds, applied to each colour channel (the union is the binary
        edge image).
    alpha : float, default=0.05
        Learning rate of the background colour-edge image.
    threshold : float, default=60
        Difference between the current and the background colour-edge image above which an
        edge pixel is new (moving).
    dilate : int, default=5
        Moving edges are dilated by this kernel before area filtering so that one object's
        broken edges form one component.
    min_area : float, default=0.002
        Smallest dilated component kept, as a fraction of the frame area.

    Notes
    -----
    "Colour edges" are the frame's pixels where a binary edge is set (0 elsewhere), so the
    edge background remembers both where edges were and what colour they carried: a skin edge
    that passes over a background edge of another colour still counts as moving.
    """

    def __init__(self, low=40.0, high=110.0, alpha=0.05, threshold=60.0, dilate=5, min_area=0.002):
        _check_number(low, "low", "ColourEdgeROI", 0.0)
        _check_number(high, "high", "ColourEdgeROI", 0.0)
        _check_number(alpha, "alpha", "ColourEdgeROI", 0.0, 1.0)
        _check_number(threshold, "threshold", "ColourEdgeROI", 0.0, 255.0)
        _check_number(dilate, "dilate", "ColourEdgeROI", 1, integer=True)
        _check_number(min_area, "min_area", "ColourEdgeROI", 0.0, 1.0)
        self.low = low
        self.high = high
        self.alpha = alpha
        self.threshold = threshold
        self.dilate = dilate
        self.min_area = min_area
        self._kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (dilate, dilate))
        self.reset()

    def reset(self) -> None:
        """Forget the edge background."""
        self._bg = None

    def edges(self, frame: np.ndarray) -> np.ndarray:
        """Binary edges ``(H, W)`` uint8: union of the per-channel Canny edges."""
        if frame.ndim == 2:
            return cv2.Canny(frame, self.low, self.high)
        e = cv2.Canny(frame[:, :, 0], self.low, self.high)
        for c in range(1, frame.shape[2]):
            e = cv2.bitwise_or(e, cv2.Canny(frame[:, :, c], self.low, self.high))
        return e

    def __call__(self, frame: np.ndarray, freeze=None) -> RoiResult:
        """Process one working-resolution frame; returns the moving colour-edge pixels."""
        h, w = frame.shape[:2]
        edges = self.edges(frame)
        colour_edges = cv2.bitwise_and(frame, frame, mask=edges)
        if self._bg is None or self._bg.shape != colour_edges.shape:
            self._bg = colour_edges.astype(np.float32)
            self._learn = np.empty((h, w), np.uint8)
            return RoiResult(None, np.zeros((h, w), np.uint8), 0)
        diff = _channel_max(cv2.absdiff(colour_edges, cv2.convertScaleAbs(self._bg)))
        _, moving = cv2.threshold(diff, self.threshold, 255, cv2.THRESH_BINARY)
        moving = cv2.bitwise_and(moving, edges)
        cv2.accumulateWeighted(colour_edges, self._bg, self.alpha, mask=_freeze_mask((h, w), freeze, self._learn))
        # Area filtering in the edge domain, on the dilated moving edges ...
        grown = cv2.dilate(moving, self._kernel)
        n, labels, stats, _ = cv2.connectedComponentsWithStats(grown, connectivity=8)
        if n <= 1:
            return RoiResult(None, np.zeros((h, w), np.uint8), 0)
        keep = np.zeros(n, np.uint8)
        keep[1:][stats[1:, cv2.CC_STAT_AREA] >= self.min_area * h * w] = 255
        kept = keep[labels]
        # ... intersected with the colour edges: only real edge pixels of big moving things.
        out = cv2.bitwise_and(kept, edges)
        area = cv2.countNonZero(out)
        if area == 0:
            return RoiResult(None, out, 0)
        x, y, bw, bh = cv2.boundingRect(out)
        return RoiResult((x, y, bw, bh), out, area)
