"""``handcoach teach``: a teaching session with a person — from a video, a live camera or the keyboard."""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from handcoach.commands import BUILTIN_MODEL, model_arg

NAME = "teach"
HELP = "teach cart-pole or dribbling from a gesture video, a live camera or the keyboard"
DESCRIPTION = """\
A person teaches the learner, and the session folder is written as it goes (config.json,
events.jsonl, episodes.csv, checkpoints/, curve.png, summary.json).

--video FILE   the video is the teacher: its gestures are read by the recogniser (--gestures)
               and the session runs on the video's clock (frame i at i/fps), the env stepping
               in lockstep; the session ends with the video (--loop goes round again), faster
               than real time. A video recorded with --save-video replays its session exactly.
--camera N     the same from a live camera (cv2.VideoCapture(N); a device path or URL works
               too, and a video file given here is played at its frame rate as if it were a
               camera) on the wall clock. --save-video F.mkv records what the session saw.
--keyboard     arrow keys correct (up/right +1, down/left -1, held = every step), r/+ reward,
               p/- punish, space pauses, q quits; a terminal view (and MuJoCo's viewer when a
               display exists). A held key is one whose repeats keep coming (0.15 s at most
               between them, --key-hold).

Stopping early (q, Ctrl-C, the camera gone) keeps every finished episode.

example:
  handcoach teach --env cartpole --learner coach --video teacher.mkv --gestures model --out s1
  handcoach teach --learner coach --camera 0 --gestures model --save-video s2.mkv --out s2
  handcoach teach --video s2.mkv --gestures model --out s2-replay     # same episodes as s2
  handcoach teach --env dribble --learner tamer --keyboard --episodes 10 --out s3
"""

_ENVS = ("cartpole", "dribble")
_LEARNERS = ("coach", "tamer", "actamer", "sarsa")
UNTIL_STOPPED = 1_000_000
"""Episodes of a session that ends with its video, camera or quit key (no episode count given)."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    how = parser.add_mutually_exclusive_group(required=True)
    how.add_argument("--video", type=Path, metavar="FILE", help="a video (or frame folder) of the teacher's gestures")
    how.add_argument("--camera", metavar="N", help="a live camera: index, device path or URL")
    how.add_argument("--keyboard", action="store_true", help="teach live with the keyboard")
    parser.add_argument("--env", choices=_ENVS, default="cartpole", help="the problem (default cartpole)")
    parser.add_argument("--learner", choices=_LEARNERS, default="coach", help="the learner (default coach)")
    parser.add_argument("--gestures", type=model_arg, metavar="MODEL",
                        help=f"gesture model (from `handcoach train-gestures`, or {BUILTIN_MODEL}, the CNN that "
                             "comes with handcoach); needed with --video/--camera")
    parser.add_argument("--out", type=Path, required=True, metavar="DIR", help="new session folder (absent or empty)")
    parser.add_argument("--loop", action="store_true", help="--video: go round again at its end")
    parser.add_argument("--episodes", type=int, metavar="N",
                        help="stop after N episodes (default: when the video, camera or person stops)")
    parser.add_argument("--seed", type=int, default=0, metavar="S", help="session seed: env starts, learner (default 0)")
    parser.add_argument("--max-steps", type=int, metavar="N", help="step cap per episode (default the env's)")
    parser.add_argument("--fail-angle", type=float, metavar="DEG", help="cart-pole failure angle (default 40)")
    parser.add_argument("--after-end", type=float, default=None, metavar="S",
                        help="feedback up to S seconds after an episode's last step still counts "
                             "(a person reacting to the fall; at most 1; default 0 with --keyboard, "
                             "0.8 with gestures)")
    parser.add_argument("--credit", type=float, nargs=2, metavar=("LOW", "HIGH"),
                        help="credit window in seconds for the learner's uniform delay (default: "
                             "0.2 0.8 with --keyboard; with gestures that window moved later by the "
                             "gesture channel's delay, 0.6 1.2 for a 30 fps video and the default k=4 decoder)")
    parser.add_argument("--fps", type=float, help="--video: frame rate of a frame folder (default the container's)")
    parser.add_argument("--save-video", type=Path, metavar="F.mkv",
                        help="--camera: record the frames the session saw (FFV1), for an exact replay")
    parser.add_argument("--key-hold", type=float, default=0.15, metavar="S",
                        help="--keyboard: a key is held until S seconds pass without a repeat (default 0.15)")
    parser.add_argument("--repeat-delay", type=float, default=None, metavar="S",
                        help="--keyboard: hold a first press this long, bridging the terminal's "
                             "initial key-repeat delay (default: --key-hold)")
    parser.add_argument("--no-viewer", action="store_true", help="--keyboard: no MuJoCo viewer window")
    parser.add_argument("--param", action="append", default=[], metavar="KEY=VALUE",
                        help="a learner constructor parameter, VALUE as JSON (repeatable)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def _learner_params(items) -> dict:
    params = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ValueError(f"--param takes KEY=VALUE. Got {item!r} instead.")
        try:
            params[key] = json.loads(value)
        except json.JSONDecodeError:
            params[key] = value
    return params


def _check_args(args) -> str:
    mode = "video" if args.video is not None else "camera" if args.camera is not None else "keyboard"
    if mode in ("video", "camera") and args.gestures is None:
        raise ValueError(f"--{mode} needs --gestures MODEL ({BUILTIN_MODEL} comes with handcoach; or train one "
                         f"with `handcoach train-gestures`).")
    if mode == "keyboard" and args.gestures is not None:
        raise ValueError("--gestures applies to --video and --camera, not to --keyboard.")
    if args.save_video is not None and mode != "camera":
        raise ValueError("--save-video records a live camera session (--camera); "
                         "a --video session already has its video.")
    if args.loop and mode != "video":
        raise ValueError("--loop applies to --video only.")
    if args.fps is not None and mode != "video":
        raise ValueError("--fps applies to --video only.")
    if args.episodes is not None and args.episodes < 1:
        raise ValueError(f"--episodes must be >= 1. Got {args.episodes} instead.")
    if args.fail_angle is not None and args.env != "cartpole":
        raise ValueError("--fail-angle applies to cart-pole only (--env cartpole).")
    if not args.key_hold > 0:
        raise ValueError(f"--key-hold must be > 0 seconds. Got {args.key_hold} instead.")
    return mode


def run(args) -> int:
    from handcoach.learning.live import check_teachable

    mode = _check_args(args)
    check_teachable(args.learner, "a person" if mode == "keyboard" else "gestures")
    if mode == "keyboard":
        return _run_keyboard(args)
    return _run_frames(args, mode)


def _config(args, mode: str, source_params: dict):
    from handcoach.learning.session import SessionConfig

    env_kwargs = {} if args.fail_angle is None else {"fail_angle_deg": float(args.fail_angle)}
    params = _learner_params(args.param)
    if args.credit is not None:
        from handcoach.learning.credit import UniformDelay

        params["delay"] = UniformDelay(*args.credit).to_dict()
    return SessionConfig(
        env=args.env, env_kwargs=env_kwargs, learner=args.learner,
        learner_params=params, subject=None, seed=args.seed,
        episodes=args.episodes if args.episodes is not None else UNTIL_STOPPED,
        source=mode, source_params=source_params, max_steps=args.max_steps,
        after_end_s=float(args.after_end or 0.0),
    )


def _watching_env_factory(holder: dict):
    from handcoach.learning.live import make_watched_env

    def factory(cfg):
        holder["env"] = make_watched_env(cfg)
        return holder["env"]

    return factory


def _run_frames(args, mode: str) -> int:
    from handcoach.gestures import load_model
    from handcoach.gestures.frames import CaptureFrames, FrameRecorder, VideoFrames
    from handcoach.gestures.model_io import model_name
    from handcoach.learning.live import LiveClock

    model = load_model(args.gestures)
    recorder = None
    if mode == "video":
        frames = VideoFrames(args.video, loop=args.loop, fps=args.fps)
        params = {"video": str(args.video), "gestures": str(args.gestures), "loop": args.loop,
                  "fps": frames.fps, "frames": frames.n_frames,
                  "frame_times": None if frames.times_file is None else str(frames.times_file)}
        total = None if args.loop else frames.n_frames
        if args.loop and args.episodes is None:
            print("--loop without --episodes: the session goes round until Ctrl-C.")
    else:
        camera = int(args.camera) if args.camera.isdigit() else args.camera
        clock = LiveClock()
        pace = None
        if isinstance(camera, str) and Path(camera).is_file():
            from handcoach.datasets import open_video

            pace = open_video(camera).fps  # a file standing in for a camera: play it in real time
        if args.save_video is not None:
            recorder = FrameRecorder(args.save_video, fps=pace or 30.0)
        frames = CaptureFrames(camera, clock=clock, pace_fps=pace, recorder=recorder)
        if recorder is not None:
            recorder.fps = frames.fps if pace is None else pace
        params = {"camera": args.camera, "gestures": str(args.gestures),
                  "save_video": None if args.save_video is None else str(args.save_video)}
        total = None
    from handcoach.commands._camera import gesture_defaults

    config = gesture_defaults(_config(args, mode, params), model, frames.fps, after_end=args.after_end)
    wall = time.perf_counter()
    try:
        out, source = run_frames_session(config, frames, model, args.out, total=total,
                                         progress=not args.quiet, desc=f"{args.learner} {args.env} ({mode})")
    finally:
        frames.close()
        if recorder is not None:
            recorder.close()
    wall = time.perf_counter() - wall
    _report(config, out, mode)
    if source is not None:
        holds = ", ".join(f"{g} {n}" for g, n in sorted(source.holds.items())) or "none"
        seconds = (source.n_frames / frames.fps) if mode == "video" else None
        speed = f" ({seconds / wall:.1f}x real time)" if seconds and wall > 0 else ""
        print(f"frames seen: {source.n_frames} in {wall:.1f} s{speed}; gestures recognised: {holds}")
    if recorder is not None:
        times = "" if recorder.times_file is None else f" and {recorder.times_file.name}"
        print(f"recorded {recorder.n} frames to {recorder.path}{times}; replay this session exactly with:")
        print(f"  handcoach teach --env {args.env} --learner {args.learner} --seed {args.seed} "
              f"--video {recorder.path} --gestures {model_name(args.gestures)} --out NEW_DIR"
              + ("" if args.max_steps is None else f" --max-steps {args.max_steps}")
              + ("" if args.fail_angle is None else f" --fail-angle {args.fail_angle:g}")
              + f" --after-end {config.after_end_s:g}"
              + ("" if args.credit is None else f" --credit {args.credit[0]:g} {args.credit[1]:g}")
              + "".join(f" --param {p}" for p in args.param))
    return 0 if out.result.rows else 1


def run_frames_session(config, frames, model, out_dir, *, total=None, progress=True, desc="teach"):
    """Run a session whose feedback is the recogniser's reading of ``frames``, until they end.

    Returns ``(StoppedResult, GestureSource)``.
    """
    from tqdm.auto import tqdm

    from handcoach.commands._camera import learner_vocabulary
    from handcoach.gestures import GestureRecognizer
    from handcoach.gestures.frames import FramesEnded
    from handcoach.gestures.session_source import GestureSource
    from handcoach.learning.live import run_until_stopped
    from handcoach.learning.session import Session

    holder: dict = {}

    def source_factory(cfg, bus, learner):
        dt = float(holder["env"].unwrapped.dt)
        recognizer = GestureRecognizer(model, vocabulary=learner_vocabulary(cfg.learner))
        holder["source"] = GestureSource(frames, recognizer, bus, dt, progress=holder.get("bar"))
        return holder["source"]

    session = Session(config, out_dir, source_factory=source_factory,
                      env_factory=_watching_env_factory(holder))
    bar = tqdm(total=total, unit="frame", desc=desc, disable=not progress, dynamic_ncols=True)
    holder["bar"] = bar
    try:
        out = run_until_stopped(session, stop_on=(FramesEnded,))
    finally:
        bar.close()
    return out, holder.get("source")


def _run_keyboard(args) -> int:
    import sys

    from handcoach.learning.keyboard_ui import (
        KeyboardSource,
        KeyHold,
        TerminalKeys,
        TerminalView,
        ViewerKeys,
        has_display,
        launch_viewer,
    )
    from handcoach.learning.live import LiveClock, run_until_stopped
    from handcoach.learning.session import Session

    config = _config(args, "keyboard", {"key_hold_s": args.key_hold, "repeat_delay_s": args.repeat_delay})
    hold = KeyHold(args.key_hold, args.repeat_delay)
    keys = TerminalKeys()  # raises a clear error without a terminal
    clock = LiveClock()
    holder: dict = {}
    view = TerminalView(f"handcoach teach: {args.learner} on {args.env} (keyboard)", out=sys.stdout)
    viewer_keys = ViewerKeys()

    def source_factory(cfg, bus, learner):
        env = holder["env"]
        viewer = None
        if has_display() and not args.no_viewer:
            viewer = launch_viewer(env, viewer_keys)
        holder["viewer"] = viewer
        inputs = [keys] + ([viewer_keys] if viewer is not None else [])
        clock.start()
        return KeyboardSource(bus, clock, float(env.unwrapped.dt), inputs, hold=hold, view=view,
                              watch=env, viewer=viewer)

    session = Session(config, args.out, source_factory=source_factory,
                      env_factory=_watching_env_factory(holder))
    try:
        out = run_until_stopped(session)
    finally:
        keys.close()
        view.close()
        if holder.get("viewer") is not None:
            holder["viewer"].close()
    _report(config, out, "keyboard")
    return 0 if out.result.rows else 1


def _report(config, out, mode: str) -> None:
    result = out.result
    rows = result.rows
    if out.stopped:
        print(f"session stopped: {out.stopped}")
    if not rows:
        print(f"{result.folder}: no episode finished.")
        return
    perf = result.performance
    unit = "steps balanced" if config.env == "cartpole" else perf.replace("_", " ")
    values = ", ".join(f"{r[perf]:.4g}" for r in rows[:60]) + (" ..." if len(rows) > 60 else "")
    n_fb = sum(int(r["feedbacks"]) for r in rows)
    print(f"{config.learner} on {config.env} from the {mode}: {len(rows)} episodes, {n_fb} feedbacks taken")
    print(f"{unit} per episode: {values}")
    ec = "not settled" if result.ec is None else str(result.ec)
    print(f"AP {result.ap:,.1f} (mean of the last 5)   EC {ec}   best {max(r[perf] for r in rows):,.4g}")
    print(f"session folder: {result.folder}  (curve: {result.folder / 'curve.png'})")
