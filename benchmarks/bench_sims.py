"""Control steps per second of the two envs: through gym.make beside a raw mj_step loop.

Both run in the same process, one after the other, with the same random actions, so their
ratio stays meaningful on a loaded machine. The raw loop does exactly the physics of a
control step (cart-pole: one RK4 mj_step at 0.02 s; dribbling: twenty 0.01 s steps of the
ball) and the same termination test, and nothing else.

    python benchmarks/bench_sims.py            # 20,000 cart-pole steps, 4,000 dribbling steps
    python benchmarks/bench_sims.py --steps 100000 --repeats 5
"""
from __future__ import annotations

import argparse
import time

import gymnasium as gym
import mujoco
import numpy as np

import handcoach.sims as sims


def gym_rate(env_id: str, actions: np.ndarray, **make_kwargs) -> float:
    env = gym.make(env_id, **make_kwargs)
    env.reset(seed=0)
    step, reset = env.step, env.reset
    t0 = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = step(a)
        if terminated or truncated:
            reset()
    rate = len(actions) / (time.perf_counter() - t0)
    env.close()
    return rate


def raw_cartpole_rate(actions: np.ndarray) -> float:
    env = sims.CartPoleEnv()
    model, data = env.model, mujoco.MjData(env.model)
    n, fail = env._n_substeps, np.radians(env.fail_angle_deg)
    t0 = time.perf_counter()
    for a in actions:
        data.ctrl[0] = a[0]
        mujoco.mj_step(model, data, n)
        if abs(data.qpos[0]) > 2.4 or abs(data.qpos[1]) > fail:
            mujoco.mj_resetData(model, data)
    return len(actions) / (time.perf_counter() - t0)


def raw_dribble_rate(actions: np.ndarray) -> float:
    env = sims.DribbleEnv()
    model, data = env.model, mujoco.MjData(env.model)
    n = env._n_substeps
    data.qvel[0] = 0.5
    t0 = time.perf_counter()
    for _ in actions:
        mujoco.mj_step(model, data, n)
        if data.qvel[0] <= 0.0:
            data.qvel[0] = 0.5
    return len(actions) / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=20_000, help="cart-pole control steps per run")
    parser.add_argument("--repeats", type=int, default=3, help="runs of each; the best is reported")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    cases = [
        ("cartpole", sims.CARTPOLE_ID, raw_cartpole_rate, args.steps),
        ("dribble", sims.DRIBBLE_ID, raw_dribble_rate, max(args.steps // 5, 1)),
    ]
    print("control steps per second (best of %d; one process, one core; machine shared)" % args.repeats)
    for name, env_id, raw, steps in cases:
        actions = rng.uniform(-1, 1, (steps, 1)).astype(np.float32)
        best = {"gym.make": 0.0, "gym.make(disable_env_checker=True)": 0.0, "raw mj_step": 0.0}
        for _ in range(args.repeats):   # interleaved, so load changes hit all three alike
            best["gym.make"] = max(best["gym.make"], gym_rate(env_id, actions))
            best["gym.make(disable_env_checker=True)"] = max(
                best["gym.make(disable_env_checker=True)"], gym_rate(env_id, actions, disable_env_checker=True))
            best["raw mj_step"] = max(best["raw mj_step"], raw(actions))
        for label, rate in best.items():
            ratio = best["raw mj_step"] / rate
            print(f"  {name:8s} {label:38s} {rate:10,.0f} /s   raw/this {ratio:5.2f}")


if __name__ == "__main__":
    main()
