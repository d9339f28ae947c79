"""One module per ``handcoach`` subcommand.

Each module defines ``NAME`` (the subcommand), ``HELP`` (one line), ``add_arguments(parser)``
and ``run(args) -> int``. Commands wire the parts together and hold no learning or vision logic.
"""

import argparse
from pathlib import Path

BUILTIN_MODEL = "builtin:cnn800l"
"""The built-in gesture model the commands' help and messages name (`handcoach.gestures.builtin_models`;
the module docstrings' examples name it too, which tests/cli/test_cli.py checks)."""


def model_arg(text: str) -> Path:
    """The argparse type of a gesture model argument: a file path, or ``builtin:NAME`` for a model
    that comes with handcoach (`handcoach.gestures.builtin_models`)."""
    from handcoach.gestures.model_io import model_file

    try:
        return model_file(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
