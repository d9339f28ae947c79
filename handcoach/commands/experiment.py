"""``handcoach experiment table1``: the paper's Table 1 and Figs. 3-4 with simulated subjects."""
from __future__ import annotations

import argparse
import os
from pathlib import Path

NAME = "experiment"
HELP = "run the paper's Table 1 (and Figs. 3-4) with simulated subjects: resumable, parallel, or on Dask"
DESCRIPTION = """\
table1: the paper's design with simulated subjects. Dribbling: 10 subjects x 2 trials teach
COACH, TAMER and ACTAMER by keyboard, 50 SARSA runs. Cart-pole: 15 subjects x 2 trials by
keyboard, and again by hand gestures (the camera channel: the teacher's signal rendered as a
gesture and read back by the recogniser), interactive runs to episode 150; 50 SARSA runs to
episode 500. Writes DIR/table1.csv, DIR/table1.md (EC and AP as median [IQR] over sessions, the
paper's values beside), DIR/fig3.png, DIR/fig4.png and one session folder per session under
DIR/sessions/. Run it again on the same DIR to keep the finished sessions and run the rest
(a killed run loses only the episodes in flight). --quick: a few subjects, fewer episodes
(minutes). --scheduler sends the sessions to a Dask cluster whose workers see DIR.

example:
  handcoach experiment table1 --quick --out /tmp/t1q
  handcoach experiment table1 --out runs/table1 --columns dribble cartpole-keyboard
  handcoach experiment table1 --out runs/table1 --columns cartpole-camera --gestures model.npz
  handcoach experiment table1 --out /shared/table1 --scheduler tcp://10.0.0.5:8786
"""

_COLUMNS = ("dribble", "cartpole-keyboard", "cartpole-camera")
_CAMERA_FACTORY = "handcoach.gestures.camera_channel:channel_factory"
"""The camera channel of handcoach.gestures, as a dotted path so that Dask workers build it."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("name", choices=("table1",), help="the experiment (table1: the paper's Table 1)")
    parser.add_argument("--out", type=Path, required=True, metavar="DIR",
                        help="experiment folder (created; an existing one is resumed)")
    size = parser.add_mutually_exclusive_group()
    size.add_argument("--quick", action="store_true",
                      help="a small version: 3 subjects x 1 trial, fewer episodes (a few minutes)")
    size.add_argument("--design", choices=("paper", "quick", "tiny"), default=None,
                      help="the design by name (default paper; tiny: seconds, for CI)")
    parser.add_argument("--columns", nargs="+", choices=_COLUMNS, metavar="COLUMN",
                        help=f"columns to run now (default all: {' '.join(_COLUMNS)}); the table "
                             "shows every column whose sessions are in DIR")
    parser.add_argument("--workers", type=int, default=None, metavar="N",
                        help=f"worker processes on this machine (default {os.cpu_count() or 1}, the cores)")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="Dask distributed scheduler address (tcp://host:8786); its workers must "
                             "see DIR at the same path and have handcoach installed")
    parser.add_argument("--gestures", type=Path, metavar="MODEL",
                        help="gesture recogniser model for the camera column (default: the one "
                             "handcoach.gestures' camera channel uses by default)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def _camera_spec(args):
    """The ChannelSpec of the hand-gesture column (None when the gestures part cannot build it)."""
    import importlib

    from handcoach.learning.experiments import ChannelSpec

    module, _, attr = _CAMERA_FACTORY.partition(":")
    try:
        getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as exc:
        raise ValueError(
            f"The cart-pole camera column needs {_CAMERA_FACTORY} ({exc}); leave it out with "
            "--columns dribble cartpole-keyboard."
        ) from None
    kwargs = {}
    if args.gestures is not None:
        if not args.gestures.is_file():
            raise FileNotFoundError(f"--gestures {args.gestures}: no such model file.")
        kwargs["model"] = str(args.gestures.resolve())
    return ChannelSpec(_CAMERA_FACTORY, kwargs)


def run(args) -> int:
    from handcoach.learning.experiments import DESIGNS, ExperimentError
    from handcoach.learning.table1 import run_table1

    design = DESIGNS["quick" if args.quick else (args.design or "paper")]
    workers = args.workers if args.workers is not None else (os.cpu_count() or 1)
    if workers < 1:
        raise ValueError(f"--workers must be >= 1. Got {workers} instead.")
    columns = list(args.columns or _COLUMNS)
    channels = {}
    if "cartpole-camera" in columns:
        channels["camera"] = _camera_spec(args)
    try:
        result = run_table1(args.out, design, columns=columns, channels=channels, workers=workers,
                            scheduler=args.scheduler, progress=not args.quiet)
    except ExperimentError as exc:
        print(f"handcoach experiment: {exc}")
        print(f"the table of the finished sessions is in {args.out / 'table1.md'}; run again to retry.")
        return 1
    run_info = result["run"]
    print((args.out / "table1.md").read_text(encoding="utf-8"))
    print(f"ran {run_info['ran']} sessions, kept {run_info['kept']}, in {run_info['wall_s'] / 60:.1f} min")
    for name, path in result["paths"].items():
        print(f"wrote {path}")
    return 0
