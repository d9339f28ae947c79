"""``handcoach evaluate-gestures``: run the whole recogniser on clips and report its figures."""
from __future__ import annotations

import argparse
import math
from pathlib import Path

NAME = "evaluate-gestures"
HELP = "run a trained gesture recogniser on annotated clips: detection rate, false alarms, latency"
DESCRIPTION = """\
Run the whole pipeline (ROI, tracking, LBP, SVMs, hold decoder) on every clip of CLIPS (one or
more folders: several give one report over all their clips, e.g. held-out sets pooled) and
write DIR/events.csv (clip,frame,t,gesture,score: one row per hold start), DIR/report.json,
DIR/report.md and DIR/confusion.png: mean and per-gesture detection rate (a segment's window
runs 0.2 s before to 0.3 s after it), false alarms per minute (clips without segments count),
latency median and p90, frame-level confusion, ROI/tracking IoU, frames per second, and a
breakdown over the clips' meta fields; and the operating points (DIR/operating.png: the
figures had the "none" threshold been another, the hold decoder replayed on the run's track
scores). Prints the headline figures and the operating points.

--threshold runs the model at another "none" threshold (a real run, not a replay), and
--save-model then writes the model with that threshold: a stricter model for a study that
cannot afford false alarms, chosen from figures you have seen.

example:
  handcoach evaluate-gestures model test_clips --report report
  handcoach evaluate-gestures model test_clips --report report --by meta.subject
  handcoach evaluate-gestures model set1 set2 set3 --report pooled
  handcoach evaluate-gestures model test_clips --report r075 --threshold 0.75 --save-model model_075
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("model", type=Path, metavar="MODEL", help="model file from train-gestures")
    parser.add_argument("clips", type=Path, nargs="+", metavar="CLIPS",
                        help="one or more folders of annotated clips (several: one pooled report)")
    parser.add_argument("--report", type=Path, required=True, metavar="DIR", help="report folder to write")
    parser.add_argument("--by", action="append", default=[], metavar="meta.FIELD",
                        help="break the figures down by this meta field, every value (e.g. "
                             "meta.subject; repeatable)")
    parser.add_argument("--threshold", type=float, metavar="T",
                        help="run at this 'none' threshold instead of the model's (the operating "
                             "points show what it would trade)")
    parser.add_argument("--save-model", type=Path, metavar="OUT",
                        help="with --threshold: write the model with that threshold to OUT (a new "
                             "file; MODEL is left as it is)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args) -> int:
    from handcoach.datasets import list_clips
    from handcoach.gestures import evaluate, load_model, save_model

    if args.save_model is not None:
        if args.threshold is None:
            raise ValueError("--save-model writes the model at the --threshold evaluated; give --threshold T.")
        if args.save_model.resolve() == args.model.resolve():
            raise ValueError(f"--save-model {args.save_model}: is MODEL itself; give a new file, MODEL is kept.")
        if args.save_model.is_dir():
            raise ValueError(f"--save-model {args.save_model}: is a folder; give the path of the model file to write.")
    if args.threshold is not None and not math.isfinite(args.threshold):
        raise ValueError(f"--threshold must be a finite number. Got {args.threshold} instead.")
    folders = list(dict.fromkeys(args.clips))  # a folder given twice counts once
    model = load_model(args.model)
    if args.threshold is not None:
        own = float(model.classifier.threshold)
        print(f"running at the 'none' threshold {args.threshold:g} (the model's: {own:g})")
        model.classifier.threshold = float(args.threshold)
        model.info = {**model.info, "threshold_set": {"threshold": float(args.threshold), "was": own,
                                                      "by": "evaluate-gestures --threshold",
                                                      "evaluated_on": [str(f) for f in folders]}}
    clips = [c for folder in folders for c in list_clips(folder)]
    evaluate(model, clips, args.report, progress=not args.quiet, by=args.by)
    print(f"wrote {args.report}/report.md")
    if args.save_model is not None:
        save_model(model, args.save_model)
        print(f"wrote {args.save_model} (the model at threshold {args.threshold:g})")
    return 0
