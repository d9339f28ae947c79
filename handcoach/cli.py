"""The ``handcoach`` command line: argparse subcommands, one module each in ``commands/``."""
from __future__ import annotations

import argparse
import importlib
import os
import sys

from handcoach._version import __version__

# Subcommand modules, in the order ``handcoach --help`` lists them.
COMMANDS: list[str] = [
    "demo",
    "rollout",
    "simulate",
    "train-gestures",
    "evaluate-gestures",
    "experiment",
    "teach",
    "replay",
    "render-clips",
    "check-clips",
    "record-clips",
    "annotate",
]


class UserError(Exception):
    """An error caused by the user's input; printed as one line, exit status 2."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="handcoach",
        description="Teach continuous actions from human corrective advice (COACH): "
        "hand gestures or keyboard, MuJoCo cart-pole and ball dribbling.",
    )
    parser.add_argument("--version", action="version", version=f"handcoach {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        module = importlib.import_module(f"handcoach.commands.{name.replace('-', '_')}")
        p = sub.add_parser(
            module.NAME,
            help=module.HELP,
            description=getattr(module, "DESCRIPTION", module.HELP),
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "_run", None) is None:
        parser.print_help()
        return 2
    try:
        return int(args._run(args) or 0)
    except (UserError, ValueError, FileNotFoundError, TypeError) as exc:
        # Errors raised at the door of our own parts name the file, field or value;
        # HANDCOACH_DEBUG=1 shows the traceback instead.
        if os.environ.get("HANDCOACH_DEBUG"):
            raise
        print(f"handcoach {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"handcoach {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
