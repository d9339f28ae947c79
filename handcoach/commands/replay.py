"""``handcoach replay``: re-run a session from its log and check that it reproduces its episodes."""
from __future__ import annotations

import argparse
from pathlib import Path

NAME = "replay"
HELP = "re-run a session folder from its events.jsonl and config; check episodes.csv is reproduced"
DESCRIPTION = """\
Whoever taught the session (a simulated teacher, a video through the recogniser, a live camera,
the keyboard), its folder holds what the learner was told and when: config.json (env, learner,
seed) and events.jsonl (every feedback taken, with its episode and step). replay gives the same
feedback at the same steps to a fresh learner and compares the new episodes.csv, cell by cell,
and the last checkpoint's weights, with the recorded ones. Exit status 0 when they are equal,
1 with the differences listed when they are not.

example:
  handcoach simulate --env cartpole --learner coach --episodes 10 --out /tmp/s0
  handcoach replay /tmp/s0
  handcoach replay /tmp/s0 --out /tmp/s0-replay      # keep the replayed session folder
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("folder", type=Path, metavar="DIR", help="the session folder to replay")
    parser.add_argument("--out", type=Path, metavar="DIR",
                        help="write the replayed session here (default: a temporary folder, removed)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args) -> int:
    from handcoach.learning.replay import replay_session

    if not args.folder.is_dir():
        raise FileNotFoundError(f"{args.folder}: no such session folder.")
    report = replay_session(args.folder, args.out, progress=not args.quiet)
    where = "" if args.out is None else f" (replayed session in {report.replay_folder})"
    if report.ok:
        print(f"{args.folder}: replayed {report.episodes} episodes from {report.events} feedback "
              f"events: episodes.csv and the last checkpoint reproduced exactly{where}.")
        return 0
    print(f"{args.folder}: the replay does NOT reproduce the session{where}:")
    for d in report.diffs:
        print(f"  {d}")
    return 1
