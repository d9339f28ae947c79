"""``handcoach render-clips``: write synthetic clips of the five gestures with annotations."""
from __future__ import annotations

import argparse
from pathlib import Path

NAME = "render-clips"
HELP = "render synthetic gesture clips (an articulated MuJoCo hand over cluttered rooms)"
DESCRIPTION = """\
Write N clips to OUT (clip-000.mkv + clip-000.json, ...): a subject (skin tone, hand size and
build, left or right hand, sleeve, watch, their own way of posing) in a room (procedural
clutter or a real photograph, their own face, skin-coloured and moving things) shows the five
gestures, each held 0.5-2 s, turned about every axis, moving on to the next or leaving and
coming back; the camera varies exposure, white balance, flicker, light changes, noise, blur,
motion blur and JPEG compression. Every clip with a hand shows all five gestures; K clips
show the room only. Segments cover exactly the held frames, boxes come from the render's hand
mask. FFV1 .mkv, lossless; the same seed writes the same bytes.

example:
  handcoach render-clips clips --clips 8 --seed 5 --no-hand 2
  handcoach check-clips clips
"""


def _size(text: str) -> tuple[int, int]:
    parts = text.lower().split("x")
    if len(parts) != 2 or not all(p.isdigit() for p in parts):
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT such as 320x240, got {text!r}")
    return int(parts[0]), int(parts[1])


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("out", type=Path, metavar="OUT", help="folder to write the clips to")
    parser.add_argument("--clips", type=int, default=10, metavar="N",
                        help="number of clips (default 10)")
    parser.add_argument("--seed", type=int, default=0, metavar="S", help="seed (default 0)")
    parser.add_argument("--no-hand", type=int, default=0, metavar="K",
                        help="how many of the N clips show no hand (default 0)")
    parser.add_argument("--size", type=_size, default=(320, 240), metavar="WxH",
                        help="frame size (default 320x240)")
    parser.add_argument("--fps", type=float, default=30.0, help="frame rate (default 30)")


def run(args) -> int:
    from handcoach.datasets import GESTURES, render_clips

    clips = render_clips(args.out, args.clips, seed=args.seed, no_hand=args.no_hand,
                         size=args.size, fps=args.fps)
    frames = sum(c.n_frames for c in clips)
    counts = {g: 0 for g in GESTURES}
    for c in clips:
        for s in c.annotation.segments:
            counts[s.gesture] += 1
    per = ", ".join(f"{g} {n}" for g, n in counts.items())
    print(f"wrote {len(clips)} clips to {args.out}: {frames} frames, "
          f"{frames / args.fps / 60:.1f} min; segments: {per}")
    return 0
