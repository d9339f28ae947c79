"""Kalman tracking of the hand box (the paper's "Tracking" stage).

State ``x = [cx, cy, w, h, vcx, vcy, vw, vh]`` (box centre and size, and their velocities),
constant-velocity model; measurement ``z = [cx, cy, w, h]`` from the ROI. Each frame:
``predict`` with ``F(dt)``, then ``update`` with the ROI box when there is one. A track survives
``max_missed`` frames without a measurement (it coasts on the prediction, velocities damped) and
is then dropped. A measurement far from the track (IoU below ``gate``) is a new hand: the track
restarts on it.

filterpy 2.0 caveat (REFERENCES.md): measurements are passed as column vectors.
"""
from __future__ import annotations

import numpy as np
from filterpy.kalman import KalmanFilter

from handcoach.gestures.roi import _check_number, box_iou

__all__ = ["HandTracker"]

_DIAG4 = np.arange(4)
# kron(q (2x2), diag(d) (4x4)): q[a, b] * d[k] sits at (4a + k, 4b + k), in (a, b, k) order
_a, _b, _k = np.meshgrid(np.arange(2), np.arange(2), _DIAG4, indexing="ij")
_KRON_ROWS, _KRON_COLS = (4 * _a + _k).ravel(), (4 * _b + _k).ravel()
del _a, _b, _k


class HandTracker:
    """Kalman-filtered hand box.

    Parameters
    ----------
    max_missed : int, default=6
        Frames without an ROI box after which the track is dropped.
    min_hits : int, default=2
        Frames with a measurement before a new track is reported (confirms a candidate).
    gate : float, default=0.05
        A measurement with IoU below this against the predicted box restarts the track.
    position_noise, size_noise : float, default=100, 30
        Process noise of the velocities, in box sizes per second squared (scaled by the box).
    measurement_noise : float, default=0.05
        Standard deviation of the ROI box coordinates, as a fraction of the box size.

    Examples
    --------
    >>> tr = HandTracker()
    >>> for i in range(3):
    ...     box = tr.update((10 + i, 20, 30, 40), t=i / 30)
    >>> [round(v) for v in box]
    [12, 20, 30, 40]
    """

    def __init__(self, max_missed=6, min_hits=2, gate=0.05, position_noise=100.0,
                 size_noise=30.0, measurement_noise=0.05):
        _check_number(max_missed, "max_missed", "HandTracker", 0, integer=True)
        _check_number(min_hits, "min_hits", "HandTracker", 1, integer=True)
        _check_number(gate, "gate", "HandTracker", 0.0, 1.0)
        _check_number(position_noise, "position_noise", "HandTracker", 0.0)
        _check_number(size_noise, "size_noise", "HandTracker", 0.0)
        _check_number(measurement_noise, "measurement_noise", "HandTracker", 1e-6)
        self.max_missed = max_missed
        self.min_hits = min_hits
        self.gate = gate
        self.position_noise = position_noise
        self.size_noise = size_noise
        self.measurement_noise = measurement_noise
        self._noise_var = np.array([position_noise] * 2 + [size_noise] * 2, float) ** 2
        self.reset()

    def reset(self) -> None:
        """Drop the track."""
        self._kf = None
        self._t = None
        self.missed = 0
        self.hits = 0

    @property
    def active(self) -> bool:
        """True while a confirmed track exists."""
        return self._kf is not None and self.hits >= self.min_hits

    @property
    def box(self):
        """The filtered box ``(x, y, w, h)`` as floats, or None without a confirmed track."""
        if not self.active:
            return None
        return self._state_box()

    def _state_box(self):
        cx, cy, w, h = self._kf.x[:4, 0]
        w, h = max(w, 1.0), max(h, 1.0)
        return (cx - w / 2, cy - h / 2, w, h)

    def _start(self, box, t):
        x, y, w, h = box
        kf = KalmanFilter(dim_x=8, dim_z=4)
        kf.F = np.eye(8)
        kf.H = np.eye(4, 8)
        kf.x = np.array([[x + w / 2], [y + h / 2], [w], [h], [0.0], [0.0], [0.0], [0.0]])
        s = max(w, h)
        kf.P = np.diag([0.1 * s, 0.1 * s, 0.1 * s, 0.1 * s, 2 * s, 2 * s, s, s]) ** 2
        self._kf = kf
        self._t = t
        self.missed = 0
        self.hits = 1

    def _set_noise(self, dt):
        kf = self._kf
        s = max(float(kf.x[2, 0]), float(kf.x[3, 0]), 1.0)
        kf.F[_DIAG4, _DIAG4 + 4] = dt
        # Discrete white-noise acceleration per coordinate, [[dt^4/4, dt^3/2], [dt^3/2, dt^2]],
        # laid out over (positions, velocities) as the Kronecker product kron(q, diag(d)) —
        # written into Q's 16 non-zero entries directly (np.kron's own cost was most of the
        # tracker's per-frame time; the products are the same, bit for bit)
        q = np.array([[dt ** 4 / 4, dt ** 3 / 2], [dt ** 3 / 2, dt ** 2]])
        d = self._noise_var * s * s
        Q = np.zeros((8, 8))
        Q[_KRON_ROWS, _KRON_COLS] = (q[:, :, None] * d).ravel()
        kf.Q = Q
        R = np.zeros((4, 4))
        R[_DIAG4, _DIAG4] = (self.measurement_noise * s) ** 2
        kf.R = R

    def update(self, box, t: float):
        """Advance to time ``t`` and fuse the ROI ``box`` (or None when the ROI found nothing).

        Returns the filtered box ``(x, y, w, h)`` (floats) or None without a confirmed track.
        """
        if self._kf is None:
            if box is not None:
                self._start(box, t)
            return self.box
        dt = float(t - self._t)
        if not dt > 0:
            dt = 1e-3  # a repeated timestamp: keep the filter well defined
        self._t = t
        self._set_noise(dt)
        self._kf.predict()
        if box is None:
            self.missed += 1
            self._kf.x[4:] *= 0.5  # a coasting hand slows down rather than flying off
            if self.missed > self.max_missed:
                self.reset()
                return None
            return self.box
        if box_iou(self._state_box(), box) < self.gate:
            self._start(box, t)
            return self.box
        self.correct(box)
        self.missed = 0
        self.hits += 1
        return self.box

    def correct(self, box) -> None:
        """Fuse one more measurement ``box`` ``(x, y, w, h)`` of this frame (no time step): a
        box that is known to be better than the ROI's, such as the localiser's. Nothing
        without a track."""
        if self._kf is None:
            return
        x, y, w, h = (float(v) for v in box)
        self._kf.update(np.array([[x + w / 2], [y + h / 2], [w], [h]], dtype=float))
