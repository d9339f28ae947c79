"""``handcoach train-gestures``: train the gesture recogniser's SVMs from annotated clips."""
from __future__ import annotations

import argparse
import math
import shutil
from pathlib import Path

from handcoach.commands import BUILTIN_MODEL, model_arg

FINE_TUNE_EPOCHS = 3
FINE_TUNE_LEARNING_RATE = 1e-3
"""--init-from's defaults: a fine-tuning's passes over the windows and peak learning rate (from
builtin:cnn200 on 400 clips: 88.6 % / 1.35 on the five held-out sets; docs/gestures.md)."""

NAME = "train-gestures"
HELP = "train the gesture recogniser (LBP histograms + five SVMs, or a CNN) from annotated clip folders"
DESCRIPTION = """\
Run the recogniser's ROI and tracking over every clip of CLIPS, cut hand windows at the
annotated boxes (or the tracked ROI where a clip has no boxes) and "none" windows outside the
segments and on clips without gestures, compute LBP histograms, and choose the SVMs' C and the
"none" threshold by cross-validation grouped by clip (printed; --threshold skips it: one fit).
Writes one .npz model file at
exactly the path given (arrays + a JSON header; no pickle). Work that outlives a stopped run (each
clip's cut windows; a CNN's checkpoint after every epoch) is kept in MODEL.work until the model is
written, so the same command started again goes on where it stopped; --work DIR keeps the windows
for later runs too.

example:
  handcoach render-clips train --clips 40 --seed 11 --no-hand 4
  handcoach train-gestures train -o model
  handcoach train-gestures train -o model_cnn --classifier cnn  # a CNN over the pixels (PyTorch to train)
  handcoach train-gestures train -o model_hog --hog-cell 8   # LBP + HOG
  handcoach train-gestures train -o model_ltp --ternary 3    # local ternary patterns: less noise-bound
  handcoach train-gestures train -o model_fast --jitter 0    # no jittered windows: less training time
  handcoach train-gestures train -o model_fixed --no-light-gain  # the background not scaled to the room's light
  handcoach train-gestures train -o model_steady --steady   # fewer false alarms, slower teaching by camera
  handcoach train-gestures train -o model_box --box-choice  # each track read at the box most like a hand's
  handcoach train-gestures train -o model_mr --mirror-reads  # each window read mirrored too: fewer false alarms at strict thresholds
  handcoach train-gestures train -o model_loc --localiser  # a CNN moves each track's box onto the hand (PyTorch to train)
  handcoach train-gestures train big -o model_cnn_loc --localiser-for model_cnn  # only a localiser, added to a model
  handcoach train-gestures my_clips train -o model      # recorded and synthetic together
  handcoach train-gestures big train -o model_cnn --classifier cnn --threshold 6  # one fit, no CV
  handcoach train-gestures big train -o model_cnn --classifier cnn --threshold 6 --work w --workers 2
      # cut on two cores; stopped, the same command goes on from the last epoch; w/windows kept
  handcoach train-gestures my_clips -o model_mine --init-from builtin:cnn800l
      # the built-in CNN fine-tuned on clips of your own (3 epochs; PyTorch to train)
  handcoach evaluate-gestures model other_clips --report report
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("clips", type=Path, nargs="+", metavar="CLIPS",
                        help="one or more folders of annotated clips (recorded and synthetic "
                             "together); prints how many windows each contributed")
    parser.add_argument("-o", "--output", type=Path, required=True, metavar="MODEL",
                        help="model file to write (exactly this path)")
    parser.add_argument("--folds", type=int, default=None, metavar="N",
                        help="cross-validation folds, grouped by clip (default 4)")
    parser.add_argument("--threshold", type=float, default=None, metavar="T",
                        help="no cross-validation: one fit at this 'none' threshold (with the SVMs, "
                             "at --C); for a CNN on many clips, where each fold costs a whole fit. "
                             "evaluate-gestures then prints the other thresholds' figures")
    parser.add_argument("--C", type=float, default=None, metavar="C",
                        help="with --threshold: the SVMs' regularisation (cross-validation picks "
                             "it otherwise)")
    parser.add_argument("--frame-step", type=int, default=2, metavar="N",
                        help="use every N-th frame (default 2)")
    parser.add_argument("--k", type=int, default=None, metavar="N",
                        help="frames a gesture must be seen in a row (on one track) to start a hold "
                             "(default 4, each above the 'none' threshold; with --steady 6, their mean)")
    parser.add_argument("--steady", action="store_true",
                        help="a hold starts when a track's last k frames all name one gesture with a mean "
                             "score at the 'none' threshold (k = 6): fewer false alarms on held-out renders "
                             "at the same detection rate, slower teaching through the camera channel")
    parser.add_argument("--select", choices=("events", "frames"), default="events",
                        help="what cross-validation maximises: 'events' (F1 of the decoder's events "
                             "replayed on held-out clips; default) or 'frames' (balanced frame accuracy: "
                             "more detections, many more false alarms)")
    parser.add_argument("--hog-cell", type=int, default=0, metavar="PX",
                        help="append HOG of PX-pixel cells to the LBP histograms (8: fewer false "
                             "alarms on held-out renders; default 0, LBP only)")
    parser.add_argument("--ternary", type=float, default=0.0, metavar="T",
                        help="local ternary patterns instead of LBP: a neighbour counts as brighter "
                             "(darker) only when it is at least T grey levels above (below) the centre "
                             "(3: as LBP at the threshold cross-validation picks, more detections at "
                             "a stricter one, see evaluate-gestures --threshold; default 0, the paper's LBP)")
    parser.add_argument("--no-light-gain", action="store_true",
                        help="the motion branch differences against its background as it is, without "
                             "first scaling it by the room's light level (the default scales it: a lamp, "
                             "a cloud or a webcam's exposure does not mark the room as moving)")
    parser.add_argument("--dark-threshold", type=float, default=None, metavar="T",
                        help="the motion threshold falls from its 22 grey levels to T where the room is "
                             "dark (background below 64: a dark hand differs from a dark room by less); "
                             "default: 22 everywhere")
    parser.add_argument("--jitter", type=int, default=2, metavar="N",
                        help="extra hand windows per annotated frame at the box shifted and scaled a "
                             "little, as a tracker's box is (default 2; 0: the annotated box only)")
    parser.add_argument("--box-choice", action="store_true",
                        help="also learn which of 7 boxes about a track's box is most like the hand's, and "
                             "read each track there (SVMs only; a second pass over the clips, a slower "
                             "pipeline; on held-out renders fewer false alarms for about as many detections "
                             "at strict thresholds, no gain at the default one; see evaluate-gestures "
                             "--threshold)")
    parser.add_argument("--localiser", action="store_true",
                        help="first train a small CNN that moves each tracked box onto the hand (from the "
                             "annotated boxes), then cut and read every track's window at the box it gives "
                             "(either classifier; needs PyTorch to train, not to run; a second pass over "
                             "the clips and a slower pipeline)")
    parser.add_argument("--localiser-for", type=model_arg, default=None, metavar="MODEL",
                        help="train only a localiser (on CLIPS, with MODEL's recogniser settings) and write "
                             "MODEL with it to -o; MODEL's classifier is kept as it is, reading every track "
                             "at the box the localiser gives (--frame-step, --seed, --localiser-epochs and "
                             "--localiser-steps apply)")
    parser.add_argument("--localiser-from", type=model_arg, default=None, metavar="MODEL",
                        help="cut and read every track's window through the localiser of MODEL (one "
                             "fitted by --localiser or --localiser-for, with the same recogniser settings "
                             "as this training's) and keep it in the model: no new fit")
    parser.add_argument("--localiser-steps", type=int, default=None, metavar="N",
                        help="times the localiser moves a box, each time looking about the box it gave "
                             "(default 2: on held-out renders 3 points more than 1 with the 200-clip CNN)")
    parser.add_argument("--localiser-view", choices=("masked", "grey"), default=None,
                        help="what the localiser sees of the square about a track: its moving pixels "
                             "(masked, the default) or all its grey levels beside the moving mask (grey)")
    parser.add_argument("--localiser-channels", type=_channels, default=None, metavar="C1,C2,C3",
                        help="filters of the new localiser's three convolutions (default 8,16,32: it "
                             "detected as 16,32,64 did, its forward pass in half the time)")
    parser.add_argument("--localiser-epochs", type=int, default=None, metavar="N",
                        help="passes over the localiser's training windows (default 8)")
    parser.add_argument("--classifier", choices=("svm", "cnn"), default="svm",
                        help="'svm': LBP histograms and five linear SVMs (the paper's; default); 'cnn': a "
                             "small convolutional network over the windows' pixels (on held-out renders "
                             "4-6 points more detections at equal false alarms, a slower pipeline; needs "
                             "PyTorch to train, not to run; 17 min for 40 clips with --folds 2)")
    parser.add_argument("--channels", type=_channels, default=None, metavar="C1,C2,C3",
                        help="--classifier cnn: filters of the network's three convolutions (default 16,32,64; "
                             "on held-out renders 8,16,32 detected 3-5 points less, for 5 %% more speed)")
    parser.add_argument("--epochs", type=int, default=None, metavar="N",
                        help=f"passes over the training windows of --classifier cnn (default 12; with --init-from "
                             f"{FINE_TUNE_EPOCHS})")
    parser.add_argument("--learning-rate", type=float, default=None, metavar="LR",
                        help="--classifier cnn: the peak learning rate of the one-cycle schedule (default "
                             f"3e-3; with --init-from {FINE_TUNE_LEARNING_RATE:g})")
    parser.add_argument("--init-from", type=model_arg, default=None, metavar="MODEL",
                        help="fine-tune: start the CNN from MODEL's trained network (a CNN model, e.g. "
                             f"{BUILTIN_MODEL}) and train it on CLIPS; the recogniser's settings, the "
                             "network's size, the localiser, the 'none' threshold and the hold decoder are "
                             f"MODEL's unless given (--k, --threshold, --localiser-from); --epochs default "
                             f"{FINE_TUNE_EPOCHS}")
    parser.add_argument("--no-mirror", action="store_true",
                        help="--classifier cnn: do not mirror training windows left to right (the default "
                             "mirrors half of them, right for gestures that point up or down like the "
                             "paper's; give this for gestures that point sideways)")
    parser.add_argument("--mirror-reads", action="store_true",
                        help="the recogniser reads every window as it is and mirrored, and averages the two "
                             "scores (a second classification per window); cross-validation reads so too")
    parser.add_argument("--work", type=Path, default=None, metavar="DIR",
                        help="keep each clip's cut windows (and a localiser's context windows) here (a "
                             "later run on the same clips and settings does not cut them again) and, for a "
                             "CNN, a checkpoint after every epoch (the same command goes on from a stopped "
                             "run's last epoch). Default: MODEL.work beside the model, removed once the "
                             "model is written (--localiser-for: none)")
    parser.add_argument("--workers", type=int, default=1, metavar="N",
                        help="clips cut at once, in N processes (the same windows as one, a "
                             "localiser's too; default 1)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random 'none' and jittered windows and solvers")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")


def run(args) -> int:
    from dataclasses import replace

    from handcoach.datasets import list_clips
    from handcoach.gestures import RecognizerConfig, TrainConfig, save_model, train_model
    from handcoach.gestures.model_io import model_name
    from handcoach.gestures.pipeline import STEADY_DECODER, with_hold

    if args.output.is_dir():
        raise ValueError(f"{args.output}: is a folder; -o takes the path of the model file to write.")
    folders = list(dict.fromkeys(Path(f) for f in args.clips))  # a folder given twice counts once
    per_folder = [(folder, list_clips(folder)) for folder in folders]
    clips = [c for _, cs in per_folder for c in cs]
    recognizer = RecognizerConfig()
    threshold_grid = TrainConfig.threshold_grid
    source = None  # --init-from: the model whose network the training starts from
    if args.init_from is not None:
        source = _fine_tuned(args)
        recognizer = source.config
    if args.steady:
        recognizer = replace(recognizer, decoder=dict(STEADY_DECODER))
        threshold_grid = threshold_grid + (0.625, 0.75)  # a run's mean scores above its least frame
    if args.k is not None:
        if args.k < 1:
            raise ValueError(f"--k must be >= 1. Got {args.k} instead.")
        recognizer = with_hold(recognizer, args.k)
    if args.hog_cell < 0:
        raise ValueError(f"--hog-cell must be >= 0 (0: LBP only). Got {args.hog_cell} instead.")
    if not 0 <= args.ternary < 256:
        raise ValueError(f"--ternary must be in [0, 256) grey levels (0: LBP). Got {args.ternary} instead.")
    if args.jitter < 0:
        raise ValueError(f"--jitter must be >= 0 (0: the annotated box only). Got {args.jitter} instead.")
    lbp = {}  # the descriptor's defaults unless asked: the paper's LBP
    if args.hog_cell:
        lbp["hog_cell"] = args.hog_cell
    if args.ternary:
        lbp["ternary"] = args.ternary
    if args.no_light_gain:
        recognizer = replace(recognizer, motion={**recognizer.motion, "gain": False})
    if args.dark_threshold is not None:
        from handcoach.gestures.roi import MotionROI

        recognizer = replace(recognizer, motion={**recognizer.motion, "dark_threshold": float(args.dark_threshold)})
        MotionROI(**recognizer.motion)  # a bad value is named before any clip is read
    cnn = {}
    if source is not None:
        start = source.classifier
        cnn = {"channels": tuple(int(c) for c in start.channels), "hidden": int(start.hidden),
               "epochs": FINE_TUNE_EPOCHS, "learning_rate": FINE_TUNE_LEARNING_RATE, "mirror": bool(start.mirror)}
    if args.learning_rate is not None:
        if args.classifier != "cnn":
            raise ValueError("--learning-rate is a setting of --classifier cnn.")
        if not (math.isfinite(args.learning_rate) and args.learning_rate > 0):
            raise ValueError(f"--learning-rate must be a number > 0. Got {args.learning_rate} instead.")
        cnn["learning_rate"] = args.learning_rate
    if args.epochs is not None:
        if args.classifier != "cnn":
            raise ValueError("--epochs is a setting of --classifier cnn.")
        if args.epochs < 1:
            raise ValueError(f"--epochs must be >= 1. Got {args.epochs} instead.")
        cnn["epochs"] = args.epochs
    if args.channels is not None:
        if args.classifier != "cnn":
            raise ValueError("--channels is a setting of --classifier cnn.")
        if source is not None:
            raise ValueError(f"--channels: --init-from {args.init_from}'s network has {cnn['channels']}; a "
                             "fine-tuning keeps its size.")
        cnn["channels"] = args.channels
    if args.no_mirror:
        if args.classifier != "cnn":
            raise ValueError("--no-mirror is a setting of --classifier cnn.")
        cnn["mirror"] = False
    if args.mirror_reads:
        recognizer = replace(recognizer, mirror_reads=True)
    localiser = {}
    if args.localiser_for is not None:
        return _localiser_for(args, clips)
    reuse = None
    if args.localiser_from is not None:
        if args.localiser:
            raise ValueError("--localiser fits a new localiser and --localiser-from reuses one: give one of them.")
        if any(getattr(args, f"localiser_{s}") is not None for s in ("view", "epochs", "steps", "channels")):
            raise ValueError("--localiser-view, --localiser-epochs, --localiser-steps and --localiser-channels are "
                             "settings of a new fit; --localiser-from reuses a fitted localiser as it is.")
        reuse = _reused_localiser(args.localiser_from, recognizer)
    elif source is not None and not args.localiser:
        reuse = source.localiser  # its network read windows cut through this one (None: none)
    if args.localiser_view is not None:
        if not args.localiser:
            raise ValueError("--localiser-view is a setting of --localiser.")
        localiser["localiser_view"] = args.localiser_view
    if args.localiser_channels is not None:
        if not args.localiser:
            raise ValueError("--localiser-channels is a setting of --localiser.")
        localiser["localiser_channels"] = args.localiser_channels
    for setting in ("epochs", "steps"):
        v = getattr(args, f"localiser_{setting}")
        if v is not None:
            if not args.localiser:
                raise ValueError(f"--localiser-{setting} is a setting of --localiser.")
            if v < 1:
                raise ValueError(f"--localiser-{setting} must be >= 1. Got {v} instead.")
            localiser[f"localiser_{setting}"] = v
    if args.classifier == "cnn":
        if lbp:
            raise ValueError("--hog-cell and --ternary are LBP settings; --classifier cnn reads the pixels.")
        if args.box_choice:
            raise ValueError("--box-choice rates the LBP histograms of the SVMs; --classifier cnn has none.")
    if args.classifier == "cnn" or args.localiser:
        from handcoach.gestures.cnn import TORCH_MISSING

        try:
            import torch  # noqa: F401  (fail before the windows are cut, not after)
        except ImportError:
            what = "--classifier cnn" if args.classifier == "cnn" else "--localiser"
            raise ValueError(TORCH_MISSING.replace("--classifier cnn", what)) from None
    fixed = {}
    if args.threshold is not None:
        if not math.isfinite(args.threshold):
            raise ValueError(f"--threshold must be a finite number. Got {args.threshold} instead.")
        fixed = {"n_splits": 0, "threshold_grid": (args.threshold,), "cnn_threshold_grid": (args.threshold,)}
        if args.classifier == "svm":
            if args.C is None:
                raise ValueError("--threshold skips cross-validation, which picks the SVMs' C: give --C too "
                                 "(e.g. --C 0.03).")
            if not (math.isfinite(args.C) and args.C > 0):
                raise ValueError(f"--C must be a number > 0. Got {args.C} instead.")
            fixed["C_grid"] = (args.C,)
        elif args.C is not None:
            raise ValueError("--C is a setting of the SVMs; --classifier cnn has none.")
    elif args.C is not None:
        raise ValueError("--C is used with --threshold only (cross-validation picks C otherwise).")
    elif source is not None and args.folds is None:  # MODEL's threshold, one fit
        fixed = {"n_splits": 0, "cnn_threshold_grid": (float(source.classifier.threshold),)}
    if args.folds is not None and args.threshold is not None:
        raise ValueError("--folds sets the cross-validation that --threshold skips: give one of them.")
    if args.folds is not None and args.folds < 2:
        raise ValueError(f"--folds must be >= 2 (or --threshold T: no cross-validation). Got {args.folds} instead.")
    folds = 4 if args.folds is None else args.folds
    config = TrainConfig(recognizer=recognizer, n_splits=folds, frame_step=args.frame_step,
                         threshold_grid=threshold_grid,
                         seed=args.seed, select=args.select, jitter=args.jitter, lbp=lbp,
                         classifier=args.classifier, cnn=cnn, box_choice=args.box_choice,
                         localiser=args.localiser, **localiser)
    config = replace(config, **fixed)
    if args.workers < 1:
        raise ValueError(f"--workers must be >= 1. Got {args.workers} instead.")
    work = args.work if args.work is not None else args.output.with_name(args.output.name + ".work")
    if work.exists() and not work.is_dir():
        raise ValueError(f"{work}: is a file; --work takes a folder (of cut windows and checkpoints).")
    if work.is_dir() and any(work.iterdir()):
        print(f"{work}: reusing the windows and checkpoints of an earlier run")
    model = train_model(clips, config, progress=not args.quiet, work=work, workers=args.workers, localiser=reuse,
                        init=source.classifier if source is not None else None)
    if source is not None:
        model = replace(model, info={**model.info, "fine_tuned_from": {
            "model": model_name(args.init_from), "clips": source.info.get("clips", []),
            "made_by": source.info.get("made_by", [])}})
    counts = model.info.get("clip_windows", [])
    k = 0
    for folder, cs in per_folder:
        n = sum(counts[k:k + len(cs)])
        print(f"{folder}: {len(cs)} clips, {n} training windows")
        k += len(cs)
    save_model(model, args.output)
    print(f"wrote {args.output}")
    for checkpoint in work.glob("cnn-*.npz"):  # the model holds the finished training
        checkpoint.unlink()
    if args.work is None:
        shutil.rmtree(work, ignore_errors=True)
    else:
        print(f"kept the cut windows in {work / 'windows'} (for the next train-gestures --work {work})")
    return 0


def _channels(text: str) -> tuple:
    """``--channels``, ``--localiser-channels``: three positive ints separated by commas."""
    try:
        ch = tuple(int(v) for v in text.split(","))
    except ValueError:
        ch = ()
    if len(ch) != 3 or min(ch) < 1:
        raise argparse.ArgumentTypeError(f"expected three ints >= 1 separated by commas (e.g. 8,16,32), got {text!r}")
    return ch


def _fine_tuned(args):
    """``--init-from MODEL``: the CNN model a fine-tuning starts from, the options checked against
    it (and ``args.classifier`` set to "cnn")."""
    from handcoach.gestures import load_model
    from handcoach.gestures.cnn import WindowCNN

    source = load_model(args.init_from)
    if not isinstance(source.classifier, WindowCNN):
        raise ValueError(f"--init-from: {args.init_from} is a {type(source.classifier).__name__} model; a "
                         f"fine-tuning starts from a CNN model (trained with --classifier cnn, or {BUILTIN_MODEL}).")
    stages = {"--steady": args.steady, "--no-light-gain": args.no_light_gain,
              "--dark-threshold": args.dark_threshold is not None, "--mirror-reads": args.mirror_reads,
              "--hog-cell": bool(args.hog_cell), "--ternary": bool(args.ternary), "--box-choice": args.box_choice,
              "--localiser-for": args.localiser_for is not None}
    given = [flag for flag, on in stages.items() if on]
    if given:
        raise ValueError(f"--init-from takes the recogniser's settings from {args.init_from} (its network was "
                         f"trained on windows cut so); {', '.join(given)} would cut or read them otherwise.")
    args.classifier = "cnn"
    return source


def _reused_localiser(path, recognizer):
    """The localiser of the model at ``path`` for a training with ``recognizer``'s settings."""
    from handcoach.gestures import load_model

    source = load_model(path)
    if source.localiser is None:
        raise ValueError(f"--localiser-from: {path} has no box localiser (train one with --localiser or --localiser-for).")
    ours, theirs = recognizer.to_dict(), source.config.to_dict()
    # the stages that find and cut the hand (the decoder's settings and its rate do not change a window)
    decoding = {"decoder", "per_track_holds", "mirror_reads", "smooth", "fps"}
    differ = sorted(k for k in (set(ours) | set(theirs)) - decoding if ours.get(k) != theirs.get(k))
    if differ:
        raise ValueError(f"--localiser-from: {path}'s localiser was fitted with other recogniser settings "
                         f"({', '.join(differ)}: {', '.join(f'{theirs.get(k)!r}' for k in differ)} there, "
                         f"{', '.join(f'{ours.get(k)!r}' for k in differ)} here); train with the same "
                         "options as that model (e.g. --dark-threshold).")
    return source.localiser


def _localiser_for(args, clips) -> int:
    """``--localiser-for MODEL``: fit a localiser on ``clips`` and write MODEL with it to -o."""
    from dataclasses import replace

    from handcoach.gestures import TrainConfig, load_model, save_model
    from handcoach.gestures.cnn import TORCH_MISSING
    from handcoach.gestures.localiser import CHANNELS as LOCALISER_CHANNELS, fit_localiser
    from handcoach.gestures.model_io import model_name

    if args.localiser or args.box_choice or args.classifier != "svm" or args.threshold is not None:
        raise ValueError("--localiser-for trains a localiser only; --localiser, --box-choice, --classifier "
                         "and --threshold are settings of a whole training.")
    epochs = 8 if args.localiser_epochs is None else args.localiser_epochs
    steps = 2 if args.localiser_steps is None else args.localiser_steps
    if epochs < 1 or steps < 1:
        raise ValueError(f"--localiser-epochs and --localiser-steps must be >= 1. Got {epochs} and {steps}.")
    if args.workers < 1:
        raise ValueError(f"--workers must be >= 1. Got {args.workers} instead.")
    if args.work is not None and args.work.exists() and not args.work.is_dir():
        raise ValueError(f"{args.work}: is a file; --work takes a folder (of cut windows and checkpoints).")
    model = load_model(args.localiser_for)
    try:
        import torch  # noqa: F401  (fail before the windows are cut, not after)
    except ImportError:
        raise ValueError(TORCH_MISSING.replace("--classifier cnn", "--localiser-for")) from None
    config = TrainConfig(recognizer=model.config, frame_step=args.frame_step, seed=args.seed)
    view = "masked" if args.localiser_view is None else args.localiser_view
    channels = LOCALISER_CHANNELS if args.localiser_channels is None else args.localiser_channels
    model = replace(model, localiser=fit_localiser(clips, config, progress=not args.quiet, epochs=epochs, steps=steps,
                                                   view=view, channels=channels, workers=args.workers,
                                                   work=args.work),
                    info={**model.info, "localiser_clips": [str(c.path) for c in clips]})
    save_model(model, args.output)
    print(f"wrote {args.output} ({model_name(args.localiser_for)} with a localiser)")
    return 0
