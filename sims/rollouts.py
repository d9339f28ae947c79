"""Roll out a simple policy (reference, random, zero) on either env, optionally to a video."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import gymnasium as gym
import numpy as np

from .controllers import reference_controller

ENVS = {"cartpole": "handcoach/CartPole-v0", "dribble": "handcoach/Dribble-v0"}
"""Short names of the envs, as the command line takes them."""
POLICIES = ("reference", "random", "zero")
"""reference: the env's reference controller; random: uniform in [-1, 1]; zero: action 0
(no force on the cart; 50 mm/s commanded to the walking robot)."""
VIDEO_CODECS = {".mp4": "mp4v", ".mkv": "FFV1"}


@dataclass(frozen=True)
class EpisodeResult:
    """One rolled-out episode."""

    episode: int
    """1-based index in the rollout."""
    seed: int
    """Seed the episode was reset with."""
    steps: int
    ret: float
    """Sum of rewards (Gymnasium's return)."""
    terminated: bool
    truncated: bool

    @property
    def mean_reward(self) -> float:
        """Average reward per step (the paper's dribbling AP unit)."""
        return self.ret / max(self.steps, 1)


def make_env(name: str, render: bool = False, max_steps: int | None = None) -> gym.Env:
    """Make an env by short name (``cartpole``/``dribble``) or Gymnasium id."""
    env_id = ENVS.get(name, name)
    if env_id not in ENVS.values():
        raise ValueError(
            f"Unknown env {name!r}; expected one of {sorted(ENVS)} (or their ids {sorted(ENVS.values())})."
        )
    kwargs = {"render_mode": "rgb_array"} if render else {}
    if max_steps is not None:
        if isinstance(max_steps, bool) or not isinstance(max_steps, int) or max_steps < 1:
            raise ValueError(f"max_steps must be an int >= 1. Got {max_steps!r} instead.")
        kwargs["max_episode_steps"] = max_steps
    return gym.make(env_id, **kwargs)


def make_policy(name: str, env: gym.Env, seed: int = 0) -> Callable[[np.ndarray], np.ndarray]:
    """``obs -> action`` for a policy name in :data:`POLICIES`."""
    if name == "reference":
        return reference_controller(env)
    if name == "random":
        rng = np.random.default_rng(seed)
        return lambda obs: rng.uniform(-1.0, 1.0, size=(1,)).astype(np.float32)
    if name == "zero":
        return lambda obs: np.zeros(1, dtype=np.float32)
    raise ValueError(f"Unknown policy {name!r}; expected one of {list(POLICIES)}.")


def rollout(
    env: gym.Env,
    policy: Callable[[np.ndarray], np.ndarray],
    episodes: int = 1,
    seed: int = 0,
    video: str | Path | None = None,
    on_episode: Callable[[EpisodeResult], None] | None = None,
    progress: bool = False,
) -> list[EpisodeResult]:
    """Run ``episodes`` episodes; episode i (0-based) is reset with ``seed + i``.

    So episode 3 of ``seed=0`` is episode 1 of ``seed=2``. With ``video`` (``.mp4``: mp4v,
    ``.mkv``: lossless FFV1) every step's rendered frame is written at the env's
    ``render_fps``; the env must have ``render_mode="rgb_array"``. ``on_episode`` is called
    after each episode (to print as it goes); ``progress`` shows a tqdm bar per episode.
    """
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"episodes must be an int >= 1. Got {episodes!r} instead.")
    writer = _open_video(video, env) if video is not None else None
    results = []
    try:
        for i in range(episodes):
            obs, _ = env.reset(seed=seed + i)
            if writer is not None:
                _write(writer, env)
            steps, ret = 0, 0.0
            bar = _progress_bar(env, i, episodes) if progress else None
            while True:
                obs, reward, terminated, truncated, _ = env.step(policy(obs))
                steps += 1
                ret += float(reward)
                if writer is not None:
                    _write(writer, env)
                if bar is not None:
                    bar.update()
                if terminated or truncated:
                    break
            if bar is not None:
                bar.close()
            result = EpisodeResult(i + 1, seed + i, steps, ret, bool(terminated), bool(truncated))
            results.append(result)
            if on_episode is not None:
                on_episode(result)
    finally:
        if writer is not None:
            writer.release()
    return results


def _progress_bar(env, i, episodes):
    from tqdm import tqdm

    cap = env.spec.max_episode_steps if env.spec is not None else None
    return tqdm(total=cap, desc=f"episode {i + 1}/{episodes}", unit="step", leave=False)


def _open_video(path, env):
    import cv2

    path = Path(path)
    codec = VIDEO_CODECS.get(path.suffix.lower())
    if codec is None:
        raise ValueError(
            f"{path}: unsupported video extension {path.suffix!r}; use .mp4 (mp4v) or .mkv (lossless FFV1)."
        )
    if env.render_mode != "rgb_array":
        raise ValueError("Writing a video needs an env made with render_mode='rgb_array'.")
    if not path.parent.exists():
        raise FileNotFoundError(f"{path}: the folder {path.parent} does not exist.")
    height, width = env.unwrapped.height, env.unwrapped.width
    fps = float(env.metadata.get("render_fps", 30))
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*codec), fps, (width, height))
    if not writer.isOpened():
        raise ValueError(f"{path}: OpenCV could not open a {codec} video writer for it.")
    return writer


def _write(writer, env) -> None:
    frame = env.render()
    writer.write(np.ascontiguousarray(frame[:, :, ::-1]))   # RGB -> BGR
