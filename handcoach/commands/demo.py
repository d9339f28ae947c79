"""``handcoach demo``: the most complete thing handcoach does so far, with no setup."""
from __future__ import annotations

import argparse

NAME = "demo"
HELP = "show handcoach working end to end on this machine (no data, no configuration)"
DESCRIPTION = """\
Roll out both MuJoCo problems with their reference controllers, the "right action" the
simulated teachers use: cart-pole balanced by an LQR for the full 5,000 steps, and the
walking robot dribbling the ball across the 6 m field. Prints what happened in each.

example:
  handcoach demo
  handcoach demo --seed 3
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seed", type=int, default=0, metavar="S", help="seed of the episodes (default 0)")


def run(args) -> int:
    demo_reference_controllers(seed=args.seed)
    return 0


def demo_reference_controllers(seed: int = 0) -> list:
    """Roll out one reference episode per problem, print a line each; return the results."""
    from handcoach.sims import make_env, make_policy, rollout

    print("handcoach demo: the two problems with their reference controllers")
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
