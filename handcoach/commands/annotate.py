"""``handcoach annotate``: mark or correct the gesture segments and hand boxes of a clip."""
from __future__ import annotations

import argparse
from pathlib import Path

NAME = "annotate"
HELP = "mark or correct a clip's gesture segments and hand boxes by keys; saves the same-stem JSON"
DESCRIPTION = """\
Step and play through a video (any container OpenCV reads, or a frame folder), start a segment
with 1-5 (positive, negative, reward, punishment, neutral), end it with e, move its edges with
[ and ], delete with x, undo with u. Each closed segment gets the hand box the recogniser's
tracker proposes; nudge it with i/j/k/l and +/- (or drag a new one with the mouse in the
window). s saves CLIP's same-stem .json, validated first; the file as it was before is kept
as <stem>.json.bak. Edits never overlap (refused with a message). Unsaved edits left when the
window is closed or Ctrl-C is pressed go to <stem>.json.unsaved. A window opens when a display
exists; otherwise keys are read in the terminal; --keys scripts them (tests, batch fixes).

keys:
{keys}

example:
  handcoach annotate my_clips/alice-01.mkv
  handcoach annotate my_clips/alice-01.mkv --keys "right*30 1 right*40 e s q"
"""


def _description():
    from handcoach.gestures.annotate import KEY_HELP

    return DESCRIPTION.format(keys="\n".join("  " + line for line in KEY_HELP.splitlines()))


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.description = _description()
    parser.add_argument("clip", type=Path, metavar="CLIP",
                        help="video file or frame folder (or its .json)")
    parser.add_argument("--keys", default=None, metavar="KEYS",
                        help='scripted keys, e.g. "right*10 1 right*20 e s q" (no display)')
    parser.add_argument("--new", action="store_true",
                        help="start from an empty annotation even if one exists (it is kept as "
                             ".bak when you save)")
    parser.add_argument("--fps", type=float, default=None,
                        help="frame rate of a frame folder or of a video whose header lacks one")
    parser.add_argument("--no-window", action="store_true", help="use the terminal even with a display")
    parser.add_argument("--no-boxes", action="store_true",
                        help="do not run the tracker to propose hand boxes")
    parser.add_argument("--verbose", action="store_true", help="with --keys: a status line per key")


def _media_and_json(path: Path):
    from handcoach.datasets import VIDEO_SUFFIXES

    if path.suffix.lower() == ".json":
        stem = path.with_suffix("")
        if stem.is_dir():
            return stem, path
        for suffix in VIDEO_SUFFIXES:
            for cand in (path.with_suffix(suffix), path.with_suffix(suffix.upper())):
                if cand.is_file():
                    return cand, path
        raise FileNotFoundError(f"{path}: no video or frame folder with this stem beside it.")
    json_path = path.with_name((path.stem if path.suffix else path.name) + ".json")
    return path, json_path


def run(args) -> int:
    from handcoach.datasets import check_against_clip, load_annotation, open_video, save_annotation
    from handcoach.gestures.annotate import Annotator, TrackerBoxes, parse_keys
    from handcoach.gestures.annotate_ui import FrameCache, run_keys, run_terminal, run_window
    from handcoach.gestures.prompters import window_available

    keys = parse_keys(args.keys) if args.keys is not None else None
    media, json_path = _media_and_json(args.clip)
    annotation = None
    if json_path.is_file() and not args.new:
        try:
            annotation = load_annotation(json_path)
        except ValueError as exc:
            raise ValueError(f"{exc} Nothing was changed: fix the file, or pass --new to start "
                             "over (the file is then kept as .bak when you save).") from None
    clip = open_video(media, fps=args.fps or (annotation.fps if annotation is not None else None))
    if annotation is not None:
        check_against_clip(annotation, clip.n_frames, clip.frame_size, json_path)
    proposer = None
    if not args.no_boxes:
        proposer = TrackerBoxes(clip.frames, clip.frame_size).propose
    annotator = Annotator(clip.n_frames, clip.fps, clip.frame_size, annotation,
                          propose_box=proposer, path=json_path)
    print(f"{media}: {clip.n_frames} frames, {clip.fps:g} fps, "
          f"{clip.frame_size[0]}x{clip.frame_size[1]}, "
          f"{len(annotator.segments)} segments" + (f" from {json_path}" if annotation else ""))
    try:
        if keys is not None:
            run_keys(annotator, keys, verbose=args.verbose)
        elif not args.no_window and window_available():
            run_window(annotator, FrameCache(clip))
        else:
            run_terminal(annotator)
    except KeyboardInterrupt:
        print("interrupted")
    finally:
        if annotator.dirty and not annotator.discarded and not (keys is not None and not annotator.done):
            _keep_unsaved(annotator, json_path, save_annotation)
    return 0


def _keep_unsaved(annotator, json_path, save_annotation):
    """Edits left unsaved by a closed window or Ctrl-C go beside the clip, never lost."""
    if annotator.open is not None:
        annotator.press("e")
    try:
        ann = annotator.to_annotation()
    except ValueError as exc:
        print(f"unsaved edits could not be kept: {exc}")
        return
    spare = json_path.with_name(json_path.name + ".unsaved")
    save_annotation(spare, ann)
    print(f"unsaved edits kept in {spare} (rename it to {json_path.name} to use them)")
