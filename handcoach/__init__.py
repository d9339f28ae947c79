"""handcoach: teach an agent a continuous action from binary corrective advice.

The parts import under this namespace: ``handcoach.gestures``, ``handcoach.datasets``,
``handcoach.learning`` and ``handcoach.sims``. This package itself only holds the command
line and the version.
"""
from handcoach._version import __version__

__all__ = ["__version__"]
