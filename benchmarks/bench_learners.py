"""Time per control step of the learners, beside a bare numpy 256-dot in the same run.

    .venv/bin/python benchmarks/bench_learners.py [--steps 20000] [--repeat 5]

COACH's target: ``act`` + ``update`` with the 256 cart-pole RBFs <= 20 us per step. Three COACH
figures: no feedback, a held key (a correction at every step, the worst case), and a 30 %
feedback rate (a teacher holding the key a third of the time). The other learners are shown for
comparison. Figures are thread CPU time, the best of ``--repeat`` runs (least disturbed by
other processes); the ratio to the bare dot is the machine-independent part.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from handcoach.learning import (
    ACTAMER, COACH, TAMER, Feedback, SARSALambda, cartpole_features,
)

DT = 0.02


def states(n: int, seed: int = 0) -> np.ndarray:
    """A cart-pole-like random walk (the learners' feature cache sees a new state each step)."""
    rng = np.random.default_rng(seed)
    scale = np.array([0.5, 0.1, 0.05, 0.2])
    return np.cumsum(rng.normal(size=(n, 4)) * scale * 0.05, axis=0)


def best_of(fn, repeat: int) -> float:
    # CPU time of this thread, not wall time: on a shared machine the wall clock also counts
    # the time other processes held the core.
    times = []
    for _ in range(repeat):
        t0 = time.thread_time()
        fn()
        times.append(time.thread_time() - t0)
    return min(times)


def bench_learner(make, listens_to, obs, fb_every: int | None, repeat: int) -> float:
    n = len(obs)
    # Feedback built beforehand: the session's cost of making it is not the learner's.
    fbs = [[] for _ in range(n)]
    if fb_every:
        for k in range(0, n, fb_every):
            fbs[k] = [Feedback(k * DT + DT, listens_to, 1 if (k // 7) % 2 else -1, "bench")]

    def run():
        learner = make()
        act, update = learner.act, learner.update
        for k in range(n):
            o = obs[k]
            a = act(o)
            update(o, a, 1.0, fbs[k], o, False, k * DT)

    return best_of(run, repeat) / n * 1e6


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=20000)
    p.add_argument("--repeat", type=int, default=5)
    args = p.parse_args(argv)
    n, repeat = args.steps, args.repeat
    obs = states(n)
    rbf = cartpole_features()
    feats = rbf(obs)
    w = np.random.default_rng(1).normal(size=256)

    def bare_dot():
        for k in range(n):
            w @ feats[k]

    def features_only():
        for k in range(n):
            rbf(obs[k])

    dot_us = best_of(bare_dot, repeat) / n * 1e6
    feat_us = best_of(features_only, repeat) / n * 1e6
    levels = np.array([[-1.0], [-0.5], [0.0], [0.5], [1.0]])
    rows = [
        ("bare numpy dot, 256 floats", dot_us),
        ("RBF features (256) of one state", feat_us),
        ("COACH act+update, no feedback", bench_learner(lambda: COACH(rbf, DT), "correction", obs, None, repeat)),
        ("COACH act+update, feedback 30 % of steps", bench_learner(lambda: COACH(rbf, DT), "correction", obs, 3, repeat)),
        ("COACH act+update, feedback every step", bench_learner(lambda: COACH(rbf, DT), "correction", obs, 1, repeat)),
        ("TAMER act+update, evaluation every 10 steps", bench_learner(lambda: TAMER(rbf, DT, levels), "evaluation", obs, 10, repeat)),
        ("ACTAMER act+update, evaluation every 10 steps", bench_learner(lambda: ACTAMER(rbf, DT), "evaluation", obs, 10, repeat)),
        ("SARSA(lambda) act+update", bench_learner(lambda: SARSALambda(rbf, DT, levels), None, obs, None, repeat)),
    ]
    print(f"{n} steps, thread CPU time, best of {repeat} (shared machine: compare ratios)")
    print(f"{'':48s} {'us/step':>9s} {'x dot':>7s}")
    for name, us in rows:
        print(f"{name:48s} {us:9.2f} {us / dot_us:7.1f}")
    worst = rows[4][1]
    print(f"COACH worst case {worst:.1f} us/step: target <= 20 us {'met' if worst <= 20 else 'NOT met'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
