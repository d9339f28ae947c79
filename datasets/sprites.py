"""A subject's look, and the cache of hand sprites rendered once per (pose, view).

MuJoCo's software rendering costs tens of milliseconds a frame here, so each (appearance,
pose, view) is rendered once into a `Sprite` (colour, alpha, hand mask, landmarks, cropped);
a frame then only warps, blends and shades sprites in 2D (`stream.py`). Out-of-plane rotations
come from the views; in-plane rotation, size and position from the 2D warp.
"""
from __future__ import annotations

import functools
import threading
import zlib
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np

from .backgrounds import SKIN_TONES
from .hand import KEY_AXES, POSES, HandModel, blend_poses

__all__ = ["Appearance", "Sprite", "SpriteBank", "VIEWS", "RENDER_SIZE"]

RENDER_SIZE = 256
_DISTANCE = 0.5
_FOVY = 32.0
PX_PER_METRE = RENDER_SIZE / (2 * _DISTANCE * np.tan(np.deg2rad(_FOVY / 2)))
"""Sprite pixels per metre at the palm (the render camera is fixed, so the same for all)."""

# (azimuth, elevation) in degrees: 90 looks at the palm, 270 at the back of the hand;
# negative elevations look down on the hand, as a webcam above a screen mostly does.
_FRONT = [(90 + a, e) for a in (-45, -22, 0, 22, 45) for e in (-32, -12, 10)]
_BACK = [(270 + a, e) for a in (-30, 0, 30) for e in (-25, 0)]
# pointing down: the wrist bends, the forearm runs across the picture, seen from either side
_DOWN = [(a, e) for a in (20, 40, 60, 120, 140, 160) for e in (-30, -10, 15)]
# thumb up or down: the fist seen from over the knuckles, the forearm going away to the body
_FIST = [(90 + a, e) for a in (-50, -25, 0, 25, 50) for e in (-65, -45, -25)] + [
    (90 + a, 10) for a in (-40, 0, 40)]
_OPEN = [(90 + a, e) for a in (-35, -15, 0, 15, 35) for e in (-25, -8, 12)]
VIEWS: dict[str, list[tuple[float, float]]] = {
    "positive": _FRONT + _BACK,
    "negative": _DOWN,
    "reward": _FIST,
    "punishment": _FIST,
    "neutral": _OPEN,
}
"""The out-of-plane views each gesture is shown from (a person turns the hand this much)."""


def _rgb_to_hsv_shift(rgb, dh, ds, dv):
    import colorsys

    h, s, v = colorsys.rgb_to_hsv(*np.clip(rgb, 0, 1))
    return np.array(colorsys.hsv_to_rgb((h + dh) % 1.0, np.clip(s * ds, 0, 1),
                                        np.clip(v * dv, 0, 1)))


@dataclass(frozen=True)
class Appearance:
    """How one subject looks: skin, hand size, handedness, sleeve and the room's light.

    Colours are RGB in 0..1. Draw one with `Appearance.sample(rng)`.
    """

    skin: tuple[float, float, float]
    palm: tuple[float, float, float]
    nail: tuple[float, float, float]
    sleeve: tuple[float, float, float] | None
    sleeve_start: float
    left: bool
    hand_scale: float
    key_light: tuple[float, float, float]
    key: float
    fill: float
    ambient: float
    tint: tuple[float, float, float]
    tone_index: float = 0.0
    style: int | None = None  # seeds this person's way of making each pose (`pose_joints`)
    thickness: float = 1.0    # fingers and palm: slender (0.88) .. stout (1.15)
    watch: tuple[float, float, float] | None = None  # a watch or bracelet on the wrist

    @classmethod
    def sample(cls, rng: np.random.Generator, tone: float | None = None) -> "Appearance":
        """A random subject: any skin tone of the Monk scale, any hand, any sleeve.

        ``tone`` fixes the skin tone (0 = lightest .. 9 = darkest of the Monk scale).
        """
        drawn = rng.uniform(0, len(SKIN_TONES) - 1)
        tone = drawn if tone is None else float(np.clip(tone, 0, len(SKIN_TONES) - 1))
        lo = int(np.floor(tone))
        hi = min(lo + 1, len(SKIN_TONES) - 1)
        skin = (1 - (tone - lo)) * SKIN_TONES[lo] + (tone - lo) * SKIN_TONES[hi]
        # jitter hue (olive .. rosy), saturation and lightness around the tone
        skin = _rgb_to_hsv_shift(skin, rng.uniform(-0.02, 0.02), rng.uniform(0.85, 1.2),
                                 rng.uniform(0.92, 1.05))
        # palms carry less melanin: lighter and pinker, most visibly on dark skin
        palm = skin + (np.array([0.93, 0.74, 0.66]) - skin) * rng.uniform(0.12, 0.35) * (
            0.5 + tone / 9)
        nail = skin + (np.array([0.95, 0.82, 0.80]) - skin) * rng.uniform(0.3, 0.55)
        sleeve = None
        if rng.uniform() < 0.6:
            import colorsys

            sleeve = np.array(colorsys.hsv_to_rgb(rng.uniform(), rng.uniform(0, 0.8),
                                                  rng.uniform(0.08, 0.9)))
        watch = None
        if rng.uniform() < 0.3:
            import colorsys

            watch = tuple(float(v) for v in colorsys.hsv_to_rgb(
                rng.uniform(), rng.uniform(0, 0.6), rng.uniform(0.05, 0.85)))
        az = np.deg2rad(rng.uniform(-70, 70))
        el = np.deg2rad(rng.uniform(-10, 60))
        key_dir = (np.sin(az) * np.cos(el), np.sin(el), np.cos(az) * np.cos(el))
        warm = rng.uniform(-1, 1)
        tint = (1 + 0.08 * warm, 1.0, 1 - 0.08 * warm)
        return cls(
            skin=tuple(float(v) for v in skin), palm=tuple(float(v) for v in np.clip(palm, 0, 1)),
            nail=tuple(float(v) for v in np.clip(nail, 0, 1)),
            sleeve=None if sleeve is None else tuple(float(v) for v in sleeve),
            sleeve_start=float(rng.uniform(0.05, 0.2)), left=bool(rng.uniform() < 0.3),
            hand_scale=float(rng.uniform(0.85, 1.15)),
            key_light=tuple(float(v) for v in key_dir), key=float(rng.uniform(0.55, 0.95)),
            fill=float(rng.uniform(0.1, 0.35)), ambient=float(rng.uniform(0.3, 0.5)),
            tint=tuple(float(v) for v in tint), tone_index=float(tone),
            style=int(rng.integers(1 << 31)), thickness=float(rng.uniform(0.88, 1.15)),
            watch=watch)

    def describe(self) -> dict:
        """JSON-friendly summary for clip metadata."""
        return {"skin_tone": round(self.tone_index, 2), "left_hand": self.left,
                "sleeve": self.sleeve is not None, "watch": self.watch is not None,
                "hand_scale": round(self.hand_scale, 3)}


@dataclass
class Sprite:
    """One pre-rendered hand: BGRA premultiplied, hand mask, landmarks (crop pixels).

    ``touches`` says which crop edges (left, top, right, bottom) the arm runs off; the warp
    extends the arm past them by replicating the edge.
    """

    bgra: np.ndarray          # (h, w, 4) uint8, colour premultiplied by alpha, alpha 0..255
    hand: np.ndarray          # (h, w) uint8 0..255
    anchor: tuple[float, float]
    key_angle: float          # direction of the pose's key axis, degrees CCW from +x
    hand_box: tuple[float, float, float, float]  # x0, y0, x1, y1 of the hand mask
    touches: tuple[bool, bool, bool, bool]
    arm_dir: tuple[float, float]  # unit vector from the palm towards the elbow (crop pixels)
    arm_len: float                # projected palm-to-arm-landmark distance (0.40 m), pixels
    # where the arm runs off the crop: two end points across it and colours sampled
    # between them (BGR, 0..255); the compositor continues the arm from there
    exit: tuple | None = None
    pose: str | tuple = field(default="")


@functools.lru_cache(maxsize=1)
def _shared_hand() -> tuple[HandModel, threading.Lock]:
    # One GL context per process: contexts are costly and EGL ones must not pile up.
    return HandModel(RENDER_SIZE, _DISTANCE, _FOVY), threading.Lock()


# How much one person's version of a pose differs from another's (degrees, one s.d.).
_STYLE_SD = {"mcp": 6.0, "pip": 7.0, "dip": 6.0, "abd": 3.0, "thumb": 7.0, "wrist": 9.0}


def pose_joints(pose, style: int | None = None) -> dict[str, float]:
    """Joint angles of a pose key: a name of POSES or ("via", a, b), halfway and relaxed.

    ``style`` seeds one person's way of making each pose (finger curl, spread, thumb and
    wrist vary a few degrees); None gives the canonical pose.

    ("via", a, a), between two holds of one gesture, is the relaxed hand: the person lets go
    and forms the gesture again. (Halfway between a and itself is a itself: the hand went on
    showing the gesture between the two holds, and a clip annotated two segments where its
    pixels showed one hold.)
    """
    if not isinstance(pose, str):
        _, a, b = pose
        if a == b:
            return pose_joints("relaxed", style)
        mid = blend_poses(pose_joints(a, style), pose_joints(b, style), 0.5)
        return blend_poses(mid, pose_joints("relaxed", style), 0.4)
    joints = dict(POSES[pose])
    if style is None:
        return joints
    rng = np.random.default_rng([int(style), zlib.crc32(pose.encode())])
    for name in sorted(joints):
        kind = ("thumb" if name.startswith("thumb") else "wrist" if name.startswith("wrist")
                else name.rsplit("_", 1)[1])
        joints[name] += rng.normal(0, _STYLE_SD[kind])
    return joints


def _key_name(pose) -> str:
    return pose if isinstance(pose, str) else "relaxed"


class SpriteBank:
    """Sprites of one appearance, rendered on first use and kept.

    Parameters
    ----------
    appearance : Appearance
    rng_seed : int
        Seeds the skin texture, so the same subject looks the same in every run.
    colour_gain : (3,) floats
        B, G, R gains applied to every sprite (the camera's white balance).
    max_sprites : int
        Sprites kept (least recently used dropped first, re-rendered identically when needed
        again), which bounds memory in long sessions.
    """

    def __init__(self, appearance: Appearance, rng_seed: int = 0, max_sprites: int = 400,
                 colour_gain=(1.0, 1.0, 1.0)):
        self.appearance = appearance
        self._seed = rng_seed
        self._cache: dict = {}
        self._sprites: OrderedDict = OrderedDict()
        self.max_sprites = max_sprites
        self.colour_gain = np.asarray(colour_gain, np.float32)

    def geometry(self, pose, view: tuple[float, float]) -> tuple[float, np.ndarray]:
        """(key-axis angle, palm-to-elbow vector) of a view in sprite pixels, without rendering."""
        key = ("geometry", pose, view)
        got = self._cache.get(key)
        if got is None:
            hand, lock = _shared_hand()
            with lock:
                lm = hand.landmarks(pose_joints(pose, self.appearance.style), view[0],
                                     view[1])
            if self.appearance.left:
                lm = {k: (-p[0], p[1]) for k, p in lm.items()}
            k0, k1, _ = KEY_AXES[_key_name(pose)]
            (ax, ay), (bx, by) = lm[k0], lm[k1]
            angle = float(np.degrees(np.arctan2(-(by - ay), bx - ax)))
            arm = np.subtract(lm["elbow"], lm["palm_centre"])
            got = (angle, arm)
            self._cache[key] = got
        return got

    def __len__(self) -> int:
        return len(self._sprites)

    def get(self, pose, view: tuple[float, float]) -> Sprite:
        key = (pose, view)
        sprite = self._sprites.get(key)
        if sprite is None:
            sprite = self._render(pose, view)
            self._sprites[key] = sprite
            while len(self._sprites) > self.max_sprites:
                self._sprites.popitem(last=False)
        else:
            self._sprites.move_to_end(key)
        return sprite

    def _render(self, pose, view) -> Sprite:
        import cv2

        a = self.appearance
        hand, lock = _shared_hand()
        with lock:
            hand.set_appearance(a.skin, a.palm, a.nail, a.sleeve, a.sleeve_start, a.thickness,
                                a.watch)
            hand.set_lights(np.array(a.key_light), a.key, a.fill, a.ambient, a.tint)
            v = hand.render(pose_joints(pose, a.style), view[0], view[1])
        full = (v.hand | v.arm).astype(np.uint8)
        ys, xs = np.nonzero(full)
        n = RENDER_SIZE
        x0, x1, y0, y1 = xs.min(), xs.max() + 1, ys.min(), ys.max() + 1
        touches = (x0 == 0, y0 == 0, x1 == n, y1 == n)
        pad = 2
        x0, y0 = max(x0 - pad, 0), max(y0 - pad, 0)
        x1, y1 = min(x1 + pad, n), min(y1 + pad, n)
        rgb = v.rgb[y0:y1, x0:x1].astype(np.float32)
        bgr = rgb[:, :, ::-1].copy()
        alpha = full[y0:y1, x0:x1].astype(np.float32)
        hmask = v.hand[y0:y1, x0:x1].astype(np.float32)
        # skin is never one flat colour: blotches, redder knuckles, a little sheen noise
        rng = np.random.default_rng([self._seed, zlib.crc32(str(pose).encode()),
                                     int(view[0]) & 0xFFF, int(view[1]) & 0xFFF])
        h, w = alpha.shape
        small = rng.standard_normal((max(h // 10, 2), max(w // 10, 2), 3)).astype(np.float32)
        blotch = cv2.resize(small, (w, h), interpolation=cv2.INTER_CUBIC)
        fine = rng.standard_normal((h, w, 1)).astype(np.float32)
        bgr *= 1 + 0.035 * blotch + 0.02 * fine
        bgr *= self.colour_gain
        bgr[..., 2] *= 1 + 0.03 * np.clip(blotch[..., 0], 0, None)
        np.clip(bgr, 0, 255, out=bgr)
        # soft edges: the binary segmentation would alias where the colour render does not
        alpha = cv2.GaussianBlur(alpha, (3, 3), 0.6)
        hmask = cv2.GaussianBlur(hmask, (3, 3), 0.6)
        # keep the arm running off the render edge opaque to the very edge
        for side, hit in zip(("l", "t", "r", "b"), touches):
            if hit:
                sl = {"l": (slice(None), slice(0, 2)), "r": (slice(None), slice(-2, None)),
                      "t": (slice(0, 2), slice(None)), "b": (slice(-2, None), slice(None))}[side]
                alpha[sl] = full[y0:y1, x0:x1][sl]
        lm = {k: (p[0] - x0, p[1] - y0) for k, p in v.landmarks.items()}
        if a.left:  # a left hand is the mirror image of a right one
            bgr, alpha, hmask = bgr[:, ::-1], alpha[:, ::-1], hmask[:, ::-1]
            lm = {k: (w - 1 - p[0], p[1]) for k, p in lm.items()}
            touches = (touches[2], touches[1], touches[0], touches[3])
        k0, k1, _ = KEY_AXES[_key_name(pose)]
        (ax, ay), (bx, by) = lm[k0], lm[k1]
        key_angle = float(np.degrees(np.arctan2(-(by - ay), bx - ax)))
        hy, hx = np.nonzero(hmask > 0.5)
        hand_box = (float(hx.min()), float(hy.min()), float(hx.max() + 1), float(hy.max() + 1))
        # uint8, colour premultiplied: a quarter of float32's memory, and faster to warp
        bgra = np.dstack([bgr * alpha[..., None], alpha * 255.0]).round().clip(0, 255).astype(
            np.uint8)
        hmask = (hmask * 255.0).round().astype(np.uint8)
        arm = np.subtract(lm["elbow"], lm["palm_centre"])
        arm_dir = tuple(float(c) for c in arm / max(np.hypot(*arm), 1e-6))
        exit_ = _arm_exit(bgr, alpha, touches, arm_dir)
        return Sprite(np.ascontiguousarray(bgra), np.ascontiguousarray(hmask),
                      lm["palm_centre"], key_angle, hand_box, touches, arm_dir,
                      float(np.hypot(*arm)), exit_, pose)


def _arm_exit(bgr, alpha, touches, arm_dir, k=4):
    """End points and colour profile of the arm where it leaves the crop, or None."""
    h, w = alpha.shape
    pts = []
    for hit, (xs, ys) in zip(touches, ((np.zeros(h, int), np.arange(h)),
                                        (np.arange(w), np.zeros(w, int)),
                                        (np.full(h, w - 1), np.arange(h)),
                                        (np.arange(w), np.full(w, h - 1)))):
        if hit:
            on = alpha[ys, xs] > 0.5
            pts.append(np.stack([xs[on], ys[on]], 1))
    if not pts:
        return None
    pts = np.concatenate(pts)
    if len(pts) < 2:
        return None
    perp = np.array([-arm_dir[1], arm_dir[0]])
    proj = pts @ perp
    a, b = pts[np.argmin(proj)].astype(float), pts[np.argmax(proj)].astype(float)
    colours = []
    for u in np.linspace(0, 1, k):
        q = a + (b - a) * u
        near = pts[np.argmin(((pts - q) ** 2).sum(1))]
        colours.append(bgr[near[1], near[0]].astype(float))
    return (tuple(a), tuple(b), np.array(colours))
