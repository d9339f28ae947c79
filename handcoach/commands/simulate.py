"""``handcoach simulate``: one teaching session with a simulated teacher, into a session folder."""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from handcoach.commands import BUILTIN_MODEL, model_arg

NAME = "simulate"
HELP = "teach cart-pole or dribbling with a simulated teacher (or run SARSA) into a session folder"
DESCRIPTION = """\
Run one session: a simulated person (subject N of a seeded population: reaction delay, press
rate, holds, lapses, wrong keys) teaches a learner through the keyboard channel. SARSA learns
from the env's reward and takes no teacher. The session folder is written as it goes
(config.json, events.jsonl, episodes.csv, checkpoints/, curve.png); --resume continues an
interrupted one and gives the same episodes as an unbroken run. Prints EC and AP at the end.

example:
  handcoach simulate --env cartpole --learner coach --subject 0 --episodes 30 --out /tmp/coach-s0
  handcoach simulate --resume /tmp/coach-s0            # continue it after a crash or Ctrl-C
  handcoach simulate --env dribble --learner tamer --subject 2 --episodes 20 --out /tmp/tamer-d2
  handcoach simulate --learner coach --subject 0 --channel camera --gestures model --out /tmp/cam-s0
"""

_LEARNERS = ("coach", "tamer", "actamer", "sarsa")
_ENVS = ("cartpole", "dribble")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    # Defaults are None so that a --resume run can tell what was asked from what was stored.
    parser.add_argument("--env", choices=_ENVS, help="the problem (default cartpole)")
    parser.add_argument("--learner", choices=_LEARNERS, help="the learner (default coach)")
    parser.add_argument("--subject", type=int, metavar="N",
                        help="simulated subject number, >= 0 (default 0; SARSA takes none)")
    parser.add_argument("--episodes", type=int, metavar="N", help="episodes to run (default 30)")
    parser.add_argument("--seed", type=int, metavar="S", help="session seed (default 0)")
    parser.add_argument("--out", type=Path, metavar="DIR", help="new session folder (absent or empty)")
    parser.add_argument("--resume", type=Path, metavar="DIR",
                        help="continue the session in DIR from its last complete episode")
    parser.add_argument("--fail-angle", type=float, metavar="DEG",
                        help="cart-pole failure angle in degrees (default the env's, 40)")
    parser.add_argument("--max-steps", type=int, metavar="N",
                        help="step cap per episode (default the env's: 5000 for cart-pole)")
    parser.add_argument("--credit", type=float, nargs=2, metavar=("LOW", "HIGH"),
                        help="credit window in seconds for the learner's uniform delay "
                             "(default the learner's: 0.2 0.8; with --channel camera, moved later by "
                             "the channel's delay: 0.6 1.2 for the default 4-frame decoder, 0.7 1.3 for a "
                             "--steady model's 6 frames)")
    parser.add_argument("--after-end", type=float, metavar="S",
                        help="seconds after an episode ends during which the teacher's reaction "
                             "to its end still counts, credited to its last steps (default 0: "
                             "the reset cuts it off; 0.8 with --channel camera; at most 1, the pause "
                             "between episodes)")
    parser.add_argument("--param", action="append", default=[], metavar="KEY=VALUE",
                        help="a learner constructor parameter, VALUE as JSON (repeatable), "
                             "e.g. --param beta=0.3")
    parser.add_argument("--channel", choices=("keyboard", "camera"),
                        help="how the teacher's signal reaches the learner: keyboard (the signal "
                             "itself, default) or camera (shown as a rendered hand gesture and "
                             "read back by the recogniser; needs --gestures)")
    parser.add_argument("--gestures", type=model_arg, metavar="MODEL",
                        help="gesture model for --channel camera (from `handcoach train-gestures`, or "
                             f"{BUILTIN_MODEL})")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def _learner_params(args) -> dict:
    params = {}
    for item in args.param:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ValueError(f"--param takes KEY=VALUE. Got {item!r} instead.")
        try:
            params[key] = json.loads(value)
        except json.JSONDecodeError:
            params[key] = value  # a bare word: a string
    if args.credit is not None:
        low, high = args.credit
        from handcoach.learning.credit import UniformDelay

        params["delay"] = UniformDelay(low, high).to_dict()
    return params


def build_config(args):
    """The SessionConfig the arguments ask for (a stored one, updated, when resuming)."""
    from handcoach.learning.session import SessionConfig, load_session_config

    given = {}
    if args.env is not None:
        given["env"] = args.env
    if args.learner is not None:
        given["learner"] = args.learner
    if args.seed is not None:
        given["seed"] = args.seed
    if args.episodes is not None:
        given["episodes"] = args.episodes
    if args.max_steps is not None:
        given["max_steps"] = args.max_steps
    if args.after_end is not None:
        given["after_end_s"] = args.after_end
    if args.channel is not None:
        given["channel"] = args.channel
    if args.gestures is not None:
        given["source_params"] = {"gestures": str(args.gestures)}
    params = _learner_params(args)
    if params:
        given["learner_params"] = params
    if args.subject is not None and args.subject < 0:
        raise ValueError(f"--subject must be an int >= 0. Got {args.subject} instead.")

    if args.resume is not None:
        base = load_session_config(args.resume).to_dict()
    else:
        base = SessionConfig().to_dict()
    base.update(given)
    env = base["env"]
    if args.fail_angle is not None:
        if env != "cartpole":
            raise ValueError("--fail-angle applies to cart-pole only (--env cartpole).")
        base["env_kwargs"] = {**base["env_kwargs"], "fail_angle_deg": float(args.fail_angle)}
    if base["learner"] == "sarsa":
        base["subject"] = None  # SARSA learns from the env's reward: no teacher
    elif args.subject is not None:
        base["subject"] = args.subject
    elif args.resume is None and base["subject"] is None:
        base["subject"] = 0
    return SessionConfig.from_dict(base)


def run(args) -> int:
    from handcoach.learning.metrics import first_episode_reaching
    from handcoach.learning.session import Session

    if args.out is None and args.resume is None:
        raise ValueError("give --out DIR for a new session, or --resume DIR to continue one.")
    if args.out is not None and args.resume is not None and args.out.resolve() != args.resume.resolve():
        raise ValueError(f"--out {args.out} and --resume {args.resume} name different folders; give one.")
    config = build_config(args)
    folder = args.resume if args.resume is not None else args.out
    studio = None
    if config.channel == "camera":
        from handcoach.commands._camera import camera_studio

        model = config.source_params.get("gestures")
        if model is None:
            raise ValueError(f"--channel camera needs --gestures MODEL ({BUILTIN_MODEL} comes with handcoach; "
                             "or train one with `handcoach train-gestures`).")
        studio = camera_studio(config, model)
        if args.resume is None:
            from handcoach.commands._camera import gesture_defaults

            config = gesture_defaults(config, studio.recognizer.model, studio.fps, after_end=args.after_end)
    elif args.gestures is not None:
        raise ValueError("--gestures applies to --channel camera only.")
    result = Session(config, folder, channel_factory=None if studio is None else studio.channel).run(
        resume=args.resume is not None, progress=not args.quiet)
    if studio is not None:
        from handcoach.commands._camera import describe_costs

        print(describe_costs(studio))
    if not result.rows:
        print(f"{folder}: no episode finished.")
        return 1
    perf = {"return": "return", "mean_reward": "reward per step"}.get(result.performance, result.performance)
    if config.env == "cartpole":
        perf = "steps balanced"
    ec = "not settled" if result.ec is None else str(result.ec)
    print(f"{config.learner} on {config.env}: {len(result.rows)} episodes -> {result.folder}")
    print(f"AP  {result.ap:,.1f}  (mean {perf} of the last 5 episodes)")
    print(f"EC  {ec}  (first episode from which every episode is within 10 % of AP)")
    print(f"EC' {result.ec_smoothed}  (first episode from which the mean of 5 reaches 90 % of AP)")
    if config.env == "cartpole":
        cap = max(r["steps"] for r in result.rows)
        top = first_episode_reaching([r["steps"] for r in result.rows], 5000)
        print(f"first 5,000-step episode: {top if top is not None else 'none'} (longest {cap:,} steps)")
    return 0
