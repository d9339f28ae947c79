"""``handcoach check-clips``: validate a clip folder and summarise what it holds."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

NAME = "check-clips"
HELP = "validate a folder of annotated clips and print a summary"
DESCRIPTION = """\
Open every clip of DIR (video files or numbered-frame folders, each with a same-stem .json
annotation) and check the format: JSON syntax, fields, version, fps, frame size against the
video, gestures, segment order and overlap, segments and boxes within the clip, gaps in frame
numbering, annotations without clips and clips without annotations. Prints every problem
(file and field) and exits with status 1, or prints a summary: clips, frames, minutes,
segments per gesture, frame sizes. Every frame is decoded (a truncated video is caught);
--quick reads headers and first frames only.

example:
  handcoach check-clips clips
  handcoach check-clips clips --quick
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("dir", type=Path, metavar="DIR", help="folder of annotated clips")
    parser.add_argument("--quick", action="store_true",
                        help="read each clip's header and first frame only (do not decode "
                             "every frame)")


def run(args) -> int:
    from handcoach.datasets import ClipError, summarize_clips

    try:
        summary = summarize_clips(args.dir, decode=not args.quick, progress=True)
    except ClipError as exc:
        for problem in exc.problems:
            print(f"handcoach check-clips: {problem}", file=sys.stderr)
        print(f"handcoach check-clips: {args.dir}: {len(exc.problems)} problem(s); "
              "the folder is not valid", file=sys.stderr)
        return 1
    print(summary.text())
    return 0
