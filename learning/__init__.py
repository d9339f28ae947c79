"""handcoach.learning: feedback bus, features, COACH and baselines, simulated teachers, sessions."""

__all__: list[str] = []
