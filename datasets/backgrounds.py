"""Procedural cluttered scenes behind the hand: rooms, the person's own face, moving distractors.

A `Scene` is drawn once (the static room) and then per frame only its moving parts: the person
sitting in front of the camera sways, other things pass or swing. Everything comes from the
generator it is given, so the same seed draws the same room.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

__all__ = ["Scene", "random_colour", "SKIN_TONES"]

# Skin reflectance (sRGB, 0..1) from lightest to darkest, spanning the ten swatches of the
# Monk Skin Tone scale (Google, 2022) but as albedo under neutral light: the swatches are of
# lit, photographed skin and would render pale grey once MuJoCo shades them.
SKIN_TONES = np.array([
    (0.95, 0.79, 0.70), (0.92, 0.73, 0.61), (0.87, 0.66, 0.52), (0.80, 0.58, 0.44),
    (0.72, 0.50, 0.36), (0.62, 0.42, 0.29), (0.52, 0.34, 0.23), (0.42, 0.27, 0.18),
    (0.32, 0.20, 0.14), (0.24, 0.15, 0.11),
])


def _cv2():
    import cv2

    return cv2


_PHOTOS = ("coffee", "chelsea", "camera", "rocket", "coins", "brick", "grass", "gravel",
           "astronaut", "page", "text", "immunohistochemistry", "stereo_motorcycle")


@functools.lru_cache(maxsize=None)
def _photo(name: str) -> np.ndarray:
    """A photograph bundled with scikit-image, as BGR float32 (read-only data, loaded once)."""
    import skimage.data

    img = getattr(skimage.data, name)()
    if isinstance(img, tuple):  # stereo_motorcycle: (left, right, disparity)
        img = img[0]
    img = np.asarray(img)
    if img.ndim == 2:
        img = np.repeat(img[:, :, None], 3, axis=2)
    img = img[:, :, :3].astype(np.float32)
    if img.max() <= 1.0:
        img *= 255.0
    img = img[:, :, ::-1].copy()
    img.setflags(write=False)
    return img


def _photo_patch(rng, h, w) -> np.ndarray:
    """A random crop of a real photograph resized to (h, w), its colours jittered."""
    cv2 = _cv2()
    src = _photo(str(rng.choice(_PHOTOS)))
    sh, sw = src.shape[:2]
    frac = rng.uniform(0.3, 1.0)
    ch = max(int(sh * frac), 8)
    cw = max(min(int(ch * w / max(h, 1)), sw), 8)
    y0 = int(rng.integers(0, max(sh - ch, 0) + 1))
    x0 = int(rng.integers(0, max(sw - cw, 0) + 1))
    crop = src[y0:y0 + ch, x0:x0 + cw]
    if rng.uniform() < 0.5:
        crop = crop[:, ::-1]
    out = cv2.resize(np.ascontiguousarray(crop), (w, h), interpolation=cv2.INTER_AREA)
    gains = rng.uniform(0.75, 1.2, 3).astype(np.float32)
    return out * gains * rng.uniform(0.7, 1.1)


def random_colour(rng: np.random.Generator, sat=(0.0, 0.8), val=(0.15, 0.95)) -> np.ndarray:
    """A random BGR colour in 0..255 from hue/saturation/value ranges."""
    import colorsys

    h = rng.uniform()
    s = rng.uniform(*sat)
    v = rng.uniform(*val)
    r, g, b = colorsys.hsv_to_rgb(h, s, v)
    return np.array([b, g, r]) * 255.0


def _smooth_noise(rng, h, w, cells, channels=1):
    cv2 = _cv2()
    small = rng.standard_normal((max(cells[0], 2), max(cells[1], 2), channels)).astype(np.float32)
    big = cv2.resize(small, (w, h), interpolation=cv2.INTER_CUBIC)
    return big.reshape(h, w, channels)


def _texture(rng, h, w, base):
    """A textured patch: plain, noise, stripes, checks or wood grain around colour ``base``."""
    kind = rng.choice(["plain", "noise", "stripes", "checks", "wood", "gradient"])
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    if kind == "plain":
        pat = np.zeros((h, w, 1), np.float32)
    elif kind == "noise":
        pat = 0.35 * _smooth_noise(rng, h, w, (max(h // 6, 2), max(w // 6, 2)))
    elif kind == "stripes":
        ang = rng.uniform(0, np.pi)
        period = rng.uniform(4, 20)
        pat = np.sign(np.sin((xx * np.cos(ang) + yy * np.sin(ang)) * 2 * np.pi / period))
        pat = 0.4 * pat[..., None]
    elif kind == "checks":
        p = rng.uniform(4, 16)
        pat = 0.4 * (((xx // p + yy // p) % 2) * 2 - 1)[..., None]
    elif kind == "wood":
        warp = 6 * _smooth_noise(rng, h, w, (3, 3))[..., 0]
        pat = 0.25 * np.sin((yy + warp) * rng.uniform(0.3, 0.9))[..., None]
    else:
        ang = rng.uniform(0, 2 * np.pi)
        g = (xx * np.cos(ang) + yy * np.sin(ang)) / max(h, w)
        pat = 0.6 * (g - g.mean())[..., None]
    other = random_colour(rng)
    out = base[None, None, :] * (1 + pat) if kind in ("plain", "noise", "wood", "gradient") \
        else np.where(pat > 0, base[None, None, :], other[None, None, :])
    return np.clip(out, 0, 255)


@dataclass
class _Mover:
    kind: str            # "ball", "box", "blob", "pendulum"
    colour: np.ndarray
    size: float
    start: np.ndarray
    velocity: np.ndarray
    period: float
    phase: float


class Scene:
    """A room seen by a webcam: static clutter, the person, and moving distractors.

    Parameters
    ----------
    size : (width, height)
    rng : np.random.Generator
    skin_bgr : (3,) array in 0..255, optional
        The subject's skin, for their face and neck (the hand's owner sits in the picture).
    person : bool
        Draw the person (face, neck, shoulders) in the background.
    colour_gain : (3,) floats
        B, G, R gains on everything drawn (the camera's white balance).
    """

    def __init__(self, size: tuple[int, int], rng: np.random.Generator,
                 skin_bgr: np.ndarray | None = None, person: bool = True,
                 colour_gain=(1.0, 1.0, 1.0)):
        cv2 = _cv2()
        self.size = (int(size[0]), int(size[1]))
        w, h = self.size
        self.kind = str(rng.choice(["office", "living-room", "lab", "plain-wall", "outdoor",
                                    "photo", "photo"]))
        gain = np.asarray(colour_gain, np.float32)
        img = self._room(rng, w, h)
        # surfaces are never flat in a photo: fine grain and mid-scale mottling everywhere
        img *= 1 + 0.04 * _smooth_noise(rng, h, w, (h // 3, w // 3))
        img += rng.normal(0, 2.5, (h, w, 1))
        self.static = np.clip(img * gain, 0, 255).astype(np.uint8)
        # the camera focuses on the person and hand; the room behind is a little soft
        sigma = rng.uniform(0.5, 1.8)
        self.static = cv2.GaussianBlur(self.static, (0, 0), sigma)
        self.person = None
        if person:
            tone = skin_bgr if skin_bgr is not None else SKIN_TONES[rng.integers(10)][::-1] * 255
            self.person = self._person(rng, w, h, np.asarray(tone, float))
            self.person["rgb"] = np.clip(self.person["rgb"] * gain, 0, 255)
        self.movers = [self._mover(rng, w, h) for _ in range(rng.integers(1, 4))]
        for m in self.movers:
            m.colour = np.clip(m.colour * gain, 0, 255)
        self._cache: dict[tuple[int, int], np.ndarray] = {}

    # --- the static room -------------------------------------------------------------------

    def _room(self, rng, w, h):
        cv2 = _cv2()
        wall = random_colour(rng, sat=(0.0, 0.35), val=(0.25, 0.9))
        img = np.empty((h, w, 3), np.float32)
        img[:] = wall
        # light falls off across the wall, and a large-scale mottling
        yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
        ang = rng.uniform(0, 2 * np.pi)
        grad = ((xx - w / 2) * np.cos(ang) + (yy - h / 2) * np.sin(ang)) / max(w, h)
        img *= (1 + rng.uniform(0.2, 0.8) * grad)[..., None]
        img *= 1 + 0.08 * _smooth_noise(rng, h, w, (4, 5))
        if self.kind == "photo":  # a real photograph behind the person, out of focus
            img = cv2.GaussianBlur(_photo_patch(rng, h, w), (0, 0), rng.uniform(0.8, 2.5))
        if self.kind == "outdoor":
            sky = random_colour(rng, sat=(0.1, 0.5), val=(0.6, 1.0))
            horizon = int(h * rng.uniform(0.3, 0.6))
            img[:horizon] = sky * (1 - 0.3 * (yy[:horizon] / horizon))[..., None]
            for _ in range(rng.integers(3, 8)):  # trees, buildings
                x0 = rng.integers(0, w)
                bw = rng.integers(w // 12, w // 4)
                top = rng.integers(h // 10, horizon + 5)
                img[top:h, x0:x0 + bw] = _texture(rng, h - top, min(bw, w - x0),
                                                  random_colour(rng, val=(0.1, 0.6)))
        n_items = {"plain-wall": 2, "office": 9, "living-room": 8, "lab": 12, "outdoor": 4,
                   "photo": 2}[self.kind]
        for _ in range(rng.integers(n_items // 2 + 1, n_items + 2)):
            self._item(rng, img, w, h)
        if rng.uniform() < 0.8:  # a table or desk edge at the bottom
            top = int(h * rng.uniform(0.72, 0.92))
            desk = random_colour(rng, sat=(0.1, 0.6), val=(0.2, 0.8))
            img[top:] = _texture(rng, h - top, w, desk)
            cv2.line(img, (0, top), (w, top), (desk * 0.6).tolist(), 1)
        if rng.uniform() < 0.5:  # vignetting of a cheap lens
            r2 = ((xx - w / 2) ** 2 + (yy - h / 2) ** 2) / (0.25 * (w * w + h * h))
            img *= (1 - rng.uniform(0.1, 0.35) * r2)[..., None]
        return img

    def _item(self, rng, img, w, h):
        cv2 = _cv2()
        kind = rng.choice(["rect", "rect", "poster", "window", "circle", "shelf", "skin-thing",
                           "lines", "plant", "photo", "photo"])
        colour = random_colour(rng)
        x, y = int(rng.integers(-w // 8, w)), int(rng.integers(-h // 8, h))
        bw, bh = int(rng.integers(w // 12, w // 2)), int(rng.integers(h // 12, h // 2))
        x0, y0, x1, y1 = max(x, 0), max(y, 0), min(x + bw, w), min(y + bh, h)
        if kind == "photo" and x1 > x0 and y1 > y0:  # a picture, a screen, a book cover
            img[y0:y1, x0:x1] = _photo_patch(rng, y1 - y0, x1 - x0)
            cv2.rectangle(img, (x0, y0), (x1 - 1, y1 - 1), random_colour(rng).tolist(),
                          int(rng.integers(1, 4)))
        elif kind in ("rect", "poster", "shelf") and x1 > x0 and y1 > y0:
            img[y0:y1, x0:x1] = _texture(rng, y1 - y0, x1 - x0, colour)
            if kind == "poster":
                for _ in range(rng.integers(1, 5)):
                    cx, cy = rng.integers(x0, x1), rng.integers(y0, y1)
                    cv2.circle(img, (int(cx), int(cy)), int(rng.integers(2, 12)),
                               random_colour(rng).tolist(), -1, cv2.LINE_AA)
            if kind == "shelf":  # books: narrow vertical blocks
                bx = x0
                while bx < x1:
                    bwid = int(rng.integers(2, 8))
                    top = int(rng.integers(y0, max(y0 + 1, (y0 + y1) // 2)))
                    img[top:y1, bx:bx + bwid] = random_colour(rng, val=(0.15, 0.9))
                    bx += bwid + int(rng.integers(0, 2))
            cv2.rectangle(img, (x0, y0), (x1 - 1, y1 - 1), (colour * 0.5).tolist(), 1)
        elif kind == "window" and x1 > x0 and y1 > y0:
            bright = random_colour(rng, sat=(0.0, 0.3), val=(0.85, 1.0)) * 1.05
            img[y0:y1, x0:x1] = bright
            frame = (random_colour(rng, val=(0.2, 0.9))).tolist()
            cv2.rectangle(img, (x0, y0), (x1 - 1, y1 - 1), frame, 3)
            cv2.line(img, ((x0 + x1) // 2, y0), ((x0 + x1) // 2, y1), frame, 2)
        elif kind == "circle":
            cv2.circle(img, (x, y), int(rng.integers(4, h // 5)), colour.tolist(), -1,
                       cv2.LINE_AA)
        elif kind == "skin-thing":
            # things of skin colour a colour-based hand detector must not take for a hand:
            # cardboard, wood, a beige mug, a bare wall patch
            tone = SKIN_TONES[rng.integers(10)][::-1] * 255 * rng.uniform(0.8, 1.1)
            if rng.uniform() < 0.5:
                cv2.ellipse(img, (x, y), (max(bw // 3, 3), max(bh // 3, 3)),
                            float(rng.uniform(0, 180)), 0, 360, tone.tolist(), -1, cv2.LINE_AA)
            elif x1 > x0 and y1 > y0:
                img[y0:y1, x0:x1] = _texture(rng, y1 - y0, x1 - x0, tone)
        elif kind == "lines":
            for _ in range(rng.integers(1, 4)):
                p = (int(rng.integers(0, w)), int(rng.integers(0, h)))
                q = (int(rng.integers(0, w)), int(rng.integers(0, h)))
                cv2.line(img, p, q, random_colour(rng, val=(0.0, 0.5)).tolist(),
                         int(rng.integers(1, 3)), cv2.LINE_AA)
        elif kind == "plant":
            green = np.array([rng.uniform(20, 70), rng.uniform(90, 180), rng.uniform(20, 80)])
            for _ in range(rng.integers(5, 14)):
                cv2.ellipse(img, (int(x + rng.normal(0, 12)), int(y + rng.normal(0, 12))),
                            (int(rng.integers(3, 12)), int(rng.integers(2, 5))),
                            float(rng.uniform(0, 180)), 0, 360,
                            (green * rng.uniform(0.6, 1.2)).tolist(), -1, cv2.LINE_AA)

    # --- the person ------------------------------------------------------------------------

    def _person(self, rng, w, h, tone):
        """An RGBA sprite of head and shoulders with the subject's skin."""
        cv2 = _cv2()
        head_h = int(h * rng.uniform(0.2, 0.38))
        head_w = int(head_h * rng.uniform(0.68, 0.8))
        pw, ph = int(head_w * 3.2), int(head_h * 2.6)
        rgb = np.zeros((ph, pw, 3), np.float32)
        alpha = np.zeros((ph, pw), np.float32)
        cx, cy = pw // 2, int(head_h * 0.62)
        shirt = random_colour(rng, val=(0.1, 0.9))
        # shoulders and neck
        neck = (tone * 0.8).tolist()
        nw = int(head_w * 0.28)
        cv2.rectangle(rgb, (cx - nw, cy), (cx + nw, int(ph * 0.66)), neck, -1)
        cv2.rectangle(alpha, (cx - nw, cy), (cx + nw, int(ph * 0.66)), 1.0, -1)
        cv2.ellipse(rgb, (cx, ph), (int(pw * 0.48), int(ph * 0.5)), 0, 180, 360,
                    shirt.tolist(), -1, cv2.LINE_AA)
        cv2.ellipse(alpha, (cx, ph), (int(pw * 0.48), int(ph * 0.5)), 0, 180, 360, 1.0, -1,
                    cv2.LINE_AA)
        # face: shaded ellipse
        face = np.zeros((ph, pw), np.float32)
        cv2.ellipse(face, (cx, cy), (head_w // 2, head_h // 2), 0, 0, 360, 1.0, -1, cv2.LINE_AA)
        yy, xx = np.mgrid[0:ph, 0:pw].astype(np.float32)
        lx = rng.uniform(-0.6, 0.6)
        shade = 1.0 - 0.35 * np.clip(((xx - cx) / (head_w / 2)) * lx + (
            ((xx - cx) / (head_w / 2)) ** 2 + ((yy - cy) / (head_h / 2)) ** 2) * 0.3, 0, 1)
        rgb = rgb * (1 - face[..., None]) + (tone * shade[..., None]) * face[..., None]
        alpha = np.maximum(alpha, face)
        hair = random_colour(rng, sat=(0.1, 0.6), val=(0.03, 0.45)) if rng.uniform() < 0.85 \
            else None
        if hair is not None:
            cv2.ellipse(rgb, (cx, cy - head_h // 8), (head_w // 2 + 3, head_h // 2 - 2), 0, 180,
                        360, hair.tolist(), -1, cv2.LINE_AA)
            cv2.ellipse(alpha, (cx, cy - head_h // 8), (head_w // 2 + 3, head_h // 2 - 2), 0, 180,
                        360, 1.0, -1, cv2.LINE_AA)
        dark = (tone * 0.3).tolist()
        ey = cy - head_h // 12
        for sx in (-1, 1):
            ex = cx + sx * head_w // 5
            cv2.ellipse(rgb, (ex, ey), (max(head_w // 12, 2), max(head_h // 26, 1)), 0, 0, 360,
                        (30, 30, 30), -1, cv2.LINE_AA)
            cv2.line(rgb, (ex - head_w // 10, ey - head_h // 10), (ex + head_w // 10,
                     ey - head_h // 10), dark, max(1, head_h // 40), cv2.LINE_AA)
        cv2.line(rgb, (cx, ey + head_h // 20), (cx - head_w // 25, cy + head_h // 8), dark, 1,
                 cv2.LINE_AA)
        lips = (tone * np.array([0.55, 0.5, 0.85])).tolist()
        cv2.ellipse(rgb, (cx, cy + head_h // 4), (head_w // 7, max(head_h // 30, 1)), 0, 0, 360,
                    lips, -1, cv2.LINE_AA)
        if rng.uniform() < 0.25:  # glasses
            for sx in (-1, 1):
                cv2.circle(rgb, (cx + sx * head_w // 5, ey), head_w // 8, (20, 20, 20), 1,
                           cv2.LINE_AA)
        if hair is not None and rng.uniform() < 0.4:  # longer hair down the sides
            for sx in (-1, 1):
                cv2.ellipse(rgb, (cx + sx * head_w // 2, cy + head_h // 4), (head_w // 6,
                            int(head_h * 0.6)), 0, 0, 360, hair.tolist(), -1, cv2.LINE_AA)
                cv2.ellipse(alpha, (cx + sx * head_w // 2, cy + head_h // 4), (head_w // 6,
                            int(head_h * 0.6)), 0, 0, 360, 1.0, -1, cv2.LINE_AA)
        rgb = cv2.GaussianBlur(rgb.astype(np.float32), (0, 0), 0.8)
        rgb *= 1 + 0.05 * _smooth_noise(rng, ph, pw, (max(ph // 8, 2), max(pw // 8, 2)))
        alpha = cv2.GaussianBlur(alpha, (0, 0), 0.8)
        x = int(rng.uniform(0.05, 0.95) * w - pw / 2)
        y = int(h - ph + rng.uniform(0.0, 0.25) * ph)
        sway = rng.uniform(1.0, 6.0)
        return {"rgb": np.clip(rgb, 0, 255), "alpha": alpha[..., None], "x": x, "y": y,
                "sway": sway, "freq": rng.uniform(0.1, 0.4), "phase": rng.uniform(0, 6.3)}

    def _mover(self, rng, w, h):
        kind = str(rng.choice(["ball", "box", "blob", "pendulum"]))
        colour = random_colour(rng)
        if kind == "blob" and rng.uniform() < 0.6:
            colour = SKIN_TONES[rng.integers(10)][::-1] * 255
        size = rng.uniform(0.04, 0.14) * h
        start = np.array([rng.uniform(0, w), rng.uniform(0, h)])
        speed = rng.uniform(10, 90)
        ang = rng.uniform(0, 2 * np.pi)
        return _Mover(kind, colour, size, start, speed * np.array([np.cos(ang), np.sin(ang)]),
                      rng.uniform(1.5, 6.0), rng.uniform(0, 2 * np.pi))

    # --- per frame -------------------------------------------------------------------------

    def draw(self, t: float, out: np.ndarray | None = None) -> np.ndarray:
        """The scene at time ``t`` seconds, as an (H, W, 3) uint8 BGR image."""
        cv2 = _cv2()
        w, h = self.size
        base = self.static
        p = self.person
        if p is not None:
            dx = int(round(p["sway"] * np.sin(2 * np.pi * p["freq"] * t + p["phase"])))
            dy = int(round(0.3 * p["sway"] * np.sin(2 * np.pi * 1.7 * p["freq"] * t)))
            # the person only ever sits at a few integer offsets: composite each once
            base = self._cache.get((dx, dy))
            if base is None:
                base = self.static.copy()
                _paste(base, p["rgb"], p["alpha"], p["x"] + dx, p["y"] + dy)
                self._cache[(dx, dy)] = base
        if out is None:
            out = base.copy()
        else:
            out[:] = base
        for m in self.movers:
            if m.kind == "pendulum":
                c = m.start + m.size * 2 * np.array([np.sin(2 * np.pi * t / m.period + m.phase),
                                                     0.3 * np.cos(4 * np.pi * t / m.period)])
            else:  # wrap around the frame, like things passing by
                span = np.array([w + 4 * m.size, h + 4 * m.size])
                c = (m.start + m.velocity * t + 2 * m.size) % span - 2 * m.size
            ci = (int(c[0]), int(c[1]))
            r = int(m.size)
            if m.kind == "box":
                cv2.rectangle(out, (ci[0] - r, ci[1] - r), (ci[0] + r, ci[1] + r),
                              m.colour.tolist(), -1)
            elif m.kind == "blob":
                cv2.ellipse(out, ci, (r, int(r * 0.7)), float(30 * np.sin(t + m.phase)), 0, 360,
                            m.colour.tolist(), -1, cv2.LINE_AA)
            else:
                cv2.circle(out, ci, r, m.colour.tolist(), -1, cv2.LINE_AA)
        return out


def _paste(out, rgb, alpha, x, y):
    """Alpha-blend an RGBA sprite into ``out`` with its top-left corner at integer (x, y)."""
    h, w = out.shape[:2]
    sh, sw = rgb.shape[:2]
    x0, y0, x1, y1 = max(x, 0), max(y, 0), min(x + sw, w), min(y + sh, h)
    if x1 <= x0 or y1 <= y0:
        return
    a = alpha[y0 - y:y1 - y, x0 - x:x1 - x]
    roi = out[y0:y1, x0:x1]
    roi[:] = (roi * (1 - a) + rgb[y0 - y:y1 - y, x0 - x:x1 - x] * a).astype(np.uint8)
