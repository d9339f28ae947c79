"""handcoach.gestures: frames -> gesture events (ROI, Kalman tracking, LBP, SVMs, decoder)."""

__all__: list[str] = []
