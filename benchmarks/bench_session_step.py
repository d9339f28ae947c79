"""Per-step cost of the two cart-pole session loops of Table 1, ours beside the straightforward one.

    .venv/bin/python benchmarks/bench_session_step.py [--steps 20000] [--repeat 5]

Two cases, each a whole control step of a session (learner, env, teacher, channel, bus):

- SARSA(lambda) on cart-pole (625 RBFs, 5 force levels), no teacher;
- COACH on cart-pole with a simulated subject on the keyboard channel.

"straightforward" is the code before the speed work, kept here as the baseline: the learner's
old `act`/`update` (numpy `greedy`, validation of every action, a fresh array for alpha delta e),
the env stepped through Gymnasium's ``TimeLimit``/``OrderEnforcing`` wrappers, the old
cart-pole ``step`` and the LQR teacher's ``np.clip``. Both share the teacher and channel code;
the baseline computes the RBF features in numpy (already separable: per-dimension memberships,
4 x 5 exponentials for 625 features, and their outer product). "ours" is
`handcoach.learning.loop.run_episode` with the package's classes, whose features (and SARSA's
update) run compiled (`handcoach.learning._compiled`). Both run the same seeded episodes and
the script says whether they took the same steps: the compiled code rounds differently (equal
to rounding, not bit for bit), so a run may part from the baseline's at a near-tie ("no
(compiled)"; SARSA's does within the first episodes). Figures are thread
CPU time per control step, the best of ``--repeat`` interleaved repeats (least disturbed by
other processes on a shared machine), and the median ratio of the repeats.
"""
from __future__ import annotations

import argparse
import math
import time

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium.wrappers import OrderEnforcing, TimeLimit
from scipy.linalg.blas import ddot as _ddot

import handcoach.sims as sims
from handcoach.learning import COACH, SARSALambda, cartpole_features
from handcoach.learning.base import check_action, greedy, nearest_level
from handcoach.learning.feedback import FeedbackBus
from handcoach.learning.loop import NoSource, TeacherSource, run_episode
from handcoach.learning.sarsa import sarsa_cartpole_features
from handcoach.learning.session import episode_seeds
from handcoach.learning.teachers import SimulatedTeacher, subject_traits
from handcoach.sims.cartpole import MAX_FORCE, X_THRESHOLD, CartPoleEnv
from handcoach.sims._checks import check_action as env_check_action

DT = 0.02
LEVELS = [[-1.0], [-0.5], [0.0], [0.5], [1.0]]


# ----------------------------------------------------------------------------- the baseline
class StraightCartPole(CartPoleEnv):
    """The cart-pole env with its step as it was (``_obs`` re-reads qpos, mujoco.mj_step looked up)."""

    def step(self, action):
        u, clipped = env_check_action("CartPoleEnv", action)
        if clipped:
            self._clipped_steps += 1
        data = self.data
        data.ctrl[0] = u
        mujoco.mj_step(self.model, data, self._n_substeps)
        x, theta = data.qpos.tolist()
        terminated = bool(x < -X_THRESHOLD or x > X_THRESHOLD or abs(theta) > self._fail_angle)
        info = {"clipped": clipped, "clipped_steps": self._clipped_steps, "force_n": MAX_FORCE * u}
        return self._obs(), 1.0, terminated, False, info


def straight_env():
    """As ``gym.make("handcoach/CartPole-v0", disable_env_checker=True)`` builds it."""
    return TimeLimit(OrderEnforcing(StraightCartPole()), max_episode_steps=5000)


def numpy_features(features, x):
    """The RBF features in plain numpy (per-dimension memberships, then their outer product)."""
    if np.isnan(x).any():
        raise ValueError(f"RBFFeatures: the observation contains NaN: {x.tolist()}.")
    return features._outer(features.memberships(x))


class StraightSARSA(SARSALambda):
    """SARSA(lambda) with the straightforward step (numpy on the 5 action values)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._cache = {}

    def _choose(self, f):
        q = self.w_ @ f
        if self.rng_.random() < self.epsilon_now:
            return int(self.rng_.integers(self.n_actions)), q
        return greedy(q, self.rng_), q

    def act(self, obs):
        x = np.asarray(obs, dtype=np.float64).reshape(-1)
        key = x.tobytes()
        if self._next is not None and self._next[0] == key:
            i = self._next[1]
        else:
            i = self._choose(self._feat_straight(x, key))[0]
        self._next = None
        self._last = (key, i)
        return self.actions[i].copy()

    def _feat_straight(self, x, key):
        cache = self._cache
        f = cache.get(key)
        if f is None:
            f = numpy_features(self.features, x)
            if len(cache) >= 2:
                cache.clear()
            cache[key] = f
        return f

    def update(self, obs, action, reward, feedback=(), next_obs=None, terminated=False, t=0.0):
        x = np.asarray(obs, dtype=np.float64).reshape(-1)
        key = x.tobytes()
        f = self._feat_straight(x, key)
        a = check_action(action, self.action_dim, "SARSALambda")
        r = float(reward)
        if not math.isfinite(r):
            raise ValueError(f"SARSALambda: the reward must be finite. Got {reward!r}.")
        last = self._last
        if last is not None and last[0] == key and (self.actions[last[1]] == a).all():
            i = last[1]
        else:
            i = nearest_level(self.actions, a)
        q = float(self.w_[i] @ f)
        self.traces_ *= self.gamma * self.lam
        np.maximum(self.traces_[i], f, out=self.traces_[i])
        if terminated or next_obs is None:
            target = r
            self._next = None
        else:
            x2 = np.asarray(next_obs, dtype=np.float64).reshape(-1)
            key2 = x2.tobytes()
            f2 = self._feat_straight(x2, key2)
            j, q2 = self._choose(f2)
            target = r + self.gamma * float(q2[j])
            self._next = (key2, j)
        self.w_ += (self.alpha * (target - q)) * self.traces_


class StraightCOACH(COACH):
    """COACH computing its features through the checking ``RBFFeatures.__call__``, clipping its
    action in a loop over the action dimensions."""

    def act(self, obs):
        f = self._features(obs)
        p = [_ddot(self.w_[0], f)] if self.action_dim == 1 else (self.w_ @ f).tolist()
        for i, (lo, hi) in enumerate(zip(self._low_list, self._high_list)):
            if p[i] < lo:
                p[i] = lo
            elif p[i] > hi:
                p[i] = hi
        a = np.array(p)
        self._last_action = a
        return a

    def _features(self, obs):
        x = np.asarray(obs, dtype=np.float64)
        if x.ndim != 1:
            x = x.reshape(-1)
        key = x.tobytes()
        if key == self._last_key:
            return self._last_f
        f = numpy_features(self.features, x)
        self._last_key, self._last_f = key, f
        return f


def straight_lqr(K):
    def controller(obs):
        u = -(K @ np.asarray(obs, dtype=np.float64))
        return np.clip(u, -1.0, 1.0).astype(np.float32)
    return controller


def straight_episode(env, learner, bus, source, *, env_seed, t0):
    """The step loop at its plainest: every step through the env's wrappers and the source."""
    obs, _ = env.reset(seed=env_seed)
    k = 0
    while True:
        t = t0 + k * DT
        action = learner.act(obs)
        next_obs, reward, terminated, truncated, _ = env.step(action)
        source.step(t, obs, action)
        taken = bus.take(t + DT)
        learner.update(obs, action, reward, taken, next_obs, terminated, t)
        obs = next_obs
        k += 1
        if terminated or truncated:
            break
    learner.end_episode()
    bus.take(math.inf)
    return k


def ours_episode(env, learner, bus, source, *, env_seed, t0):
    return run_episode(env, learner, bus, source, episode=0, env_seed=env_seed, t0=t0, dt=DT).steps


# ----------------------------------------------------------------------------- the cases
def make_case(kind: str, straight: bool, subject: int = 0):
    """``(env, learner, bus, source)`` of one session, built the straightforward way or ours."""
    env = straight_env() if straight else gym.make(sims.CARTPOLE_ID, disable_env_checker=True)
    bus = FeedbackBus()
    if kind == "sarsa":
        cls = StraightSARSA if straight else SARSALambda
        learner = cls(sarsa_cartpole_features(), DT, LEVELS, alpha=0.03, gamma=0.995, lam=0.9,
                      epsilon=0.1, epsilon_decay=0.99, q_init=1 / (1 - 0.995), seed=7)
        return env, learner, bus, NoSource()
    learner = (StraightCOACH if straight else COACH)(cartpole_features(), DT)
    controller = straight_lqr(sims.CartPoleLQR().K_) if straight else None
    teacher = SimulatedTeacher(sims.CARTPOLE_ID, subject_traits(subject, 0), np.random.default_rng(0),
                               controller=controller)
    return env, learner, bus, TeacherSource(teacher, bus, "correction")


def run_steps(case, episode_fn, n_steps: int, seed: int = 3):
    """Episodes of the session seeded as `Session` seeds them until ``n_steps`` steps;
    returns (CPU seconds, steps per episode)."""
    env, learner, bus, source = case
    lengths, e, t0 = [], 0, 0.0
    c0 = time.thread_time()
    while sum(lengths) < n_steps:
        e += 1
        seeds = episode_seeds(seed, e)
        source.start_episode(e, seeds, t0)
        k = episode_fn(env, learner, bus, source, env_seed=int(seeds["env"].generate_state(1)[0]), t0=t0)
        source.end_episode()
        lengths.append(k)
        t0 += k * DT + 1.0
    return time.thread_time() - c0, lengths


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=20000, help="control steps per case and repeat")
    p.add_argument("--repeat", type=int, default=5)
    args = p.parse_args(argv)
    print(f"{args.steps} steps per case x {args.repeat} interleaved repeats, thread CPU time "
          "(shared machine: compare the rows of one run)")
    print(f"{'':34s} {'straightforward':>16s} {'ours':>9s} {'ratio':>7s}   same episodes")
    for kind, label in (("sarsa", "SARSA(lambda) cart-pole step"), ("coach", "COACH keyboard cart-pole step")):
        times = np.zeros((args.repeat, 2))
        same = True
        for r in range(args.repeat):
            # Fresh sessions each repeat (the same seeds): the two loops see the same states.
            t_old, len_old = run_steps(make_case(kind, True), straight_episode, args.steps)
            t_new, len_new = run_steps(make_case(kind, False), ours_episode, args.steps)
            same &= len_old == len_new
            times[r] = t_old / sum(len_old) * 1e6, t_new / sum(len_new) * 1e6
        best = times.min(axis=0)
        ratio = float(np.median(times[:, 0] / times[:, 1]))
        verdict = "yes" if same else "no (compiled)"  # rounds otherwise: see the docstring
        print(f"{label:34s} {best[0]:13.1f} us {best[1]:6.1f} us {ratio:6.2f}x   {verdict}"
              f"  ({len(len_new)} episodes, mean {np.mean(len_new):.0f} steps)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
