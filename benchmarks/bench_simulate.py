"""Learner x problem with simulated teachers: EC, AP and first 5,000-step episode per subject.

Runs one `handcoach simulate`-equivalent session per subject (same configs as the CLI), prints
one line per session and a summary (median over the subjects), and writes the session folders
under --out. Also the reference controller's own performance on the problem, for scale.

    python benchmarks/bench_simulate.py --env cartpole --learner coach --subjects 0 1 2
    python benchmarks/bench_simulate.py --env cartpole --learner coach --credit 0.2 0.5
    python benchmarks/bench_simulate.py --env dribble --learner reference

Wall times are of a shared 2-core machine; compare rows of the same run.
"""
from __future__ import annotations

import argparse
import json
import shutil
import statistics
import time
from pathlib import Path

import numpy as np


def reference_performance(env_name: str, episodes: int = 10, seed: int = 0) -> tuple[float, float]:
    """Mean (steps, performance) of the env's reference controller over ``episodes`` starts."""
    import gymnasium as gym

    import handcoach.sims as sims
    from handcoach.learning.session import ENVS, PERFORMANCE, episode_seeds

    env = gym.make(ENVS[env_name], disable_env_checker=True)
    controller = sims.reference_controller(ENVS[env_name])
    steps, perf = [], []
    for e in range(1, episodes + 1):
        obs, _ = env.reset(seed=int(episode_seeds(seed, e)["env"].generate_state(1)[0]))
        total, n = 0.0, 0
        while True:
            obs, r, term, trunc, _ = env.step(controller(obs))
            total += r
            n += 1
            if term or trunc:
                break
        steps.append(n)
        perf.append(total if PERFORMANCE[env_name] == "return" else total / n)
    return float(np.mean(steps)), float(np.mean(perf))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--env", default="cartpole", choices=["cartpole", "dribble"])
    p.add_argument("--learner", default="coach", choices=["coach", "tamer", "actamer", "sarsa", "reference"])
    p.add_argument("--subjects", type=int, nargs="+", default=[0, 1, 2],
                   help="subjects (for SARSA: run numbers, used as seeds)")
    p.add_argument("--episodes", type=int, default=30)
    p.add_argument("--credit", type=float, nargs=2, metavar=("LOW", "HIGH"))
    p.add_argument("--fail-angle", type=float)
    p.add_argument("--after-end", type=float, default=0.0,
                   help="seconds the teacher's reaction after an episode's end still counts")
    p.add_argument("--out", type=Path, default=Path("/tmp/handcoach-bench"))
    p.add_argument("--json", type=Path, help="append the summary as one JSON line to this file")
    args = p.parse_args()

    if args.learner == "reference":
        steps, perf = reference_performance(args.env)
        print(f"reference controller on {args.env}: mean steps {steps:.1f}, performance {perf:.2f}")
        return

    from handcoach.learning.credit import UniformDelay
    from handcoach.learning.metrics import first_episode_reaching
    from handcoach.learning.session import Session, SessionConfig

    params = {}
    if args.credit:
        params["delay"] = UniformDelay(*args.credit).to_dict()
    env_kwargs = {"fail_angle_deg": args.fail_angle} if args.fail_angle is not None else {}
    rows = []
    for s in args.subjects:
        teacherless = args.learner == "sarsa"
        cfg = SessionConfig(env=args.env, learner=args.learner, learner_params=params,
                            env_kwargs=env_kwargs, subject=None if teacherless else s, seed=s,
                            episodes=args.episodes, plot_every=10_000, after_end_s=args.after_end)
        tag = f"{args.env}-{args.learner}-{'r' if teacherless else 's'}{s}"
        if args.credit:
            tag += f"-credit{args.credit[0]}-{args.credit[1]}"
        if args.fail_angle is not None:
            tag += f"-fail{args.fail_angle:g}"
        if args.after_end:
            tag += f"-after{args.after_end:g}"
        out = args.out / tag
        shutil.rmtree(out, ignore_errors=True)
        t0 = time.perf_counter()
        result = Session(cfg, out).run(progress=False)
        wall = time.perf_counter() - t0
        steps = [r["steps"] for r in result.rows]
        first = first_episode_reaching(steps, 5000) if args.env == "cartpole" else None
        rows.append({"subject": s, "ec": result.ec, "ec_smoothed": result.ec_smoothed, "ap": result.ap,
                     "first5000": first, "wall_s": wall, "total_steps": sum(steps),
                     "feedbacks": sum(r["feedbacks"] for r in result.rows)})
        us = wall / max(1, sum(steps)) * 1e6
        print(f"{tag}: EC {result.ec} EC' {result.ec_smoothed} AP {result.ap:.1f} "
              f"first5000 {first} | {sum(steps)} steps, {rows[-1]['feedbacks']} feedbacks, "
              f"{wall:.1f} s ({us:.0f} us/step)", flush=True)

    def med(key):
        vals = [r[key] if r[key] is not None else float("inf") for r in rows]
        return statistics.median(vals)

    summary = {"env": args.env, "learner": args.learner, "credit": args.credit, "after_end": args.after_end,
               "fail_angle": args.fail_angle, "subjects": args.subjects, "episodes": args.episodes,
               "median_ec": med("ec"), "median_ec_smoothed": med("ec_smoothed"), "median_ap": med("ap"),
               "median_first5000": med("first5000") if args.env == "cartpole" else None,
               "wall_s": sum(r["wall_s"] for r in rows), "rows": rows}
    print(f"MEDIAN {args.env} {args.learner} credit={args.credit} after_end={args.after_end}: EC {summary['median_ec']} "
          f"EC' {summary['median_ec_smoothed']} AP {summary['median_ap']:.1f} "
          f"first5000 {summary['median_first5000']} (total wall {summary['wall_s']:.0f} s)")
    if args.json:
        with open(args.json, "a") as fh:
            fh.write(json.dumps(summary) + "\n")


if __name__ == "__main__":
    main()
