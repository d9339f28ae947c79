"""One module per ``handcoach`` subcommand.

Each module defines ``NAME`` (the subcommand), ``HELP`` (one line), ``add_arguments(parser)``
and ``run(args) -> int``. Commands wire the parts together and hold no learning or vision logic.
"""
