"""``handcoach demo``: the whole chain on this machine, with no data and no configuration.

pixels -> gestures -> feedback bus -> COACH -> MuJoCo: render a small clip set, train the
recogniser on it, let a simulated teacher teach cart-pole with COACH through the camera channel
(its intentions shown as hand gestures by a person who was not in the training clips, read back
by the recogniser), record the video it showed, and check that ``handcoach teach --video`` on
that video replays the session exactly.
"""
from __future__ import annotations

import argparse
import json
import shutil
import time
from pathlib import Path

from handcoach.commands import BUILTIN_MODEL, model_arg

NAME = "demo"
HELP = "the whole chain end to end: render clips, train the recogniser, teach cart-pole by gestures"
DESCRIPTION = """\
In about three minutes on two cores, with nothing to download or configure:

  1. roll out both MuJoCo problems with their reference controllers (the simulated teacher's
     idea of the right action);
  2. render a small set of annotated gesture clips (synthetic hands, rooms, webcams);
  3. train the recogniser (LBP histograms + five SVMs) on them;
  4. teach cart-pole with COACH: a simulated teacher (subject 0, a person not in the clips)
     shows its corrections as hand gestures in front of a simulated webcam; only what the
     recogniser reads reaches the learner. The frames it showed are saved as teacher.mkv.
     For comparison the same teacher then teaches through the keyboard channel (no pixels);
  5. replay: `handcoach teach --video teacher.mkv` gives the same session, event for event.

Everything goes to --out (default ./handcoach-demo): clips/, model, teacher.mkv, session/
(config.json, events.jsonl, episodes.csv, checkpoints/, curve.png), replay/. A second run
reuses the clips and the model (--fresh renders and trains again).

example:
  handcoach demo
  handcoach demo --out /tmp/demo --episodes 20
  handcoach demo --gestures builtin:cnn800l --out /tmp/demo-cnn   # the built-in CNN reads the gestures
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, default=Path("handcoach-demo"), metavar="DIR",
                        help="output folder (default ./handcoach-demo)")
    parser.add_argument("--seed", type=int, default=0, metavar="S", help="seed of everything (default 0)")
    parser.add_argument("--episodes", type=int, default=25, metavar="N",
                        help="cart-pole episodes to teach (default 25)")
    parser.add_argument("--max-steps", type=int, default=500, metavar="N",
                        help="step cap per episode, to keep the demo short (default 500 = 10 s; "
                             "the paper's is 5000)")
    parser.add_argument("--clips", type=int, default=8, metavar="N", help="clips to render (default 8)")
    parser.add_argument("--subject", type=int, default=0, metavar="N", help="the simulated teacher (default 0)")
    parser.add_argument("--compare-episodes", type=int, default=40, metavar="N",
                        help="episodes of the keyboard-channel comparison (default 40; 0 skips it)")
    parser.add_argument("--no-replay", action="store_true", help="skip step 5")
    parser.add_argument("--fresh", action="store_true", help="render and train again even if --out has them")
    parser.add_argument("--gestures", type=model_arg, default=None, metavar="MODEL",
                        help=f"teach through this recogniser (a model file, or {BUILTIN_MODEL}, the CNN that "
                             "comes with handcoach) instead of rendering clips and training one (steps 2-3)")


def run(args) -> int:
    from handcoach.gestures.model_io import model_name

    if args.episodes < 1 or args.max_steps < 1 or args.clips < 2:
        raise ValueError("--episodes and --max-steps must be >= 1 and --clips >= 2.")
    out = args.out
    if out.exists() and not out.is_dir():
        raise ValueError(f"{out}: exists and is not a folder; choose another --out.")
    if args.gestures is not None:
        from handcoach.gestures import load_model

        load_model(args.gestures)  # not a model: a clear error now, before any work
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()

    def stage(n, text):
        print(f"\n[{n}/5] {text}  ({time.perf_counter() - start:.0f} s)", flush=True)

    stage(1, "the two problems with their reference controllers")
    demo_reference_controllers(seed=args.seed)

    if args.gestures is None:
        model_path = _clips_and_model(args, out, stage)
    else:
        model_path = args.gestures
        print(f"\n[2-3/5] no clips rendered, no training: teaching through {model_name(model_path)}")

    stage(4, f"teaching cart-pole with COACH through the camera channel (subject {args.subject}, "
             f"{args.episodes} episodes of at most {args.max_steps} steps)")
    session_dir, video, config = _teach(args, out, model_path)

    if args.compare_episodes > 0:
        print(f"\nfor comparison, the same simulated teacher through the keyboard channel (its signal "
              f"itself, no pixels; {args.compare_episodes} episodes, the paper's 5,000-step cap):")
        _keyboard(args, out)

    replay_ok = None
    if not args.no_replay:
        stage(5, "replaying the session from its teacher video (handcoach teach --video)")
        replay_ok = _replay(args, out, model_path, video, session_dir)

    total = time.perf_counter() - start
    print(f"\ndone in {total:.0f} s. Everything is in {out}/:")
    trained = "clips/ (training clips)  model (the recogniser)  " if args.gestures is None else ""
    print(f"  {trained}{video.name} (what the teacher showed)")
    print(f"  {session_dir.name}/ (the session: episodes.csv, events.jsonl, checkpoints/, curve.png)"
          f"  session-keyboard/ (the comparison)")
    print("next:")
    print(f"  handcoach replay {session_dir}")
    print(f"  handcoach teach --video {video} --gestures {model_name(model_path)} --max-steps {args.max_steps} "
          f"--seed {args.seed} --out NEW_DIR")
    print(f"  handcoach teach --keyboard --out NEW_DIR          (teach it yourself)")
    return 0 if replay_ok in (None, True) else 1


def demo_reference_controllers(seed: int = 0) -> list:
    """Roll out one reference episode per problem, print a line each; return the results."""
    from handcoach.sims import make_env, make_policy, rollout

    results = []
    for name, what in (("cartpole", "cart-pole, LQR"), ("dribble", "ball dribbling, speed ramp")):
        env = make_env(name)
        (result,) = rollout(env, make_policy("reference", env), episodes=1, seed=seed)
        env.close()
        line = f"  {what}: {result.steps} steps, return {result.ret:.1f}"
        if name == "cartpole":
            line += " (balanced to the 5,000-step cap)" if result.truncated else " (the pole fell)"
        else:
            line += (f", mean reward per step {result.mean_reward:.1f} "
                     "(the paper's COACH reaches an AP of 104.8 in this unit)")
        print(line, flush=True)
        results.append(result)
    return results


def _clips_and_model(args, out: Path, stage) -> Path:
    from handcoach.datasets import list_clips, render_clips
    from handcoach.gestures import TrainConfig, load_model, save_model, train_model

    clips_dir, model_path = out / "clips", out / "model"
    stamp = out / "clips" / ".demo.json"
    want = {"clips": args.clips, "seed": args.seed}
    reuse = (not args.fresh and model_path.is_file() and stamp.is_file()
             and json.loads(stamp.read_text()) == want)
    if reuse:
        try:
            load_model(model_path)
        except ValueError:
            reuse = False
    if reuse:
        stage(2, f"clips: reusing {clips_dir} ({args.clips} clips)")
        stage(3, f"recogniser: reusing {model_path}")
        return model_path
    stage(2, f"rendering {args.clips} annotated gesture clips (320x240, 30 fps) into {clips_dir}")
    if clips_dir.exists():
        shutil.rmtree(clips_dir)
    render_clips(clips_dir, args.clips, seed=1000 + args.seed, no_hand=1, progress=True)
    stamp.write_text(json.dumps(want))
    stage(3, "training the recogniser (ROI + Kalman tracking + LBP + five SVMs, cross-validated)")
    config = TrainConfig(C_grid=(0.03, 0.1, 0.3), threshold_grid=(-0.25, 0.0), n_splits=3,
                         frame_step=3, seed=args.seed)
    model = train_model(list_clips(clips_dir), config, progress=True)
    save_model(model, model_path)
    print(f"wrote {model_path}")
    return model_path


def _fresh_session_dir(path: Path) -> Path:
    """An empty folder for a session; an earlier demo's session there is removed."""
    if path.exists():
        if (path / "config.json").is_file() or not any(path.iterdir()):
            shutil.rmtree(path)
        else:
            raise ValueError(f"{path}: exists and is not a handcoach session; move it or choose another --out.")
    return path


def _teach(args, out: Path, model_path: Path):
    from handcoach.commands._camera import camera_studio, describe_costs, gesture_defaults
    from handcoach.gestures.frames import FrameRecorder
    from handcoach.learning.session import Session, SessionConfig

    session_dir = _fresh_session_dir(out / "session")
    video = out / "teacher.mkv"
    config = SessionConfig(env="cartpole", learner="coach", subject=args.subject, seed=args.seed,
                           episodes=args.episodes, channel="camera", max_steps=args.max_steps,
                           source_params={"gestures": str(model_path), "teacher_video": str(video)})
    recorder = FrameRecorder(video, fps=30.0, times=False)  # frames on the simulated clock: i / 30
    studio = camera_studio(config, model_path, recorder=recorder)
    config = gesture_defaults(config, studio.recognizer.model, studio.fps)
    try:
        result = Session(config, session_dir, channel_factory=studio.channel).run(progress=True)
    finally:
        studio.close()
    rows = result.rows
    print(f"steps balanced per episode: {', '.join(str(int(r['steps'])) for r in rows)}")
    print(f"feedback taken per episode: {', '.join(str(int(r['feedbacks'])) for r in rows)}")
    ec = "not settled" if result.ec is None else result.ec
    print(f"AP {result.ap:,.1f} (mean of the last 5 episodes)   EC {ec}   "
          f"best {max(int(r['steps']) for r in rows):,} steps (cap {args.max_steps:,})")
    print(describe_costs(studio))
    print(f"session folder: {session_dir}   learning curve: {session_dir / 'curve.png'}")
    print(f"teacher video: {video} ({recorder.n} frames, {recorder.n / 30:.1f} s)")
    return session_dir, video, config


def _keyboard(args, out: Path) -> None:
    from handcoach.learning.metrics import first_episode_reaching
    from handcoach.learning.session import Session, SessionConfig

    folder = _fresh_session_dir(out / "session-keyboard")
    config = SessionConfig(env="cartpole", learner="coach", subject=args.subject, seed=args.seed,
                           episodes=args.compare_episodes)
    result = Session(config, folder).run(progress=True)
    steps = [int(r["steps"]) for r in result.rows]
    top = first_episode_reaching(steps, 5000)
    print(f"steps balanced per episode: {', '.join(map(str, steps))}")
    print(f"AP {result.ap:,.1f}   first 5,000-step episode: {top if top is not None else 'none'}   "
          f"session folder: {folder}")


def _replay(args, out: Path, model_path: Path, video: Path, session_dir: Path) -> bool:
    from handcoach.commands._camera import gesture_defaults
    from handcoach.commands.teach import run_frames_session
    from handcoach.gestures import load_model
    from handcoach.gestures.frames import VideoFrames
    from handcoach.learning.session import SessionConfig

    replay_dir = _fresh_session_dir(out / "replay")
    frames = VideoFrames(video)
    # what `teach --video` does by default: the gesture channel's credit window, 0.8 s after the end
    config = SessionConfig(env="cartpole", learner="coach", subject=None, seed=args.seed,
                           episodes=args.episodes, source="video", max_steps=args.max_steps,
                           source_params={"video": str(video), "gestures": str(model_path)})
    config = gesture_defaults(config, load_model(model_path), frames.fps, say=lambda _: None)
    try:
        run_frames_session(config, frames, load_model(model_path), replay_dir,
                           total=frames.n_frames, desc="teach --video")
    finally:
        frames.close()
    same_rows = (replay_dir / "episodes.csv").read_text() == (session_dir / "episodes.csv").read_text()
    same_events = (replay_dir / "events.jsonl").read_text() == (session_dir / "events.jsonl").read_text()
    if same_rows and same_events:
        print(f"teach --video {video.name} reproduced the session exactly: the same "
              f"{sum(1 for _ in open(session_dir / 'events.jsonl'))} feedback events and the same "
              f"episodes.csv ({replay_dir})")
        return True
    print(f"teach --video {video.name} did NOT reproduce the session "
          f"(episodes.csv {'same' if same_rows else 'differs'}, events {'same' if same_events else 'differ'}): "
          f"compare {session_dir} with {replay_dir}")
    return False
