"""``handcoach experiment table1``: the paper's Table 1 and Figs. 3-4 with simulated subjects."""
from __future__ import annotations

import argparse
import os
from pathlib import Path

from handcoach.commands import BUILTIN_MODEL, model_arg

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
(minutes). --scheduler sends the sessions to a Dask cluster whose workers see DIR. Each session
keeps the learner weights (checkpoints/ep-NNNN.npz + .json) of every 10th episode and of its
last, and every episode's small state file: a tenth of the learner files (they were 1.2 of the
paper-scale table's 1.3 GB; --quick: 39 -> 14 MB in all). --keep-checkpoints all keeps every
episode's, as `handcoach simulate` does; --keep-checkpoints N every Nth.

example:
  handcoach experiment table1 --quick --out /tmp/t1q
  handcoach experiment table1 --out runs/table1 --columns dribble cartpole-keyboard
  handcoach experiment table1 --out runs/table1 --columns cartpole-camera --gestures model.npz
  handcoach experiment table1 --out runs/gestures40 --design gestures40 --columns cartpole-camera \
      --learners coach tamer actamer --gestures model.npz
  handcoach experiment table1 --out /shared/table1 --scheduler tcp://scheduler-host:8786
  handcoach experiment table1 --quick --out /tmp/t1q-all --keep-checkpoints all
"""

_COLUMNS = ("dribble", "cartpole-keyboard", "cartpole-camera")
_CAMERA_FACTORY = "handcoach.commands.experiment:camera_channel_factory"
"""The camera column's channel, as a dotted path so that joblib and Dask workers build it."""


def camera_channel_factory(config, model: str, size=(320, 240), fps: float = 30.0):
    """The channel factory of one camera session: the subject's `CameraStudio`'s ``channel``.

    One studio per session (one person in one room, seeded by the session seed and the
    subject), as ``handcoach simulate --channel camera`` builds it.

    Parameters
    ----------
    config : SessionConfig
        The session (subject, seed, env).
    model : str
        Path of the gesture recogniser model (`handcoach train-gestures`).
    size, fps
        The simulated webcam.
    """
    from handcoach.commands._camera import camera_studio

    return camera_studio(config, model, size=tuple(size), fps=float(fps)).channel


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("name", choices=("table1",), help="the experiment (table1: the paper's Table 1)")
    parser.add_argument("--out", type=Path, required=True, metavar="DIR",
                        help="experiment folder (created; an existing one is resumed)")
    size = parser.add_mutually_exclusive_group()
    size.add_argument("--quick", action="store_true",
                      help="a small version: 2-4 subjects x 1 trial, fewer episodes (a few minutes)")
    size.add_argument("--design", choices=("paper", "quick", "gestures40", "tiny"), default=None,
                      help="the design by name (default paper; gestures40: the paper's subjects, one "
                           "trial, 40 episodes, for the hand-gesture column; tiny: seconds, for CI)")
    parser.add_argument("--columns", nargs="+", choices=_COLUMNS, metavar="COLUMN",
                        help=f"columns to run now (default all: {' '.join(_COLUMNS)}); the table "
                             "shows every column whose sessions are in DIR")
    parser.add_argument("--table-only", action="store_true",
                        help="run nothing: write the table and figures from the sessions finished "
                             "in DIR so far (say of a run that was stopped)")
    parser.add_argument("--learners", nargs="+", choices=("coach", "tamer", "actamer", "sarsa"),
                        metavar="LEARNER", help="learners to run now (default all four: coach tamer "
                                                "actamer sarsa); the table shows every session in DIR")
    parser.add_argument("--workers", type=int, default=None, metavar="N",
                        help=f"worker processes on this machine (default {os.cpu_count() or 1}, the cores)")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="Dask distributed scheduler address (tcp://host:8786); its workers must "
                             "see DIR at the same path and have handcoach installed")
    parser.add_argument("--gestures", type=model_arg, metavar="MODEL",
                        help=f"gesture recogniser model (from `handcoach train-gestures`, or {BUILTIN_MODEL}) for the "
                             "cartpole-camera column; without it that column is left out")
    parser.add_argument("--keep-checkpoints", default=None, metavar="all|N",
                        help="keep the learner weights of every Nth episode and the last of each "
                             "session (default 10); 'all' (or 0) keeps every episode's. On a rerun, "
                             "finished sessions stay as they are; resumed ones follow the new value")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def _camera_spec(model: Path, design):
    """The ChannelSpec of the hand-gesture column, the model checked here rather than on a worker."""
    from handcoach.gestures import load_model
    from handcoach.gestures.camera_channel import gesture_credit_window
    from handcoach.gestures.model_io import model_name
    from handcoach.learning.experiments import ChannelSpec

    if not model.is_file():
        raise FileNotFoundError(f"--gestures {model}: no such model file.")
    loaded = load_model(model)  # a clear error now (not a model, corrupt) instead of one per session
    window = gesture_credit_window(loaded, 30.0)
    if design.camera_credit_s is not None and tuple(design.camera_credit_s) != window:
        print(f"handcoach experiment: note: {model_name(model)}'s decoder puts the gesture channel's credit "
              f"window at {window[0]:.1f}-{window[1]:.1f} s; the design credits "
              f"{design.camera_credit_s[0]:.1f}-{design.camera_credit_s[1]:.1f} s.")
    return ChannelSpec(_CAMERA_FACTORY, {"model": str(model.resolve())})


def keep_checkpoints(value) -> int:
    """``--keep-checkpoints``: "all" -> 0 (keep every episode's), "N" -> N >= 0, None -> the default."""
    from handcoach.learning.experiments import KEEP_CHECKPOINTS

    if value is None:
        return KEEP_CHECKPOINTS
    text = str(value).strip().lower()
    if text == "all":
        return 0
    try:
        n = int(text)
    except ValueError:
        n = -1
    if n < 0:
        raise ValueError(f"--keep-checkpoints must be 'all' or an int >= 0 (keep every Nth episode's "
                         f"learner weights and the last's; 0: all). Got {value!r} instead.")
    return n


def _table_only(args, design) -> int:
    from handcoach.learning.experiments import design_file, plan_table1
    from handcoach.learning.table1 import NOTES, write_table1

    if not (args.out / "experiment.json").is_file():
        raise FileNotFoundError(f"{args.out}: no experiment here (no experiment.json).")
    design_file(args.out, design)  # the folder's design, or an error saying how it differs
    paths = write_table1(args.out, plan_table1(design), design=design, notes=NOTES)
    print((args.out / "table1.md").read_text(encoding="utf-8"))
    for name, path in paths.items():
        print(f"wrote {path}")
    return 0


def run(args) -> int:
    from handcoach.learning.experiments import DESIGNS, ExperimentError
    from handcoach.learning.table1 import run_table1

    design = DESIGNS["quick" if args.quick else (args.design or "paper")]
    keep = keep_checkpoints(args.keep_checkpoints)
    if args.table_only:
        return _table_only(args, design)
    workers = args.workers if args.workers is not None else (os.cpu_count() or 1)
    if workers < 1:
        raise ValueError(f"--workers must be >= 1. Got {workers} instead.")
    if args.columns:
        columns = list(dict.fromkeys(args.columns))
        if "cartpole-camera" in columns and args.gestures is None:
            raise ValueError(
                f"The cartpole-camera column needs --gestures MODEL ({BUILTIN_MODEL} comes with handcoach; "
                "or render clips with `handcoach render-clips`, train with `handcoach train-gestures`).")
    else:
        columns = list(_COLUMNS if args.gestures is not None else _COLUMNS[:2])
        if args.gestures is None:
            print("handcoach experiment: the cartpole-camera column needs --gestures MODEL (e.g. "
                  f"{BUILTIN_MODEL}); running dribble and cartpole-keyboard.")
    channels = {"camera": _camera_spec(args.gestures, design)} if "cartpole-camera" in columns else {}
    try:
        result = run_table1(args.out, design, columns=columns, learners=args.learners,
                            channels=channels, workers=workers,
                            scheduler=args.scheduler, progress=not args.quiet, keep_checkpoints=keep)
    except ExperimentError as exc:
        print(f"handcoach experiment: {exc}")
        print(f"the table of the finished sessions is in {args.out / 'table1.md'}; run again to retry.")
        return 1
    run_info = result["run"]
    print((args.out / "table1.md").read_text(encoding="utf-8"))
    steal = run_info.get("steal")
    print(f"ran {run_info['ran']} sessions, kept {run_info['kept']}, in {run_info['wall_s'] / 60:.1f} min"
          + (f" ({100 * steal:.1f} % of the machine's CPU time stolen by the hypervisor)" if steal else ""))
    for name, path in result["paths"].items():
        print(f"wrote {path}")
    return 0
