"""Discrete-action views of the envs, for the learners that choose among levels (TAMER, SARSA)."""
from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .cartpole import CartPoleEnv
from .dribble import DribbleEnv

CARTPOLE_LEVELS = np.array([-1.0, -0.5, 0.0, 0.5, 1.0])
"""Cart-pole force levels (x 10 N): five. Three (left, none, right) is the classic TAMER/SARSA
set and can balance, but bang-bang at +-10 N is far from the reference LQR, whose actions sit
mostly inside +-0.5: with five levels a teacher's "right action" is never more than 0.25
(2.5 N) from a level, while the action-value table stays small enough to learn in tens of
episodes."""

DRIBBLE_SPEEDS_MM_S = np.linspace(20.0, 100.0, 10)
"""Ten walking speeds as in the paper, evenly over the speeds the walk engine achieves
(20..100 mm/s; commands below 20 mm/s are clipped to 20, so 0 or 10 would duplicate 20)."""


class DiscreteActions(gym.ActionWrapper):
    """Expose ``Discrete(n)``: action ``i`` is the continuous action ``actions[i]``.

    Parameters
    ----------
    env : gymnasium.Env
        An env with a ``Box(-1, 1, (1,))`` action space.
    actions : array-like of shape (n,) or (n, 1)
        The continuous actions, in the env's normalised units, each in [-1, 1].

    Attributes
    ----------
    actions : ndarray of shape (n, 1), float32
    """

    def __init__(self, env: gym.Env, actions):
        super().__init__(env)
        a = np.asarray(actions, dtype=np.float64)
        if a.ndim == 1:
            a = a[:, None]
        box = env.action_space
        if (
            a.ndim != 2 or a.shape[0] < 1 or a.shape[1:] != box.shape
            or not np.all(np.isfinite(a))
            or np.any(a < box.low) or np.any(a > box.high)
        ):
            raise ValueError(
                f"The 'actions' parameter of DiscreteActions must be an (n, {box.shape[0]}) array "
                f"inside the env's action space [{box.low}, {box.high}]. Got {actions!r} instead."
            )
        self.actions = a.astype(np.float32)
        self.action_space = spaces.Discrete(len(self.actions))

    def action(self, action):
        i = int(action) if np.ndim(action) == 0 else -1
        if not 0 <= i < len(self.actions) or i != action:
            raise ValueError(
                f"DiscreteActions({self.env.unwrapped.__class__.__name__}): the action must be an "
                f"int in [0, {len(self.actions) - 1}]. Got {action!r} instead."
            )
        return self.actions[i].copy()


def make_discrete(env: gym.Env | str) -> DiscreteActions:
    """The default discretisation: five force levels for cart-pole, ten speeds for dribbling.

    ``env`` may be an env (wrapped or not) or a Gymnasium id, which is made first.
    """
    if isinstance(env, str):
        env = gym.make(env)
    base = env.unwrapped
    if isinstance(base, CartPoleEnv):
        return DiscreteActions(env, CARTPOLE_LEVELS)
    if isinstance(base, DribbleEnv):
        return DiscreteActions(env, DRIBBLE_SPEEDS_MM_S / 50.0 - 1.0)
    raise TypeError(
        "make_discrete knows the handcoach CartPole and Dribble envs; "
        f"got {base.__class__.__name__}. Use DiscreteActions(env, actions) for others."
    )
