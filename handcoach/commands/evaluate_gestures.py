"""``handcoach evaluate-gestures``: run the whole recogniser on clips and report its figures."""
from __future__ import annotations

import argparse
from pathlib import Path

NAME = "evaluate-gestures"
HELP = "run a trained gesture recogniser on annotated clips: detection rate, false alarms, latency"
DESCRIPTION = """\
Run the whole pipeline (ROI, tracking, LBP, SVMs, hold decoder) on every clip of CLIPS and
write DIR/events.csv (clip,frame,t,gesture,score: one row per hold start), DIR/report.json,
DIR/report.md and DIR/confusion.png: mean and per-gesture detection rate (a segment's window
runs 0.2 s before to 0.3 s after it), false alarms per minute (clips without segments count),
latency median and p90, frame-level confusion, ROI/tracking IoU, frames per second, and a
breakdown over the clips' meta fields. Prints the headline figures.

example:
  handcoach evaluate-gestures model test_clips --report report
  handcoach evaluate-gestures model test_clips --report report --by meta.subject
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("model", type=Path, metavar="MODEL", help="model file from train-gestures")
    parser.add_argument("clips", type=Path, metavar="CLIPS", help="folder of annotated clips")
    parser.add_argument("--report", type=Path, required=True, metavar="DIR", help="report folder to write")
    parser.add_argument("--by", action="append", default=[], metavar="meta.FIELD",
                        help="break the figures down by this meta field, every value (e.g. "
                             "meta.subject; repeatable)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args) -> int:
    from handcoach.datasets import list_clips
    from handcoach.gestures import evaluate, load_model

    model = load_model(args.model)
    clips = list_clips(args.clips)
    evaluate(model, clips, args.report, progress=not args.quiet, by=args.by)
    print(f"wrote {args.report}/report.md")
    return 0
