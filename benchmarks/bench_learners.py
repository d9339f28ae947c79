"""Time per control step of the learners, beside a bare numpy 256-dot in the same run.

    .venv/bin/python benchmarks/bench_learners.py [--steps 5000] [--repeat 15]
    .venv/bin/python benchmarks/bench_learners.py --session [--steps 20000] [--repeat 5]

``--session`` times whole session steps instead (env, teacher, channel and learner, as Table 1
runs them): cart-pole SARSA(lambda) and cart-pole COACH on the keyboard, ours beside the
straightforward loop kept as the baseline in ``bench_session_step.py`` (see there).

COACH's target: ``act`` + ``update`` with the 256 cart-pole RBFs <= 20 us per step. Three COACH
figures: no feedback, a held key (a correction at every step, the worst case), and a 30 %
feedback rate (a teacher holding the key a third of the time). The other learners are shown for
comparison. Figures are thread CPU time: the best of ``--repeat`` interleaved runs (least
disturbed by other processes) and the median ratio to the bare dot timed in the same repeat
(the machine-independent part).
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


def cpu_time(fn) -> float:
    """Seconds of this thread's CPU time spent in ``fn()`` (not wall time: on a shared machine
    the wall clock also counts the time other processes held the core)."""
    t0 = time.thread_time()
    fn()
    return time.thread_time() - t0


def learner_loop(make, listens_to, obs, fb_every: int | None):
    """A session's inner loop (act, then update with that step's feedback) for one learner."""
    n = len(obs)
    # Feedback built beforehand: the session's cost of making it is not the learner's.
    fbs = [[] for _ in range(n)]
    if fb_every:
        for k in range(0, n, fb_every):
            fbs[k] = [Feedback(k * DT, listens_to, 1 if (k // 7) % 2 else -1, "bench")]

    def run():
        learner = make()
        act, update = learner.act, learner.update
        for k in range(n):
            o = obs[k]
            a = act(o)
            update(o, a, 1.0, fbs[k], o, False, k * DT)

    return run


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=5000)
    p.add_argument("--repeat", type=int, default=15)
    p.add_argument("--session", action="store_true",
                   help="time whole cart-pole session steps, ours against the straightforward loop")
    args = p.parse_args(argv)
    if args.session:
        import sys
        from pathlib import Path

        sys.path.insert(0, str(Path(__file__).resolve().parent))
        import bench_session_step

        return bench_session_step.main(["--steps", str(max(args.steps, 1000)),
                                        "--repeat", str(min(args.repeat, 5))])
    n, repeat = args.steps, args.repeat
    obs = states(n)
    rbf = cartpole_features()
    feats = rbf(obs)
    w = np.random.default_rng(1).normal(size=256)
    levels = np.array([[-1.0], [-0.5], [0.0], [0.5], [1.0]])

    def bare_dot():
        for k in range(n):
            w @ feats[k]

    def features_only():
        for k in range(n):
            rbf(obs[k])

    cases = [
        ("bare numpy dot, 256 floats", bare_dot),
        ("RBF features (256) of one state", features_only),
        ("COACH act+update, no feedback", learner_loop(lambda: COACH(rbf, DT), "correction", obs, None)),
        ("COACH act+update, feedback 30 % of steps", learner_loop(lambda: COACH(rbf, DT), "correction", obs, 3)),
        ("COACH act+update, feedback every step", learner_loop(lambda: COACH(rbf, DT), "correction", obs, 1)),
        ("TAMER act+update, evaluation every 10 steps", learner_loop(lambda: TAMER(rbf, DT, levels), "evaluation", obs, 10)),
        ("ACTAMER act+update, evaluation every 10 steps", learner_loop(lambda: ACTAMER(rbf, DT), "evaluation", obs, 10)),
        ("SARSA(lambda) act+update", learner_loop(lambda: SARSALambda(rbf, DT, levels), None, obs, None)),
    ]
    # Interleaved: each repeat times every case back to back, so a burst of load from other
    # processes hits the baseline and the learners alike; the per-repeat ratio to the dot is
    # the robust figure, the best time the least disturbed one.
    times = np.zeros((repeat, len(cases)))
    for r in range(repeat):
        for c, (_, fn) in enumerate(cases):
            times[r, c] = cpu_time(fn) / n * 1e6
    best = times.min(axis=0)
    ratio = np.median(times / times[:, :1], axis=0)
    print(f"{n} steps x {repeat} interleaved repeats, thread CPU time (shared machine)")
    print(f"{'':48s} {'best us/step':>12s} {'median x dot':>13s}")
    for (name, _), us, x in zip(cases, best, ratio):
        print(f"{name:48s} {us:12.2f} {x:13.1f}")
    worst = best[4]
    print(f"COACH worst case (a correction every step): {worst:.1f} us/step, "
          f"{ratio[4]:.1f} x the bare dot; target <= 20 us {'met' if worst <= 20 else 'NOT met'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
