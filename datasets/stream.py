"""`GestureStream`: a person showing gestures to a webcam, rendered frame by frame, no disk.

"Show gesture g from time t for d seconds" schedules a hold; `frame(t)` renders the frame at
any time t (random access: the frame is a pure function of the seed, the holds and t). The hand
comes in from along its arm about half a second before a hold, holds the pose while drifting
and trembling a little, moves straight on to the next gesture when that follows within
`max_gap` seconds (through an in-between pose, never a gesture pose), or leaves.

Per frame only 2D work happens (sprites are rendered once, `sprites.py`): warp, blend with
motion blur, the camera's light, white balance, gamma, flicker, noise and compression.
"""
from __future__ import annotations

import bisect
import dataclasses
from dataclasses import dataclass

import numpy as np

from .backgrounds import Scene
from .camera import Webcam
from .format import GESTURES
from .sprites import KEY_AXES, PX_PER_METRE, VIEWS, Appearance, Sprite, SpriteBank

__all__ = ["GestureStream", "StreamFrame", "Hold"]

_HAND_LENGTH = 0.19  # metres, wrist to middle fingertip


def _cv2():
    import cv2

    return cv2


def _smooth(u: float) -> float:
    u = min(max(u, 0.0), 1.0)
    return u * u * (3 - 2 * u)


def _lerp_angle(a: float, b: float, u: float) -> float:
    d = (b - a + 180.0) % 360.0 - 180.0
    return a + d * u


@dataclass(frozen=True)
class Hold:
    """One scheduled gesture: held from ``start`` to ``end`` seconds (end exclusive)."""

    gesture: str
    start: float
    end: float
    view: tuple[float, float]
    centre: tuple[float, float]
    angle: float               # in-plane rotation applied to the sprite, degrees CCW
    scale: float               # frame pixels per sprite pixel
    wobble: tuple              # drift/tremble/roll parameters
    entry: tuple[float, float]  # unit direction the hand comes from and leaves to
    out: float = 0.0            # how far along `entry` the whole hand is out of view, px


@dataclass
class StreamFrame:
    """What `GestureStream.render` returns for one instant.

    Attributes
    ----------
    image : (H, W, 3) uint8 BGR
    box : (x, y, w, h) or None
        The visible hand (palm, fingers, thumb; not the arm), from the render's mask.
    gesture : str or None
        The gesture held at this instant (None in transitions and without a hand).
    pose : str, tuple or None
        The pose actually drawn: a gesture, "relaxed", ("via", a, b), or None (no hand).
    mask : (H, W) uint8 or None
        The hand mask (0/255), when asked for.
    """

    image: np.ndarray
    box: tuple[int, int, int, int] | None
    gesture: str | None
    pose: object
    mask: np.ndarray | None = None


def _strips(img, pa, pb, d, length, colours) -> None:
    """Fill from segment pa-pb along d for ``length`` px, shaded across by ``colours``."""
    cv2 = _cv2()
    k = len(colours)
    u = np.linspace(0.0, 1.0, k)[:, None]
    edge = pa[None, :] + (pb - pa)[None, :] * u          # k points across the arm
    far = edge + length * d[None, :]
    quads = np.round(np.stack([edge[:-1], edge[1:], far[1:], far[:-1]], 1) * 16).astype(
        np.int32)
    shades = 0.5 * (colours[:-1] + colours[1:])
    for quad, shade in zip(quads, shades):
        cv2.fillConvexPoly(img, quad, shade.tolist(), cv2.LINE_AA, shift=4)


class GestureStream:
    """A subject in front of a webcam who shows the gestures they are told to, on demand.

    Parameters
    ----------
    seed : int
        Fixes the subject, the room, the camera and every random choice of each hold.
    size : (width, height)
        Frame size in pixels.
    fps : float
        Frame rate; frame index ``round(t * fps)`` seeds the per-frame noise.
    appearance : Appearance, optional
        The subject's look; by default drawn from ``seed``.
    scene : bool
        Draw the room, the person and distractors (False: a plain grey wall).
    effects : bool
        Apply the camera's light, colour, noise and compression.
    approach : float
        Seconds the hand takes to come in before a hold and to leave after one.
    max_gap : float
        Holds closer than this are joined by a direct transition (the hand stays in view).

    Examples
    --------
    >>> stream = GestureStream(seed=3)
    >>> hold = stream.show("positive", start_t=1.0, duration=1.5)
    >>> image = stream.frame(1.7)             # (240, 320, 3) uint8 BGR
    >>> out = stream.render(1.7); out.gesture, len(out.box)   # the hand's box, (x, y, w, h)
    ('positive', 4)
    """

    def __init__(self, seed: int = 0, size: tuple[int, int] = (320, 240), fps: float = 30.0,
                 appearance: Appearance | None = None, scene: bool = True,
                 effects: bool = True, approach: float = 0.5, max_gap: float = 1.2):
        if not (isinstance(size, (tuple, list)) and len(size) == 2
                and all(int(v) == v and v >= 16 for v in size)):
            raise ValueError(f"The 'size' parameter of GestureStream must be (width, height) "
                             f"with integers >= 16. Got {size!r} instead.")
        if not fps > 0:
            raise ValueError(f"The 'fps' parameter of GestureStream must be > 0. "
                             f"Got {fps!r} instead.")
        self.seed = int(seed)
        self.size = (int(size[0]), int(size[1]))
        self.fps = float(fps)
        self.approach = float(approach)
        self.max_gap = float(max_gap)
        ss = np.random.SeedSequence([self.seed, 0x6E57])
        r_app, r_scene, r_cam, r_subject, self._hold_seq = ss.spawn(5)
        self.appearance = appearance if appearance is not None else Appearance.sample(
            np.random.default_rng(r_app))
        rgb = np.array(self.appearance.skin) * 255
        self.camera = Webcam(np.random.default_rng(r_cam), self.size, effects)
        # the white balance never changes within a stream: bake it into the room and the
        # sprites once, so each frame needs only one single-channel tone curve
        wb = self.camera.wb if effects else np.ones(3)
        if scene:
            self.scene = Scene(self.size, np.random.default_rng(r_scene), skin_bgr=rgb[::-1],
                               colour_gain=wb)
        else:
            self.scene = None
            self._plain = np.clip(np.full((self.size[1], self.size[0], 3), 128.0) * wb, 0,
                                  255).astype(np.uint8)
        rs = np.random.default_rng(r_subject)
        # how far the subject holds the hand from the camera: hand height / frame height
        self._reach = rs.uniform(0.28, 0.6)
        self._side = rs.uniform(-0.6, 0.6)   # where they tend to hold it, left..right
        self.sprites = SpriteBank(self.appearance, rng_seed=self.seed, colour_gain=wb)
        self._holds: list[Hold] = []
        self._starts: list[float] = []
        self._n_shown = 0

    # --- scheduling ------------------------------------------------------------------------

    @property
    def holds(self) -> list[Hold]:
        """The scheduled holds, by start time."""
        return list(self._holds)

    def show(self, gesture: str, start_t: float, duration: float) -> Hold:
        """Schedule ``gesture`` held from ``start_t`` for ``duration`` seconds.

        The hand is posed for the whole of [start_t, start_t + duration); it comes into view
        during the `approach` seconds before (or transitions from the previous hold), so
        schedule a hold that long ahead of when it should be readable.

        Raises
        ------
        ValueError
            For an unknown gesture, a non-positive duration or a hold overlapping another.
        """
        if gesture not in GESTURES:
            raise ValueError(f"Unknown gesture {gesture!r}; expected one of "
                             f"{', '.join(GESTURES)}.")
        if not duration > 0:
            raise ValueError(f"The 'duration' of a hold must be > 0 seconds. Got {duration!r}.")
        start, end = float(start_t), float(start_t) + float(duration)
        for h in self._holds:
            if start < h.end and h.start < end:
                raise ValueError(f"A {gesture} hold at {start:.3f}..{end:.3f} s overlaps the "
                                 f"{h.gesture} hold at {h.start:.3f}..{h.end:.3f} s.")
        rng = np.random.default_rng(self._hold_seq.spawn(1)[0])
        hold = self._make_hold(gesture, start, end, rng)
        k = bisect.bisect(self._starts, start)
        self._holds.insert(k, hold)
        self._starts.insert(k, start)
        self._n_shown += 1
        return hold

    def clear(self) -> None:
        """Forget every scheduled hold."""
        self._holds.clear()
        self._starts.clear()

    def set_end(self, hold: Hold, end: float) -> Hold:
        """Make a scheduled ``hold`` end at ``end`` instead (a live teacher who keeps holding,
        or lets go): same place and pose, only the end moves. Returns the new hold.

        Raises
        ------
        ValueError
            When ``hold`` is not scheduled, ``end`` is not after its start, or the hold would
            then overlap the next one.
        """
        # identity, not ==: a hold's wobble holds arrays
        k = next((i for i in range(len(self._holds) - 1, -1, -1) if self._holds[i] is hold), None)
        if k is None:
            raise ValueError(f"set_end: the {hold.gesture} hold at {hold.start:.3f} s is not "
                             "scheduled on this stream.")
        end = float(end)
        if not end > hold.start:
            raise ValueError(f"set_end: the end ({end:.3f} s) must be after the hold's start "
                             f"({hold.start:.3f} s).")
        if k + 1 < len(self._holds) and end > self._holds[k + 1].start:
            nxt = self._holds[k + 1]
            raise ValueError(f"set_end: ending at {end:.3f} s would overlap the {nxt.gesture} "
                             f"hold at {nxt.start:.3f} s.")
        new = dataclasses.replace(hold, end=end)
        self._holds[k] = new
        return new

    def _make_hold(self, gesture, start, end, rng) -> Hold:
        w, h = self.size
        views = VIEWS[gesture]
        target = KEY_AXES[gesture][2] + rng.normal(0, 12)
        # people hold their arm below or beside the hand, not hanging from above: take a
        # view whose forearm, once the gesture is turned the right way up, does not point up
        order = rng.permutation(len(views))
        view = views[order[0]]
        for i in order:
            key_angle, arm = self.sprites.geometry(gesture, views[i])
            th = np.radians(target - key_angle)
            up = -arm[0] * np.sin(th) + arm[1] * np.cos(th)
            if up >= -0.1 * float(np.hypot(*arm)) or np.hypot(*arm) < 40:
                view = views[i]
                break
        sprite = self.sprites.get(gesture, view)
        angle = target - sprite.key_angle
        reach = self._reach * rng.uniform(0.9, 1.1) * self.appearance.hand_scale
        scale = reach * h / _HAND_LENGTH / PX_PER_METRE
        drift_amp = rng.uniform(0.004, 0.02) * h
        wobble = (drift_amp, rng.uniform(0.15, 0.6, 2), rng.uniform(0, 2 * np.pi, 4),
                  rng.uniform(0.2, 0.9), rng.uniform(6.0, 10.0), rng.uniform(1.5, 4.0),
                  rng.uniform(0.2, 0.8), rng.uniform(0.005, 0.03))
        # shrink until the rotated hand fits with room to drift, then place it
        for _ in range(20):
            ext = self._hand_extent(sprite, angle, scale)
            span_x = ext[2] - ext[0] + 2 * drift_amp + 4
            span_y = ext[3] - ext[1] + 2 * drift_amp + 4
            if span_x < w and span_y < h:
                break
            scale *= 0.9
        lo_x, hi_x = -ext[0] + drift_amp + 2, w - ext[2] - drift_amp - 2
        lo_y, hi_y = -ext[1] + drift_amp + 2, h - ext[3] - drift_amp - 2
        pref = 0.5 + 0.5 * np.clip(self._side + rng.normal(0, 0.35), -1, 1)
        cx = lo_x + (hi_x - lo_x) * pref
        cy = lo_y + (hi_y - lo_y) * rng.uniform(0.1, 0.9)
        ca, sa = np.cos(np.radians(angle)), np.sin(np.radians(angle))
        ax, ay = sprite.arm_dir
        entry = (ax * ca + ay * sa, -ax * sa + ay * ca)  # the arm's direction after the warp
        # how far the hand must travel along its arm to be wholly out of the frame (plus the
        # drift, the 15 degree turn and the relaxed pose being a little larger)
        ext = self._hand_extent(sprite, angle, scale)
        slack = drift_amp + 0.15 * max(ext[2] - ext[0], ext[3] - ext[1]) + 4
        dists = []
        for c, lo, hi, dv, size in ((cx, ext[0], ext[2], entry[0], w), (cy, ext[1], ext[3],
                                                                      entry[1], h)):
            if dv > 1e-3:
                dists.append((size - (c + lo) + slack) / dv)
            elif dv < -1e-3:
                dists.append((c + hi + slack) / -dv)
        out = min(dists) if dists else float(w + h)
        return Hold(gesture, start, end, view, (float(cx), float(cy)), float(angle),
                    float(scale), wobble, entry, float(out))

    def _continue_arm(self, img, sprite: Sprite, m: np.ndarray, angle: float,
                      scale: float) -> None:
        """Draw the arm on from where it leaves the sprite: forearm to the elbow, then the
        upper arm down towards the body and out of the frame."""
        cv2 = _cv2()
        a, b, colours = sprite.exit
        ca, sa = np.cos(np.radians(angle)), np.sin(np.radians(angle))
        ax, ay = sprite.arm_dir
        d = np.array([ax * ca + ay * sa, -ax * sa + ay * ca])
        pa = m @ np.array([a[0], a[1], 1.0]) - 1.5 * d
        pb = m @ np.array([b[0], b[1], 1.0]) - 1.5 * d
        palm = m @ np.array([sprite.anchor[0], sprite.anchor[1], 1.0])
        # the elbow sits about 0.26 m up the forearm (the sprite's arm landmark is at 0.40 m)
        elbow = palm + 0.65 * sprite.arm_len * scale * d
        reach = max(float((elbow - 0.5 * (pa + pb)) @ d), 0.0)
        ea, eb = pa + reach * d, pb + reach * d
        _strips(img, pa, pb, d, reach + 1.0, colours)
        # the upper arm goes down and out to the shoulder on the hand's side of the body,
        # receding from the camera (so narrower than the forearm)
        side = 0.45 if palm[0] > self.size[0] / 2 else -0.45
        up = np.array([side, 1.0]) + 0.35 * d
        up /= np.hypot(*up)
        perp = np.array([-up[1], up[0]])
        if perp @ (eb - ea) < 0:
            perp = -perp
        c = 0.5 * (ea + eb)
        half = 0.42 * float(np.hypot(*(eb - ea)))
        if half < 0.5:
            return
        cv2.circle(img, tuple(int(v) for v in np.round(c * 16)), int(half * 16),
                   colours[len(colours) // 2].tolist(), -1, cv2.LINE_AA, shift=4)
        _strips(img, c - half * perp, c + half * perp, up, 2.0 * sum(self.size), colours)

    @staticmethod
    def _hand_extent(sprite: Sprite, angle: float, scale: float):
        """Box (x0, y0, x1, y1) of the warped hand mask relative to the warped anchor."""
        x0, y0, x1, y1 = sprite.hand_box
        pts = np.array([[x0, y0], [x1, y0], [x0, y1], [x1, y1]]) - np.array(sprite.anchor)
        ca, sa = np.cos(np.radians(angle)), np.sin(np.radians(angle))
        rot = np.array([[ca, sa], [-sa, ca]]) * scale
        q = pts @ rot.T
        return q[:, 0].min(), q[:, 1].min(), q[:, 0].max(), q[:, 1].max()

    # --- the hand's state at time t -------------------------------------------------------

    def gesture_at(self, t: float) -> str | None:
        """The gesture held at ``t`` (None outside every hold)."""
        k = bisect.bisect(self._starts, t) - 1
        if k >= 0 and t < self._holds[k].end:
            return self._holds[k].gesture
        return None

    def _held_pos(self, hold: Hold, t: float):
        amp, freqs, ph, trem_amp, trem_f, roll_amp, roll_f, breath = hold.wobble
        dx = amp * np.sin(2 * np.pi * freqs[0] * t + ph[0]) + trem_amp * np.sin(
            2 * np.pi * trem_f * t + ph[2])
        dy = amp * np.sin(2 * np.pi * freqs[1] * t + ph[1]) + trem_amp * np.sin(
            2 * np.pi * trem_f * 1.13 * t + ph[3])
        angle = hold.angle + roll_amp * np.sin(2 * np.pi * roll_f * t + ph[1])
        scale = hold.scale * (1 + breath * np.sin(2 * np.pi * 0.3 * t + ph[0]))
        return hold.centre[0] + dx, hold.centre[1] + dy, angle, scale

    def _state(self, t: float):
        """(pose, view, cx, cy, angle, scale) of the hand at t, or None when out of view."""
        k = bisect.bisect(self._starts, t) - 1
        holds = self._holds
        if k >= 0 and t < holds[k].end:
            h = holds[k]
            return (h.gesture, h.view, *self._held_pos(h, t))
        prev = holds[k] if k >= 0 else None
        nxt = holds[k + 1] if k + 1 < len(holds) else None
        if prev is not None and nxt is not None and nxt.start - prev.end <= self.max_gap:
            u = (t - prev.end) / (nxt.start - prev.end)
            a = self._held_pos(prev, prev.end)
            b = self._held_pos(nxt, nxt.start)
            s = _smooth(u)
            view = prev.view if u < 0.5 else nxt.view
            return (("via", prev.gesture, nxt.gesture), view, a[0] + (b[0] - a[0]) * s,
                    a[1] + (b[1] - a[1]) * s, _lerp_angle(a[2], b[2], s),
                    a[3] + (b[3] - a[3]) * s)
        if prev is not None and t - prev.end < self.approach:
            u = (t - prev.end) / self.approach          # leaving: 0 -> 1
            return self._travel(prev, prev.end, u, ("via", prev.gesture, "relaxed"))
        if nxt is not None and nxt.start - t <= self.approach:
            u = (nxt.start - t) / self.approach         # entering: 1 -> 0
            return self._travel(nxt, nxt.start, u, ("via", "relaxed", nxt.gesture))
        return None

    def _travel(self, hold: Hold, t_ref: float, u: float, near_pose):
        """The hand a fraction u of the way out of view along its arm, from hold's place."""
        x, y, angle, scale = self._held_pos(hold, t_ref)
        out = hold.out
        s = _smooth(u)
        pose = near_pose if u < 0.5 else "relaxed"
        return (pose, hold.view, x + hold.entry[0] * out * s, y + hold.entry[1] * out * s,
                angle + 15.0 * s, scale)

    # --- drawing ---------------------------------------------------------------------------

    def frame(self, t: float) -> np.ndarray:
        """The (H, W, 3) uint8 BGR frame at time ``t`` seconds."""
        return self.render(t).image

    def render(self, t: float, mask: bool = False) -> StreamFrame:
        """The frame at ``t`` with the hand's box, held gesture, drawn pose (and mask)."""
        w, h = self.size
        t = float(t)
        index = int(round(t * self.fps))
        img = self.scene.draw(t) if self.scene is not None else self._plain.copy()
        state = self._state(t)
        box, hand_mask, pose = None, None, None
        full_mask = np.zeros((h, w), np.uint8) if mask else None
        if state is not None:
            pose = state[0]
            before = self._state(t - 0.5 / self.fps)
            velocity = (0.0, 0.0) if before is None else (state[2] - before[2],
                                                          state[3] - before[3])
            box, hand_mask = self._composite(img, state, velocity, full_mask)
        img = self.camera.apply(img, t, index)
        gesture = self.gesture_at(t) if state is not None else None
        return StreamFrame(img, box, gesture, pose, full_mask)

    def _composite(self, img, state, velocity, full_mask):
        cv2 = _cv2()
        pose, view, cx, cy, angle, scale = state
        sprite = self.sprites.get(pose, view)
        h, w = img.shape[:2]
        sh, sw = sprite.hand.shape
        m = cv2.getRotationMatrix2D(sprite.anchor, angle, scale)
        m[0, 2] += cx - sprite.anchor[0]
        m[1, 2] += cy - sprite.anchor[1]
        corners = np.array([[x, y, 1.0] for x in (0.0, sw) for y in (0.0, sh)]) @ m.T
        if sprite.exit is not None:
            self._continue_arm(img, sprite, m, angle, scale)
        blur = float(np.hypot(*velocity))
        pad = int(blur) + 2
        x0 = int(max(np.floor(corners[:, 0].min()) - pad, 0))
        y0 = int(max(np.floor(corners[:, 1].min()) - pad, 0))
        x1 = int(min(np.ceil(corners[:, 0].max()) + pad, w))
        y1 = int(min(np.ceil(corners[:, 1].max()) + pad, h))
        if x1 <= x0 or y1 <= y0:
            return None, None
        m[0, 2] -= x0
        m[1, 2] -= y0
        size = (x1 - x0, y1 - y0)
        fg = cv2.warpAffine(sprite.bgra, m, size, flags=cv2.INTER_LINEAR,
                            borderMode=cv2.BORDER_CONSTANT, borderValue=0)
        hand = cv2.warpAffine(sprite.hand, m, size, flags=cv2.INTER_LINEAR,
                              borderMode=cv2.BORDER_CONSTANT, borderValue=0)
        if self.camera.enabled and self.camera.blur:
            # a soft lens: the room is drawn soft already (Scene), so only the hand needs it
            fg = cv2.GaussianBlur(fg, (3, 3), self.camera.blur)
        if blur > 1.5:  # motion blur over half the frame interval (a typical exposure)
            n = min(int(blur) | 1, 31)
            kernel = np.zeros((n, n), np.float32)
            c = n // 2
            dx, dy = velocity[0] / blur, velocity[1] / blur
            for i in range(n):
                s = i - c
                kernel[int(round(c + s * dy)), int(round(c + s * dx))] = 1.0
            kernel /= kernel.sum()
            fg = cv2.filter2D(fg, -1, kernel, borderType=cv2.BORDER_CONSTANT)
        roi = img[y0:y1, x0:x1]
        # "over" with premultiplied colour: roi * (1 - alpha) + colour, saturating uint8 ops
        inv = cv2.bitwise_not(fg[:, :, 3])
        kept = cv2.multiply(roi, cv2.merge([inv, inv, inv]), scale=1.0 / 255.0)
        roi[:] = cv2.add(kept, np.ascontiguousarray(fg[:, :, :3]))
        visible = (hand > 127).astype(np.uint8)
        if full_mask is not None:
            full_mask[y0:y1, x0:x1] = visible * 255
        if cv2.countNonZero(visible) < 4:
            return None, visible
        bx, by, bw, bh = cv2.boundingRect(visible)
        return (x0 + bx, y0 + by, bw, bh), visible
