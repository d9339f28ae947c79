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

from dataclasses import dataclass, field

import cv2
import numpy as np

__all__ = ["RoiResult", "MotionROI", "ArmCut", "ColourEdgeROI", "SkinBox", "SkinHistogram", "box_intersection", "box_iou", "boxes_about"]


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
    candidates : list of RoiResult
        `MotionROI`: every hand candidate, largest first (this result is the first).
    """

    box: tuple[int, int, int, int] | None
    mask: np.ndarray
    area: int = 0
    candidates: list = field(default_factory=list)


def boxes_about(box, n, rng, shift, scale) -> list:
    """``n`` random boxes about ``box`` ``(x, y, w, h)``: the centre moved by up to ``shift`` of
    the width and height, each side scaled by ``exp(u)``, ``u`` uniform in +-``scale``
    (``rng``: a numpy Generator)."""
    x, y, w, h = box
    out = []
    for _ in range(n):
        dx, dy = rng.uniform(-shift, shift, 2)
        sw, sh = np.exp(rng.uniform(-scale, scale, 2))
        bw, bh = w * sw, h * sh
        out.append((x + w / 2 + dx * w - bw / 2, y + h / 2 + dy * h - bh / 2, bw, bh))
    return out


def box_intersection(a, b) -> float:
    """Area of the overlap of two ``(x, y, w, h)`` boxes (0 when they do not overlap)."""
    iw = min(a[0] + a[2], b[0] + b[2]) - max(a[0], b[0])
    ih = min(a[1] + a[3], b[1] + b[3]) - max(a[1], b[1])
    return float(iw * ih) if iw > 0 and ih > 0 else 0.0


def box_iou(a, b) -> float:
    """Intersection over union of two ``(x, y, w, h)`` boxes; 0 if either is None."""
    if a is None or b is None:
        return 0.0
    inter = box_intersection(a, b)
    if inter == 0.0:
        return 0.0
    return inter / float(a[2] * a[3] + b[2] * b[3] - inter)


def _check_number(value, name, owner, low, high=None, integer=False):
    kind = "an int" if integer else "a number"
    ok = isinstance(value, (int, np.integer)) if integer else isinstance(value, (int, float, np.number))
    if isinstance(value, bool) or not ok or value < low or (high is not None and value > high):
        bound = f">= {low}" if high is None else f"in [{low}, {high}]"
        raise ValueError(
            f"The '{name}' parameter of {owner} must be {kind} {bound}. Got {value!r} instead."
        )


def _freeze_mask(shape, freeze, out):
    """255 where the background may learn, 0 inside the ``freeze`` box (or list of boxes)."""
    out.fill(255)
    if freeze is None:
        return out
    boxes = [freeze] if len(freeze) == 4 and not isinstance(freeze[0], (tuple, list)) else freeze
    for x, y, w, h in boxes:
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


def _median(a):
    """``np.median`` of an array, by one partition (a tenth of np.median's time on the few
    thousand values of a working frame's sample; the same value)."""
    a = a.ravel()
    k = a.size // 2
    if a.size % 2:
        return float(np.partition(a, k)[k])
    part = np.partition(a, (k - 1, k))
    return float((part[k - 1] + part[k]) / 2)


def _components(mask):
    """``cv2.connectedComponentsWithStats`` (8-connected) with 16-bit labels wherever every
    possible label fits in them: half the time of 32-bit ones on working-size masks."""
    h, w = mask.shape[:2]
    # 8-connected components are at most one per 2 x 2 pixels, plus the background's label
    ltype = cv2.CV_16U if ((h + 1) // 2) * ((w + 1) // 2) + 1 <= 65535 else cv2.CV_32S
    return cv2.connectedComponentsWithStats(mask, connectivity=8, ltype=ltype)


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
    open_size, close_size : int, default=3, 5
        Morphological opening (removes speckle) and closing (merges adjacent blobs) kernels.
    reset_fraction : float, default=0.6
        When more than this fraction of the frame moves at once (the camera moved, the light
        switched) the background is re-learnt from the current frame.
    arm_cut : bool, default=True
        Keep only the hand end of a blob that enters from a frame border (`ArmCut`).
    arm_length : float, default=3.75
        `ArmCut`'s hand length in palm radii.
    max_candidates : int, default=5
        The largest blobs kept as hand candidates (``RoiResult.candidates``); the tracker
        follows each and the SVMs tell the hand from other movers.
    gain : bool, default=False
        Compensate a change of the room's light (a lamp switched, a cloud, a webcam's automatic
        exposure): before differencing, the background is scaled by the median ratio of frame
        to background (over every 4th pixel of every 4th row, so a hand is a minority of them).
        Without it, a light level 10-30 % lower marks much of a bright room as moving until the
        background has re-learnt it. The recogniser turns it on (`RecognizerConfig.motion`).
    dark_threshold : float or None, default=None
        Where the background is dark the threshold falls towards this: it is ``threshold``
        where the background's brightest channel is at least ``dark_level`` and in proportion
        below, down to ``dark_threshold`` (a dark hand differs from a dark wall by fewer grey
        levels than the noise allows everywhere else). None: ``threshold`` everywhere. Measured
        (issue 5; the 200-clip CNN with its localiser, not retrained, five held-out sets, 245
        segments): 12 took detection from 80.6 % to 81.8 % at the same 2.2 false alarms per
        minute, the gestures the ROI lost from 15 to 7 (the darkest skin tones 67.7 -> 73.9 %,
        the lightest 87.6 -> 84.8 %); with a hold of 8 frames 78 % with 0.4 against 74 %.
        Through the camera channel it taught COACH worse, so it is not the recogniser's default.
    dark_level : float, default=64
        The background level (grey levels) from which ``threshold`` applies in full.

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
                 open_size=3, close_size=5, reset_fraction=0.6, arm_cut=True, arm_length=3.75, max_candidates=5,
                 gain=False, dark_threshold=None, dark_level=64.0):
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
        self.arm_cut = arm_cut
        _check_number(max_candidates, "max_candidates", "MotionROI", 1, integer=True)
        self.max_candidates = max_candidates
        self.arm_length = arm_length
        if not isinstance(gain, (bool, np.bool_)):
            raise ValueError(f"The 'gain' parameter of MotionROI must be True or False. Got {gain!r} instead.")
        self.gain = bool(gain)
        if dark_threshold is not None:
            _check_number(dark_threshold, "dark_threshold", "MotionROI", 0.0, threshold)
        _check_number(dark_level, "dark_level", "MotionROI", 1.0, 255.0)
        self.dark_threshold = dark_threshold
        self.dark_level = dark_level
        self._dark_lut = None
        if dark_threshold is not None and dark_threshold < threshold:
            # The threshold at each background level v, floored: an integer difference d is
            # above the real threshold L exactly when it is above floor(L).
            level = np.clip(np.arange(256) * (threshold / dark_level), dark_threshold, threshold)
            self._dark_lut = np.floor(level).astype(np.uint8)
        self._arm = ArmCut(length=arm_length) if arm_cut else None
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
            self._scaled = np.empty_like(frame)  # the background at the frame's light (gain)
            self._learn = np.empty((h, w), np.uint8)
            self.foreground = np.zeros((h, w), np.uint8)
            return RoiResult(None, self.foreground, 0, [])
        ref = self._bg_u8
        if self.gain:
            # the room's light level relative to the background's (robust to a hand: the median)
            ratio = _median((frame[::4, ::4].astype(np.float32) + 1.0) / (self._bg[::4, ::4] + 1.0))
            if abs(ratio - 1.0) > 0.01:
                ref = cv2.convertScaleAbs(self._bg, self._scaled, alpha=ratio)
        diff = _channel_max(cv2.absdiff(frame, ref))
        if self._dark_lut is None:
            _, raw = cv2.threshold(diff, self.threshold, 255, cv2.THRESH_BINARY)
        else:
            # where the room is dark a hand differs from it by fewer grey levels
            raw = cv2.compare(diff, cv2.LUT(_channel_max(ref), self._dark_lut), cv2.CMP_GT)
        moving = cv2.countNonZero(raw)
        if moving > self.reset_fraction * h * w:
            self._bg[...] = frame
            self._bg_u8[...] = frame
            self.foreground = np.zeros((h, w), np.uint8)
            return RoiResult(None, self.foreground, 0, [])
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
        return self._candidates(fg, self.min_area * h * w)

    def blobs(self, mask: np.ndarray, limit: int) -> list:
        """The ``limit`` largest blobs of another ``mask`` of the working frame's size, found as
        the moving blobs are (``min_area``, the arm cut): boxes ``(x, y, w, h)``."""
        h, w = mask.shape[:2]
        return [c.box for c in self._candidates(mask, self.min_area * h * w).candidates[:limit]]

    def _candidates(self, fg, min_area):
        n, labels, stats, _ = _components(fg)
        if n <= 1:
            return RoiResult(None, np.zeros_like(fg), 0, [])
        areas = stats[1:, cv2.CC_STAT_AREA]
        order = np.argsort(-areas, kind="stable")[: self.max_candidates] + 1
        out = []
        H, W = fg.shape
        for i in order:
            if stats[i, cv2.CC_STAT_AREA] < min_area:
                break
            # the blob's own box and a ring of one pixel (the same distance transform inside as
            # on the whole frame): the arm cut's pixel work on a blob, not on the frame
            x, y, bw, bh = (int(v) for v in stats[i, :4])
            x0, y0, x1, y1 = max(x - 1, 0), max(y - 1, 0), min(x + bw + 1, W), min(y + bh + 1, H)
            part = cv2.compare(labels[y0:y1, x0:x1], int(i), cv2.CMP_EQ)
            blob = np.zeros((H, W), np.uint8)
            if self._arm is not None and (x == 0 or y == 0 or x + bw == W or y + bh == H):
                box, part = self._arm._cut(part, x0, y0, H, W)
                blob[y0:y1, x0:x1] = part
                out.append(RoiResult(box, blob, int(cv2.countNonZero(part))))
            else:
                blob[y0:y1, x0:x1] = part
                out.append(RoiResult((x, y, bw, bh), blob, int(stats[i, cv2.CC_STAT_AREA])))
        if not out:
            return RoiResult(None, np.zeros_like(fg), 0, [])
        first = out[0]
        return RoiResult(first.box, first.mask, first.area, out)


class ArmCut:
    """Keep the hand end of an arm-shaped blob.

    A hand seldom comes alone: the forearm (bare or in a sleeve) enters from a frame border and
    moves with it, so the largest moving blob is hand + arm. The arm touches the border; the
    hand is the far end. The blob is measured along the line from where it touches the border
    to its farthest pixel; the palm's radius ``r`` is the largest inscribed circle in the far
    half (distance transform); the hand is the part within ``length * r`` of the far end. A
    blob that touches no border is kept whole.

    Parameters
    ----------
    length : float, default=4.5
        Hand length (wrist to finger tip) in palm radii.
    min_border : int, default=3
        Border pixels the blob must touch to count as entering the frame.

    Examples
    --------
    >>> m = np.zeros((60, 80), np.uint8)
    >>> m[20:60, 36:44] = 255                 # a forearm from the bottom border
    >>> _ = cv2.circle(m, (40, 16), 8, 255, -1)   # the hand on its end
    >>> ArmCut()(m)[0]
    (32, 8, 17, 37)
    """

    def __init__(self, length=4.5, min_border=3):
        _check_number(length, "length", "ArmCut", 0.5)
        _check_number(min_border, "min_border", "ArmCut", 1, integer=True)
        self.length = length
        self.min_border = min_border

    def __call__(self, blob: np.ndarray):
        """``(box, mask)`` of the hand part of the binary ``blob`` (one component, 255)."""
        return self._cut(blob, 0, 0, *blob.shape)

    def _cut(self, blob, ox, oy, h, w):
        """`__call__` on ``blob``, the part at ``(ox, oy)`` of an ``h x w`` frame (the blob's
        box with a ring of one background pixel where the frame has room): the box in frame
        pixels, the mask of ``blob``'s shape."""
        ys0, xs0 = np.nonzero(blob)
        if len(xs0) == 0:
            return None, blob
        xs, ys = xs0 + ox, ys0 + oy
        on_border = (xs == 0) | (ys == 0) | (xs == w - 1) | (ys == h - 1)
        if np.count_nonzero(on_border) < self.min_border:
            return _box_of(xs, ys), blob
        ex, ey = xs[on_border].mean(), ys[on_border].mean()
        dx, dy = xs - ex, ys - ey
        far = int(np.argmax(dx * dx + dy * dy))
        norm = float(np.hypot(dx[far], dy[far]))
        if norm < 1.0:
            return _box_of(xs, ys), blob
        proj = (dx * dx[far] + dy * dy[far]) / norm
        pmax = float(proj.max())
        dist = cv2.distanceTransform(blob, cv2.DIST_L2, 3)
        far_half = proj >= pmax / 2
        r = float(dist[ys0[far_half], xs0[far_half]].max())
        keep = proj >= pmax - self.length * r
        if keep.all():
            return _box_of(xs, ys), blob
        hand = np.zeros_like(blob)
        hand[ys0[keep], xs0[keep]] = 255
        return _box_of(xs[keep], ys[keep]), hand


def _box_of(xs, ys):
    x0, y0 = int(xs.min()), int(ys.min())
    return (x0, y0, int(xs.max()) - x0 + 1, int(ys.max()) - y0 + 1)


class ColourEdgeROI:
    """Moving colour edges: background subtraction and area filtering in the edge domain.

    Parameters
    ----------
    low, high : float, default=40, 110
        Canny hysteresis thresholds, applied to each colour channel (the union is the binary
        edge image).
    alpha : float, default=0.05
        Learning rate of the edge background.
    rare : float, default=0.3
        An edge pixel is new (moving) where the background had an edge less often than this
        fraction of the time — flickering texture edges are not.
    threshold : float, default=40
        ... or where the colour it carries differs from the background's colour at that edge
        by more than this (a hand's edge over a background edge).
    dilate : int, default=5
        Moving edges are dilated by this kernel before area filtering so that one object's
        broken edges form one component.
    min_area : float, default=0.002
        Smallest dilated component kept, as a fraction of the frame area.

    Notes
    -----
    "Colour edges" are the frame's pixels where a binary edge is set. The edge background
    holds, per pixel, how often an edge was there (a running average of the binary edges) and
    the colour those edges carried (learnt on edge pixels only).
    """

    def __init__(self, low=40.0, high=110.0, alpha=0.05, rare=0.3, threshold=40.0, dilate=5,
                 min_area=0.002):
        _check_number(low, "low", "ColourEdgeROI", 0.0)
        _check_number(high, "high", "ColourEdgeROI", 0.0)
        _check_number(alpha, "alpha", "ColourEdgeROI", 0.0, 1.0)
        _check_number(rare, "rare", "ColourEdgeROI", 0.0, 1.0)
        _check_number(threshold, "threshold", "ColourEdgeROI", 0.0, 255.0)
        _check_number(dilate, "dilate", "ColourEdgeROI", 1, integer=True)
        _check_number(min_area, "min_area", "ColourEdgeROI", 0.0, 1.0)
        self.low = low
        self.high = high
        self.alpha = alpha
        self.rare = rare
        self.threshold = threshold
        self.dilate = dilate
        self.min_area = min_area
        self._kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (dilate, dilate))
        self.reset()

    def reset(self) -> None:
        """Forget the edge background."""
        self._freq = None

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
        if self._freq is None or self._freq.shape != (h, w) or self._col.shape != frame.shape:
            self._freq = edges.astype(np.float32)  # 0..255 scale: 255 = always an edge
            self._col = frame.astype(np.float32)
            self._learn = np.empty((h, w), np.uint8)
            return RoiResult(None, np.zeros((h, w), np.uint8), 0)
        new = cv2.compare(self._freq, self.rare * 255.0, cv2.CMP_LT)
        diff = _channel_max(cv2.absdiff(frame, cv2.convertScaleAbs(self._col)))
        _, recoloured = cv2.threshold(diff, self.threshold, 255, cv2.THRESH_BINARY)
        moving = cv2.bitwise_and(edges, cv2.bitwise_or(new, recoloured))
        learn = _freeze_mask((h, w), freeze, self._learn)
        cv2.accumulateWeighted(edges, self._freq, self.alpha, mask=learn)
        cv2.accumulateWeighted(frame, self._col, self.alpha, mask=cv2.bitwise_and(learn, edges))
        # Area filtering in the edge domain, on the dilated moving edges ...
        grown = cv2.dilate(moving, self._kernel)
        n, labels, stats, _ = _components(grown)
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


class SkinHistogram:
    """The colour of one person's hand, learnt from the stream: a hue-saturation histogram.

    A fixed chroma range misses a hand in dim light (8-bit chroma shrinks towards grey with the
    light: on held-out renders at a fifth of the usual brightness, 3-6 % of the hand's moving
    pixels were in range) and takes a skin-coloured face or poster for one. Like CamShift's
    colour model, this one is learnt from the hand itself: `learn` adds the hue-saturation
    histogram of pixels known to be hand (the moving pixels of a track whose window read a
    gesture); `observe` keeps a histogram of whole frames. A pixel is hand where its colour is
    more frequent among the hand's pixels than among the frame's (the ratio of the two
    normalised histograms, each smoothed over neighbouring bins, is at least ``ratio``). Hue and
    saturation, unlike YCrCb's chroma, do not shrink with the light.

    Parameters
    ----------
    bins : (int, int), default=(30, 32)
        Hue (OpenCV's 0-180) and saturation (0-256) bins.
    decay : float, default=0.02
        Each `learn` call first scales the hand histogram by ``1 - decay`` (the hand's colour
        changes with the light; a wrong sample is forgotten); each `observe` call mixes the
        frame's normalised histogram into the frame model with this weight.
    min_samples : float, default=300
        The model is `ready` once the (decayed) hand pixel count reaches this.
    ratio : float, default=0.5
        Smallest ``hand / (hand + frame)`` of the normalised histograms that counts as hand.
    hue : (low, high) or None, default=(170, 25)
        Only pixels of a hue in this range (OpenCV's 0-180; ``low > high`` wraps through red)
        and of saturation at least ``min_saturation`` are learnt: the moving pixels of a hand's
        box include its sleeve. None: every pixel given. Skin hues stay in this range in dim
        light (held-out renders, issue 5: 73-97 % of the hand's moving pixels, 27-66 % of other
        movers'); learning every pixel found the hand less often.
    min_saturation : int, default=30
        See ``hue``.

    Examples
    --------
    >>> img = np.full((20, 20, 3), (200, 90, 40), np.uint8)      # a blue wall (BGR)
    >>> img[5:15, 5:15] = (60, 90, 170)                          # a brown hand
    >>> hsv = cv2.cvtColor(img, cv2.COLOR_BGR2HSV)
    >>> model = SkinHistogram(min_samples=50)
    >>> model.observe(hsv)
    >>> hand = np.zeros((20, 20), np.uint8); hand[5:15, 5:15] = 255
    >>> model.learn(hsv, hand)
    >>> model.ready, int(cv2.countNonZero(model.mask(hsv)))
    (True, 100)
    """

    def __init__(self, bins=(30, 32), decay=0.02, min_samples=300.0, ratio=0.5, hue=(170, 25),
                 min_saturation=30):
        if (not isinstance(bins, (tuple, list)) or len(bins) != 2
                or any(isinstance(b, bool) or not isinstance(b, (int, np.integer)) or not 2 <= b <= 256 for b in bins)):
            raise ValueError(
                f"The 'bins' parameter of SkinHistogram must be a pair of ints in [2, 256]. Got {bins!r} instead."
            )
        _check_number(decay, "decay", "SkinHistogram", 0.0, 1.0)
        _check_number(min_samples, "min_samples", "SkinHistogram", 0.0)
        _check_number(ratio, "ratio", "SkinHistogram", 0.0, 1.0)
        if hue is not None and (not isinstance(hue, (tuple, list)) or len(hue) != 2 or any(
                isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 0 <= v <= 180 for v in hue)):
            raise ValueError(
                f"The 'hue' parameter of SkinHistogram must be None or a (low, high) pair of ints in "
                f"[0, 180]. Got {hue!r} instead."
            )
        _check_number(min_saturation, "min_saturation", "SkinHistogram", 0, 255, integer=True)
        self.hue = None if hue is None else (int(hue[0]), int(hue[1]))
        self.min_saturation = int(min_saturation)
        self.bins = (int(bins[0]), int(bins[1]))
        self.decay = float(decay)
        self.min_samples = float(min_samples)
        self.ratio = float(ratio)
        self.reset()

    def reset(self) -> None:
        """Forget the hand and the frames (a new stream, maybe a new person)."""
        self._hand = np.zeros(self.bins, np.float64)
        self._frame = None
        self.samples = 0.0
        self._table = None  # the hand/not-hand lookup of the current histograms (built on demand)

    @property
    def ready(self) -> bool:
        """True once enough hand pixels were learnt for `mask` to be trusted."""
        return self.samples >= self.min_samples and self._frame is not None

    def _hist(self, hsv, mask):
        h = cv2.calcHist([hsv], [0, 1], mask, list(self.bins), [0, 180, 0, 256])
        return h.astype(np.float64)

    def observe(self, hsv: np.ndarray) -> None:
        """Mix one whole HSV frame ``(H, W, 3)`` uint8 into the frame model."""
        h = self._hist(hsv, None)
        h /= max(h.sum(), 1.0)
        if self._frame is None:
            self._frame = h
        else:
            self._frame *= 1.0 - self.decay
            self._frame += self.decay * h
        self._table = None

    def learn(self, hsv: np.ndarray, mask: np.ndarray) -> None:
        """Add the pixels of ``hsv`` where ``mask`` (uint8, 255) is set to the hand model (those
        of the ``hue`` range, if one is given)."""
        if self.hue is not None:
            lo, hi = self.hue
            s = self.min_saturation
            if lo <= hi:
                prior = cv2.inRange(hsv, (lo, s, 0), (hi, 255, 255))
            else:
                prior = cv2.bitwise_or(cv2.inRange(hsv, (lo, s, 0), (180, 255, 255)),
                                       cv2.inRange(hsv, (0, s, 0), (hi, 255, 255)))
            mask = cv2.bitwise_and(mask, prior)
        h = self._hist(hsv, mask)
        n = float(h.sum())
        if n == 0:
            return
        self._hand *= 1.0 - self.decay
        self._hand += h
        self.samples = self.samples * (1.0 - self.decay) + n
        self._table = None

    def table(self) -> np.ndarray:
        """``bins`` float32 lookup: 255 where a colour counts as hand, else 0."""
        if self._table is None:
            # neighbouring bins share mass: a hand seen under one light is found under the next
            hand = cv2.GaussianBlur(self._hand, (3, 3), 0, borderType=cv2.BORDER_REPLICATE)
            frame = cv2.GaussianBlur(self._frame, (3, 3), 0, borderType=cv2.BORDER_REPLICATE)
            hand = hand / max(hand.sum(), 1e-12)
            frame = frame / max(frame.sum(), 1e-12)
            p = hand / np.maximum(hand + frame, 1e-12)
            self._table = np.where((p >= self.ratio) & (hand > 0), 255.0, 0.0).astype(np.float32)
        return self._table

    def mask(self, hsv: np.ndarray) -> np.ndarray:
        """``(H, W)`` uint8: 255 where the pixel's colour counts as hand (all 0 before `ready`)."""
        if not self.ready:
            return np.zeros(hsv.shape[:2], np.uint8)
        return cv2.calcBackProject([hsv], [0, 1], self.table(), [0, 180, 0, 256], 1)


class SkinBox:
    """Cut a tracked box down to the hand: the largest skin-coloured moving region inside it.

    The moving blob a track follows is often more than the hand: the sleeve or forearm that
    moves with it (when it does not reach a frame border `ArmCut` cannot tell), or a moving
    thing behind that touches it. Measured on held-out renders (issue 5), the tracked box
    covered a median 95 % of the annotated hand box but only half of the box was hand. Skin
    chroma (YCrCb, independent of brightness over the usual skin tones) inside the moving mask
    picks the hand out of those; the box of its largest connected region is the new box. A fixed
    range misses a hand in dim light and finds a skin-coloured face: with ``adaptive`` the
    stream's own hand colour (`SkinHistogram`) replaces it once learnt.

    Parameters
    ----------
    cr, cb : (low, high) pairs, default=(135, 180), (70, 135)
        Skin range of the Cr and Cb channels (OpenCV's 8-bit YCrCb). Chosen on held-out renders
        (box IoU with the annotation, 5 ranges about the classic (133-173, 77-127)).
    min_fraction : float, default=0.1
        The box is kept as it is unless at least this fraction of its moving pixels is skin
        (a gloved hand, a grey frame: no colour to go by).
    min_pixels : int, default=10
        ... and at least this many.
    adaptive : dict or None, default=None
        Keyword parameters of a `SkinHistogram` that learns this stream's hand colour from
        `learn` (the recogniser passes the tracks whose windows read a gesture) and, once
        ready, replaces the fixed range; None: the fixed range only.
    join : float, default=0
        Skin regions whose boxes come within ``join`` times the largest region's side of it
        join its box (a finger the mask cut off the palm); 0: the largest region alone.
    keep_fraction : float, default=1
        A box whose moving pixels are at least this fraction skin is kept whole (it is mostly
        hand: cutting it would only lose the fingers the mask missed); 1: always cut.

    Examples
    --------
    >>> frame = np.full((60, 80, 3), 90, np.uint8)
    >>> frame[10:30, 20:40] = (120, 160, 220)        # a skin-coloured hand (BGR)
    >>> frame[30:60, 25:35] = (160, 60, 40)          # its blue sleeve, moving with it
    >>> moving = np.zeros((60, 80), np.uint8); moving[10:60, 20:40] = 255
    >>> SkinBox()(frame, moving, (20, 10, 20, 50))
    (20, 10, 20, 20)
    """

    def __init__(self, cr=(135, 180), cb=(70, 135), min_fraction=0.1, min_pixels=10, adaptive=None,
                 join=0.0, keep_fraction=1.0):
        for name, pair in (("cr", cr), ("cb", cb)):
            if (not isinstance(pair, (tuple, list)) or len(pair) != 2
                    or any(isinstance(v, bool) or not isinstance(v, (int, float, np.number)) for v in pair)
                    or not 0 <= pair[0] <= pair[1] <= 255):
                raise ValueError(
                    f"The '{name}' parameter of SkinBox must be a (low, high) pair with "
                    f"0 <= low <= high <= 255. Got {pair!r} instead."
                )
        _check_number(min_fraction, "min_fraction", "SkinBox", 0.0, 1.0)
        _check_number(min_pixels, "min_pixels", "SkinBox", 1, integer=True)
        if adaptive is not None and not isinstance(adaptive, dict):
            raise ValueError(
                f"The 'adaptive' parameter of SkinBox must be a dict of SkinHistogram parameters or "
                f"None. Got {adaptive!r} instead."
            )
        _check_number(join, "join", "SkinBox", 0.0, 10.0)
        _check_number(keep_fraction, "keep_fraction", "SkinBox", 0.0, 1.0)
        self.cr = tuple(cr)
        self.cb = tuple(cb)
        self.min_fraction = min_fraction
        self.min_pixels = min_pixels
        self.adaptive = adaptive
        self.join = join
        self.keep_fraction = keep_fraction
        self.model = SkinHistogram(**adaptive) if adaptive is not None else None
        self._lo = np.array([0, cr[0], cb[0]], np.uint8)
        self._hi = np.array([255, cr[1], cb[1]], np.uint8)
        self._hand = None  # skin-coloured moving pixels of the prepared frame
        self._moving = None
        self._hsv = None

    def reset(self) -> None:
        """Forget the learnt hand colour (a new stream)."""
        if self.model is not None:
            self.model.reset()
        self._hand = self._moving = self._hsv = None

    def prepare(self, frame: np.ndarray, moving: np.ndarray) -> None:
        """Find the skin-coloured moving pixels of one frame, for the `cut` calls that follow.

        ``frame`` is BGR ``(H, W, 3)`` uint8 (a grey frame: no colour, `cut` keeps the boxes),
        ``moving`` the ``(H, W)`` moving mask (255 = moving). With ``adaptive``, the colour model
        sees the frame, and once it is `SkinHistogram.ready` its hand colours replace the fixed
        range."""
        self._moving = moving
        if frame.ndim != 3:
            self._hand = self._hsv = None
            return
        if self.model is not None:
            self._hsv = cv2.cvtColor(frame, cv2.COLOR_BGR2HSV)
            self.model.observe(self._hsv)
            if self.model.ready:
                self._hand = cv2.bitwise_and(moving, self.model.mask(self._hsv))
                return
        skin = cv2.inRange(cv2.cvtColor(frame, cv2.COLOR_BGR2YCrCb), self._lo, self._hi)
        self._hand = cv2.bitwise_and(moving, skin)

    @property
    def hand_mask(self):
        """The skin-coloured moving pixels of the `prepare`-d frame (255), or None (a grey frame)."""
        return self._hand

    @property
    def learnt(self) -> bool:
        """True once the hand's colour was learnt (``adaptive``) and replaces the fixed range."""
        return self.model is not None and self.model.ready

    def learn(self, box) -> None:
        """Teach the colour model the moving pixels inside ``box`` of the `prepare`-d frame (a
        hand: a track whose window read a gesture). Without ``adaptive``, nothing."""
        if self.model is None or self._hsv is None or box is None:
            return
        h, w = self._moving.shape
        x, y, bw, bh = box
        x0, y0 = max(int(np.floor(x)), 0), max(int(np.floor(y)), 0)
        x1, y1 = min(int(np.ceil(x + bw)), w), min(int(np.ceil(y + bh)), h)
        if x1 <= x0 or y1 <= y0:
            return
        # the box's pixels only: the histogram of the moving ones is the same as of a frame-sized
        # mask holding them, without a frame of work per track and frame
        self.model.learn(self._hsv[y0:y1, x0:x1], self._moving[y0:y1, x0:x1])

    def cut(self, box):
        """The hand's box ``(x, y, w, h)`` inside ``box`` on the `prepare`-d frame, or ``box``."""
        if box is None or self._hand is None:
            return box
        h, w = self._hand.shape
        x, y, bw, bh = box
        x0, y0 = max(int(np.floor(x)), 0), max(int(np.floor(y)), 0)
        x1, y1 = min(int(np.ceil(x + bw)), w), min(int(np.ceil(y + bh)), h)
        if x1 <= x0 or y1 <= y0:
            return box
        hand = self._hand[y0:y1, x0:x1]
        n = cv2.countNonZero(hand)
        m = cv2.countNonZero(self._moving[y0:y1, x0:x1])
        if n < self.min_pixels or n < self.min_fraction * m:
            return box
        if self.keep_fraction < 1.0 and n >= self.keep_fraction * m:
            return box  # the box is mostly hand already: a cut would only lose fingers
        # outer contours rather than connectedComponentsWithStats: a third of the time, and the
        # same boxes on the held-out renders (the area of the outline ranks the regions)
        outlines, _ = cv2.findContours(hand, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        largest = max(outlines, key=lambda c: (cv2.contourArea(c), len(c)))
        sx, sy, sw, sh = cv2.boundingRect(largest)
        if self.join > 0 and len(outlines) > 1:
            # a finger the mask cut off the palm: regions near the largest join its box
            gap = self.join * max(sw, sh)
            ax0, ay0, ax1, ay1 = sx, sy, sx + sw, sy + sh
            for c in outlines:
                cx, cy, cw, ch = cv2.boundingRect(c)
                if (cx <= sx + sw + gap and cx + cw >= sx - gap
                        and cy <= sy + sh + gap and cy + ch >= sy - gap):
                    ax0, ay0 = min(ax0, cx), min(ay0, cy)
                    ax1, ay1 = max(ax1, cx + cw), max(ay1, cy + ch)
            sx, sy, sw, sh = ax0, ay0, ax1 - ax0, ay1 - ay0
        return (x0 + sx, y0 + sy, sw, sh)

    def __call__(self, frame: np.ndarray, moving: np.ndarray, box):
        """`prepare` then `cut`: the hand's box inside ``box`` (same pixels as ``frame``)."""
        self.prepare(frame, moving)
        return self.cut(box)
