"""``handcoach evaluate-gestures``: run the whole recogniser on clips and report its figures."""
from __future__ import annotations

import argparse
import math
from pathlib import Path

from handcoach.commands import BUILTIN_MODEL, model_arg

NAME = "evaluate-gestures"
HELP = "run a trained gesture recogniser on annotated clips: detection rate, false alarms, latency"
DESCRIPTION = """\
Run the whole pipeline (ROI, tracking, LBP, SVMs, hold decoder) on every clip of CLIPS (one or
more folders: several give one report over all their clips, e.g. held-out sets pooled) and
write DIR/events.csv (clip,frame,t,gesture,score: one row per hold start), DIR/misses.csv
(clip,start,end,gesture,kind,box_iou,at_annotated: every missed segment, the stage that lost it,
how well the boxes read overlapped the hand, and whether the classifier found it at the
annotated boxes), DIR/report.json,
DIR/report.md and DIR/confusion.png: mean and per-gesture detection rate (a segment's window
runs 0.2 s before to 0.3 s after it), false alarms per minute (clips without segments count)
and where they fall (while another gesture is held, early or late for their own, between
segments, on clips without gestures), where each missed gesture was lost (no ROI candidate
on the hand, no track on it, the box read moved off it, the classifier, the decoder; clips
with annotated boxes), latency median and p90, frame-level confusion,
ROI/tracking IoU, frames per second, and a breakdown over the clips' meta fields; and the
operating points (DIR/operating.png: the figures had the "none" threshold been another, the
hold decoder replayed on the run's track scores), at other hold lengths too (the decoder's k:
3, 4, 6, 8 frames). Prints the headline figures and the operating points.

--threshold runs the model at another "none" threshold (a real run, not a replay), --k at
another hold length (frames above the threshold before a hold starts; report.md's table of hold
lengths shows what each would trade), --release with another number of frames that end a hold,
--localiser-feedback (a model with a box localiser) with each moved box fused into its
track's Kalman filter, --dark-threshold with the motion threshold lowered where the room is
dark, --smooth with every track's scores smoothed over its frames (a hand read as its
gesture on most frames, not on k in a row, is held), and --other-track-k with one hand assumed
(while the track of the last event is tracked, other tracks hold only after K frames); --save-model then writes the model with them: a stricter model for a
study that cannot afford false alarms, chosen from figures you have seen (best on clips that
are not the ones you will report).

example:
  handcoach evaluate-gestures model test_clips --report report
  handcoach evaluate-gestures model test_clips --report report --by meta.subject
  handcoach evaluate-gestures model set1 set2 set3 --report pooled
  handcoach evaluate-gestures model test_clips --report r075 --threshold 0.75 --save-model model_075
  handcoach evaluate-gestures model val_clips --report rk6 --k 6 --release 6 --save-model model_k6
  handcoach evaluate-gestures model val_clips --report rs --smooth 0.8 --k 8 --threshold 4 --save-model model_s
"""


def retiming_lines(config, rates) -> list[str]:
    """What the recogniser changes for clips at other frame rates than the model's (`retimed`):
    one line per such rate."""
    from handcoach.gestures.decoder import HoldDecoder
    from handcoach.gestures.pipeline import retimed

    own = HoldDecoder(**config.decoder)
    lines = []
    for fps in sorted({round(float(r), 3) for r in rates}):
        c = retimed(config, fps)
        if c is config:
            continue
        held = HoldDecoder(**c.decoder)
        smooth = f", smoothing {c.smooth:.2f} ({config.smooth:g})" if config.smooth else ""
        floor = held.k != round(own.k * fps / config.fps)
        why = f" (a hold needs {held.k} frames at least)" if floor else ": the same durations"
        lines.append(f"clips at {fps:g} frames/s: the hold decoder runs with k = {held.k} (the model's {own.k} at "
                     f"{config.fps:g} frames/s), release {held.release} ({own.release}){smooth}{why}")
    return lines


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("model", type=model_arg, metavar="MODEL",
                        help=f"model file from train-gestures, or {BUILTIN_MODEL} (the CNN that comes "
                             "with handcoach)")
    parser.add_argument("clips", type=Path, nargs="+", metavar="CLIPS",
                        help="one or more folders of annotated clips (several: one pooled report)")
    parser.add_argument("--report", type=Path, required=True, metavar="DIR", help="report folder to write")
    parser.add_argument("--by", action="append", default=[], metavar="meta.FIELD",
                        help="break the figures down by this meta field, every value (e.g. "
                             "meta.subject; repeatable)")
    parser.add_argument("--threshold", type=float, metavar="T",
                        help="run at this 'none' threshold instead of the model's (the operating "
                             "points show what it would trade)")
    parser.add_argument("--k", type=int, metavar="K",
                        help="run with holds that start after K frames above the threshold instead "
                             "of the model's k (frames at the model's rate: a clip at another rate "
                             "holds after the same time)")
    parser.add_argument("--release", type=int, metavar="R",
                        help="run with holds that end after R frames without their gesture instead "
                             "of the model's release")
    parser.add_argument("--other-track-k", type=int, metavar="K",
                        help="run with one person's one hand: while the track of the last event is "
                             "still tracked, another track's hold starts only after K frames (>= the "
                             "hold's k; at the model's rate). On held-out renders K = 12 with the "
                             "built-in CNN's k = 8 cut false alarms from 1.35 to 0.90 per minute at "
                             "the same detection (docs/gestures.md)")
    parser.add_argument("--localiser-feedback", action="store_true",
                        help="a model with a box localiser: fuse each moved box into its track's "
                             "Kalman filter too (the track follows the hand the localiser finds)")
    parser.add_argument("--dark-threshold", type=float, metavar="T",
                        help="run with a motion threshold that falls to T grey levels where the room "
                             "is dark (a dark hand differs from a dark room by less; MotionROI's "
                             "dark_threshold)")
    parser.add_argument("--smooth", type=float, metavar="A",
                        help="run with every track's gesture scores smoothed over its frames before the "
                             "threshold and the hold (weight A of the last smoothed scores, 0 <= A < 1; "
                             "on held-out renders the 200-clip CNN at 0.8 with --k 8 --threshold 4 "
                             "detected 3-9 points more than with a plain hold of 10 frames, with as many "
                             "or more false alarms: docs/gestures.md)")
    parser.add_argument("--mirror-reads", action="store_true",
                        help="read every window as it is and mirrored left to right and average the two "
                             "scores (a second classification per window)")
    parser.add_argument("--save-model", type=Path, metavar="OUT",
                        help="with --threshold, --k, --release, --other-track-k, --localiser-feedback, "
                             "--dark-threshold, --smooth or --mirror-reads: write the "
                             "model with them to OUT (a new file; MODEL is left as it is)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args) -> int:
    from dataclasses import replace

    from handcoach.datasets import list_clips
    from handcoach.gestures import evaluate, load_model, save_model
    from handcoach.gestures.pipeline import with_hold
    from handcoach.gestures.roi import MotionROI

    decoder = {name: getattr(args, name) for name in ("k", "release") if getattr(args, name) is not None}
    for name, v in decoder.items():
        if v < 1:
            raise ValueError(f"--{name} must be a whole number of frames >= 1. Got {v} instead.")
    if args.save_model is not None:
        if args.threshold is None and not decoder and args.other_track_k is None and not args.localiser_feedback \
                and args.dark_threshold is None and args.smooth is None and not args.mirror_reads:
            raise ValueError("--save-model writes the model with the settings evaluated; give --threshold T, "
                             "--k K, --release R, --other-track-k K, --localiser-feedback, --dark-threshold T, "
                             "--smooth A or --mirror-reads.")
        if args.save_model.resolve() == args.model.resolve():
            raise ValueError(f"--save-model {args.save_model}: is MODEL itself; give a new file, MODEL is kept.")
        if args.save_model.is_dir():
            raise ValueError(f"--save-model {args.save_model}: is a folder; give the path of the model file to write.")
    if args.threshold is not None and not math.isfinite(args.threshold):
        raise ValueError(f"--threshold must be a finite number. Got {args.threshold} instead.")
    if args.smooth is not None and not 0 <= args.smooth < 1:  # NaN fails too
        raise ValueError(f"--smooth must be a number in [0, 1) (the weight of the last smoothed scores; "
                         f"0 = off). Got {args.smooth} instead.")
    folders = list(dict.fromkeys(args.clips))  # a folder given twice counts once
    model = load_model(args.model)
    if args.localiser_feedback:
        if getattr(model, "localiser", None) is None:
            raise ValueError(f"--localiser-feedback: {args.model} has no box localiser (train-gestures "
                             f"--localiser or --localiser-for adds one).")
        print("running with the localiser's boxes fused into the tracks' Kalman filters")
        model.localiser.feedback = True
    if args.threshold is not None:
        own = float(model.classifier.threshold)
        print(f"running at the 'none' threshold {args.threshold:g} (the model's: {own:g})")
        model.classifier.threshold = float(args.threshold)
        model.info = {**model.info, "threshold_set": {"threshold": float(args.threshold), "was": own,
                                                      "by": "evaluate-gestures --threshold",
                                                      "evaluated_on": [str(f) for f in folders]}}
    held = decoder.get("k", model.config.decoder.get("k", 3))
    if args.other_track_k is not None:
        if not model.config.per_track_holds:
            raise ValueError(f"--other-track-k: {args.model} decodes the best track only (a model written before "
                             f"one hold decoder per track); it has no other tracks to hold back.")
        if model.config.decoder.get("steady", False):
            raise ValueError(f"--other-track-k: {args.model} has a steady decoder (train-gestures --steady), "
                             f"which holds after its own k frames on every track.")
        if args.other_track_k < held:
            raise ValueError(f"--other-track-k must be a whole number of frames >= the hold's k ({held}). "
                             f"Got {args.other_track_k} instead.")
        print(f"running with other tracks' holds after {args.other_track_k} frames while the last event's track "
              f"is tracked (the model's: {model.config.other_track_k or 'k on every track'})")
    if decoder or args.other_track_k is not None:
        was = {name: model.config.decoder.get(name, 3) for name in decoder}
        if decoder:
            print("running with the hold decoder's " + ", ".join(f"{n} = {v} (the model's: {was[n]})"
                                                                  for n, v in decoder.items()))
        config = model.config if "k" not in decoder else with_hold(model.config, decoder["k"])
        if args.other_track_k is not None:
            was["other_track_k"] = model.config.other_track_k
            config = replace(config, other_track_k=int(args.other_track_k))
        elif config.other_track_k != model.config.other_track_k:
            print(f"other tracks' holds after {config.other_track_k} frames (the model's {model.config.other_track_k} "
                  f"scaled with k)")
        model.config = replace(config, decoder={**config.decoder, **decoder})
        model.info = {**model.info, "decoder_set": {
            **decoder, **({"other_track_k": config.other_track_k} if args.other_track_k is not None else {}),
            "was": was, "by": "evaluate-gestures", "evaluated_on": [str(f) for f in folders]}}
    if args.dark_threshold is not None:
        motion = {**model.config.motion, "dark_threshold": float(args.dark_threshold)}
        MotionROI(**motion)  # a bad value is named before any clip is read
        print(f"running with the motion threshold down to {args.dark_threshold:g} grey levels where the room is dark")
        model.config = replace(model.config, motion=motion)
    if args.smooth is not None:
        print(f"running with every track's scores smoothed over its frames (weight {args.smooth:g} of the "
              f"last; the model's: {model.config.smooth:g})")
        model.config = replace(model.config, smooth=float(args.smooth))
    if args.mirror_reads:
        if model.config.mirror_reads:
            print(f"{args.model} reads its windows mirrored too already")
        else:
            print("running with every window read as it is and mirrored, the two scores averaged")
        model.config = replace(model.config, mirror_reads=True)
    clips = [c for folder in folders for c in list_clips(folder)]
    for line in retiming_lines(model.config, [c.fps for c in clips]):
        print(line)
    evaluate(model, clips, args.report, progress=not args.quiet, by=args.by)
    print(f"wrote {args.report}/report.md")
    if args.save_model is not None:
        save_model(model, args.save_model)
        what = ([f"threshold {args.threshold:g}"] if args.threshold is not None else []) + \
            [f"{n} {v}" for n, v in decoder.items()] + \
            ([f"other tracks' holds after {args.other_track_k} frames"] if args.other_track_k is not None else []) + \
            (["the localiser's boxes fed back"] if args.localiser_feedback else []) + \
            ([f"dark threshold {args.dark_threshold:g}"] if args.dark_threshold is not None else []) + \
            ([f"scores smoothed by {args.smooth:g}"] if args.smooth is not None else []) + \
            (["mirrored reads"] if args.mirror_reads else [])
        print(f"wrote {args.save_model} (the model with {', '.join(what)})")
    return 0
