"""``handcoach record-clips``: guided recording of a person's own gestures, annotated as it goes."""
from __future__ import annotations

import argparse
import getpass
from pathlib import Path

NAME = "record-clips"
HELP = "record a person's own gestures with on-screen prompts; writes annotated FFV1 clips"
DESCRIPTION = """\
Tell the person in front of the camera which gesture to show and when (a countdown, then for
each repeat and gesture "get ready: show POSITIVE", "HOLD", "rest"), record the camera
losslessly (FFV1 .mkv) and write each clip's annotation: the prompted holds, tightened to the
frames where the tracked hand was actually held still (held-still runs found against the
background seen while the person rested). meta says who (--subject), where (--place), when,
with which camera, and which segments were found held ("held") or kept as prompted
("prompt"). Prompts show in a window when a display exists, as terminal lines otherwise; q or
Esc in the window (or Ctrl-C) stops early and keeps what was recorded as a shorter clip.
--camera also takes a video file, played as if it were the camera (its frame times are the
prompt clock).

example:
  handcoach record-clips my_clips --camera 0 --subject alice --place lab-2 --repeats 3
  handcoach check-clips my_clips
  handcoach train-gestures my_clips -o alice.model
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("out", type=Path, metavar="OUT", help="folder the clips are written to")
    parser.add_argument("--camera", required=True, metavar="N|VIDEO",
                        help="camera number (0, 1, ...) or a video file standing in for one")
    parser.add_argument("--subject", default=None, metavar="NAME",
                        help="who is recording (meta.subject and the clip names; default: your "
                             "login name)")
    parser.add_argument("--place", default="", metavar="TEXT",
                        help="where (meta.place: room, lighting, background)")
    parser.add_argument("--gestures", default="positive,negative,reward,punishment,neutral",
                        metavar="G1,G2,...", help="gestures to prompt (default: all five)")
    parser.add_argument("--repeats", type=int, default=3, metavar="N",
                        help="prompts of each gesture per clip (default 3)")
    parser.add_argument("--clips", type=int, default=1, metavar="K",
                        help="clips to record one after the other (default 1)")
    parser.add_argument("--hold", type=float, default=2.0, metavar="S",
                        help="seconds each gesture is held (default 2)")
    parser.add_argument("--ready", type=float, default=1.5, metavar="S",
                        help="seconds to raise the hand before each hold (default 1.5)")
    parser.add_argument("--rest", type=float, default=1.5, metavar="S",
                        help="seconds of rest after each hold (default 1.5)")
    parser.add_argument("--lead", type=float, default=3.0, metavar="S",
                        help="countdown before the first prompt of each clip (default 3)")
    parser.add_argument("--shuffle", action="store_true",
                        help="shuffle the gesture order in each repeat (seeded by --seed)")
    parser.add_argument("--seed", type=int, default=0, help="seed of --shuffle (default 0)")
    parser.add_argument("--size", default=None, metavar="WxH",
                        help="ask the camera for this frame size (e.g. 640x480)")
    parser.add_argument("--fps", type=float, default=None, help="ask the camera for this rate")
    parser.add_argument("--no-window", action="store_true",
                        help="prompt in the terminal even when a display exists")
    parser.add_argument("--realtime", action="store_true",
                        help="play a video-file camera at its own rate (a device always is)")


def _login():
    try:
        return getpass.getuser()
    except (OSError, KeyError):  # no login name in this environment (containers, services)
        return None


def _size(text):
    if text is None:
        return None
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise ValueError(f"--size must be WIDTHxHEIGHT, e.g. 640x480. Got {text!r} instead.") from None
    if w < 16 or h < 16:
        raise ValueError(f"--size must be at least 16x16. Got {text!r} instead.")
    return (w, h)


def run(args) -> int:
    from handcoach.gestures.prompters import TerminalPrompter, WindowPrompter, window_available
    from handcoach.gestures.recording import (CameraEnded, ScheduleConfig, next_clip_path,
                                              open_camera, parse_gestures, record_clip)

    if args.clips < 1:
        raise ValueError(f"--clips must be >= 1. Got {args.clips} instead.")
    schedule = ScheduleConfig(gestures=parse_gestures(args.gestures), repeats=args.repeats,
                              lead_s=args.lead, ready_s=args.ready, hold_s=args.hold,
                              rest_s=args.rest, shuffle=args.shuffle, seed=args.seed)
    subject = args.subject or _login() or "subject"
    if args.out.exists() and not args.out.is_dir():
        raise ValueError(f"{args.out}: exists and is not a folder; OUT is the folder the clips "
                         "go to.")
    camera = open_camera(args.camera, _size(args.size), args.fps)
    prompter = (WindowPrompter() if not args.no_window and window_available()
                else TerminalPrompter())
    print(f"recording {args.clips} clip(s) of {schedule.duration:.0f} s from camera "
          f"{args.camera}: {', '.join(schedule.gestures)} x {schedule.repeats}")
    try:
        for k in range(args.clips):
            path = next_clip_path(args.out, subject)
            print(f"clip {k + 1} of {args.clips}: {path}")
            meta = {"subject": subject, "place": args.place}
            try:
                result = record_clip(camera, path, schedule, prompter, meta=meta,
                                     realtime=args.realtime)
            except CameraEnded:
                if k == 0:
                    raise
                print(f"the camera ended after {k} clip(s).")
                break
            held = sum(s.source == "held" for s in result.segments)
            print(f"wrote {result.path} ({result.n_frames} frames, {len(result.segments)} "
                  f"segments: {held} found held, {len(result.segments) - held} as prompted)")
            if result.stopped:
                break
    finally:
        prompter.close()
        camera.close()
    return 0
