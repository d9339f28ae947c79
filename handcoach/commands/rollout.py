"""``handcoach rollout``: run a simple policy on cart-pole or dribbling and print the returns."""
from __future__ import annotations

import argparse
from pathlib import Path

NAME = "rollout"
HELP = "roll out the reference, a random or the zero policy on cart-pole or dribbling"
DESCRIPTION = """\
Run N episodes of a policy on one of the two MuJoCo problems and print one line per episode
(steps and return; for dribbling also the mean reward per step, the unit of the paper's
Table 1 AP) and a summary. Episode i is reset with seed S + i - 1, so any episode can be
rerun alone. Policies: reference (cart-pole LQR / dribbling speed ramp, the simulated
teachers' "right action"), random (uniform in [-1, 1]) and zero (action 0: no force; 50 mm/s).
--video writes every rendered step (.mp4: mp4v, .mkv: lossless FFV1) at the env's real-time
rate (50 / 5 fps), with a progress bar; offscreen rendering costs ~10 ms a frame with software
OpenGL, so a full 5,000-step cart-pole video takes about a minute (--max-steps shortens it).

example:
  handcoach rollout --env cartpole --policy reference --episodes 3 --seed 0
  handcoach rollout --env dribble --policy reference --episodes 10
  handcoach rollout --env cartpole --policy random --max-steps 200 --video /tmp/cartpole.mp4
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--env", required=True, metavar="ENV", help="cartpole or dribble")
    parser.add_argument("--policy", default="reference", metavar="POLICY",
                        help="reference (default), random or zero")
    parser.add_argument("--episodes", type=int, default=1, metavar="N", help="episodes to run (default 1)")
    parser.add_argument("--seed", type=int, default=0, metavar="S", help="seed of the first episode (default 0)")
    parser.add_argument("--max-steps", type=int, default=None, metavar="N",
                        help="cap episodes at N steps (default: the env's, 5000 / 2000)")
    parser.add_argument("--video", type=Path, default=None, metavar="PATH",
                        help="write the rendered rollout to PATH (.mp4 or .mkv)")


def run(args) -> int:
    from handcoach.sims import ENVS, POLICIES, make_env, make_policy, rollout

    if args.env not in ENVS:
        raise ValueError(f"--env must be one of {sorted(ENVS)}. Got {args.env!r} instead.")
    if args.policy not in POLICIES:
        raise ValueError(f"--policy must be one of {list(POLICIES)}. Got {args.policy!r} instead.")
    if args.episodes < 1:
        raise ValueError(f"--episodes must be >= 1. Got {args.episodes} instead.")
    if args.max_steps is not None and args.max_steps < 1:
        raise ValueError(f"--max-steps must be >= 1. Got {args.max_steps} instead.")
    env = make_env(args.env, render=args.video is not None, max_steps=args.max_steps)
    policy = make_policy(args.policy, env, seed=args.seed)
    results = rollout(env, policy, episodes=args.episodes, seed=args.seed, video=args.video,
                      on_episode=lambda r: print(episode_line(r, args.env), flush=True),
                      progress=args.video is not None)
    env.close()
    print(summary_line(results, args.env, args.policy, args.seed))
    if args.video is not None:
        print(f"wrote {args.video}")
    return 0


def episode_line(result, env_name: str) -> str:
    """``episode 1: steps 5000, return 5000.0`` (dribbling adds the mean reward per step)."""
    line = f"episode {result.episode}: steps {result.steps}, return {result.ret:.1f}"
    if env_name == "dribble":
        line += f", mean reward per step {result.mean_reward:.1f}"
    return line


def summary_line(results, env_name: str, policy: str, seed: int) -> str:
    import numpy as np

    steps = np.array([r.steps for r in results])
    rets = np.array([r.ret for r in results])
    line = (f"{env_name}, {policy} policy, {len(results)} episode(s) from seed {seed}: "
            f"mean steps {steps.mean():.1f}, mean return {rets.mean():.1f} "
            f"(min {rets.min():.1f}, max {rets.max():.1f})")
    if env_name == "dribble":
        means = np.array([r.mean_reward for r in results])
        line += f", mean reward per step {means.mean():.1f} (paper's Table 1 AP unit)"
    else:
        line += f", {sum(r.truncated for r in results)} reached the step cap"
    return line
