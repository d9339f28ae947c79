"""The camera between the scene and the frame: its light response, colour, noise, compression.

`Webcam.apply` maps a composed frame to what a cheap webcam would deliver: one lookup table per
frame for exposure, white balance, gamma, contrast, mains flicker and the room's light being
switched (all functions of time, so frames stay random-access), then sensor noise from a small
pre-drawn bank, then JPEG compression for some cameras.
"""
from __future__ import annotations

import numpy as np

__all__ = ["Webcam"]


def _cv2():
    import cv2

    return cv2


def _smooth(u: float) -> float:
    u = min(max(u, 0.0), 1.0)
    return u * u * (3 - 2 * u)


class Webcam:
    """The webcam's look: exposure, white balance, gamma, flicker, light changes, noise.

    Parameters
    ----------
    rng : np.random.Generator
        Draws this camera's settings (a fifth of them low-light, 30 % JPEG-compressed, ...).
    size : (width, height)
    enabled : bool
        False: `apply` returns frames unchanged (a perfect camera).

    Attributes
    ----------
    wb : (3,) array
        White-balance gains (B, G, R), constant per camera: the caller multiplies what it
        draws by them once (`apply` does not), which keeps per-frame work to one table.
    """

    def __init__(self, rng: np.random.Generator, size: tuple[int, int], enabled: bool):
        self.enabled = enabled
        w, h = size
        warm = rng.uniform(-1, 1)
        self.wb = np.array([1 - 0.14 * warm, 1 + rng.uniform(-0.05, 0.05), 1 + 0.14 * warm])
        low_light = rng.uniform() < 0.2
        self.exposure = rng.uniform(0.4, 0.65) if low_light else rng.uniform(0.75, 1.25)
        self.gamma = rng.uniform(0.85, 1.2)
        self.contrast = rng.uniform(0.85, 1.15)
        self.flicker = (rng.uniform(0.01, 0.06), rng.uniform(2.0, 25.0)) \
            if rng.uniform() < 0.5 else (0.0, 1.0)
        # a lamp switched, a cloud, a door: the light level toggles now and then
        self.toggle = (rng.uniform(0.1, 0.3) * rng.choice([-1, 1]), rng.uniform(6, 20),
                       rng.uniform(0.3, 0.7), rng.uniform(0, 20)) if rng.uniform() < 0.6 \
            else (0.0, 10.0, 0.5, 0.0)
        sigma = rng.uniform(1.0, 4.5) * (1.8 if low_light else 1.0)
        self.blur = rng.uniform(0.4, 1.0) if rng.uniform() < 0.4 else 0.0
        self.jpeg = int(rng.uniform(55, 92)) if rng.uniform() < 0.3 else 0
        k = 6
        noise = rng.normal(0, sigma, (k, h, w, 3)) * np.array([1.2, 1.0, 1.1])
        # sensor noise is partly per channel, partly shared (luminance)
        noise += rng.normal(0, sigma * 0.5, (k, h, w, 1))
        noise = np.round(noise).clip(-127, 127)
        self.noise_pos = np.clip(noise, 0, None).astype(np.uint8)
        self.noise_neg = np.clip(-noise, 0, None).astype(np.uint8)
        self._curve = (np.arange(256, dtype=np.float64) / 255.0) ** self.gamma
        self.seed = int(rng.integers(1 << 16))

    def light(self, t: float) -> float:
        amp, freq = self.flicker
        step, period, duty, offset = self.toggle
        phase = ((t + offset) % period) / period
        ramp = 0.3 / period
        on = _smooth(phase / ramp) - _smooth((phase - duty) / ramp)
        return self.exposure * (1 + step * on) * (1 + amp * np.sin(2 * np.pi * freq * t))

    def describe(self) -> dict:
        return {"exposure": round(float(self.exposure), 3), "white_balance": [
            round(float(v), 3) for v in self.wb], "gamma": round(float(self.gamma), 3),
            "flicker": round(float(self.flicker[0]), 3), "jpeg_quality": self.jpeg,
            "noise_sigma": round(float(self.noise_pos.std() + self.noise_neg.std()), 2)}

    def apply(self, img: np.ndarray, t: float, index: int) -> np.ndarray:
        if not self.enabled:
            return img
        cv2 = _cv2()
        # white balance (`wb`) is baked into what is drawn (GestureStream); the tone curve of
        # exposure, light level, gamma and contrast is one table for all three channels
        lut = ((self._curve * self.light(t) - 0.5) * self.contrast + 0.5) * 255.0
        img = cv2.LUT(img, np.clip(lut, 0, 255).astype(np.uint8))
        k = (index * 5 + self.seed) % len(self.noise_pos)
        img = cv2.subtract(cv2.add(img, self.noise_pos[k]), self.noise_neg[k])
        if self.jpeg:
            ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, self.jpeg])
            img = cv2.imdecode(buf, cv2.IMREAD_COLOR)
        return img
