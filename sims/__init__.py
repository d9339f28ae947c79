"""handcoach.sims: MuJoCo cart-pole and ball dribbling behind the Gymnasium API.

Importing this package registers ``handcoach/CartPole-v0`` and ``handcoach/Dribble-v0``;
``gym.make("handcoach.sims:handcoach/CartPole-v0")`` imports and registers in one go.
"""
import os as _os

# Offscreen MuJoCo rendering on machines without a display (must precede `import mujoco`).
if not _os.environ.get("DISPLAY"):
    _os.environ.setdefault("MUJOCO_GL", "egl")

from gymnasium.envs.registration import register as _register, registry as _registry

from .cartpole import CartPoleEnv
from .dribble import DribbleEnv
from .controllers import CartPoleLQR, DribbleController, reference_controller
from .rollouts import ENVS, POLICIES, EpisodeResult, make_env, make_policy, rollout
from .wrappers import CARTPOLE_LEVELS, DRIBBLE_SPEEDS_MM_S, DiscreteActions, make_discrete

CARTPOLE_ID = "handcoach/CartPole-v0"
"""Gymnasium id of the cart-pole env (5,000-step cap, failure angle 40 degrees)."""

if CARTPOLE_ID not in _registry:
    _register(
        id=CARTPOLE_ID,
        entry_point="handcoach.sims.cartpole:CartPoleEnv",
        max_episode_steps=5000,
        kwargs={"fail_angle_deg": 40.0},
    )

DRIBBLE_ID = "handcoach/Dribble-v0"
"""Gymnasium id of the 1-D ball dribbling env (rho_max 300 mm, 2,000-step safety cap)."""

if DRIBBLE_ID not in _registry:
    _register(
        id=DRIBBLE_ID,
        entry_point="handcoach.sims.dribble:DribbleEnv",
        max_episode_steps=2000,
        kwargs={"rho_max_mm": 300.0},
    )

__all__ = [
    "CARTPOLE_ID",
    "CARTPOLE_LEVELS",
    "DRIBBLE_ID",
    "DRIBBLE_SPEEDS_MM_S",
    "CartPoleEnv",
    "CartPoleLQR",
    "DiscreteActions",
    "DribbleController",
    "DribbleEnv",
    "ENVS",
    "EpisodeResult",
    "POLICIES",
    "make_env",
    "make_policy",
    "make_discrete",
    "reference_controller",
    "rollout",
]
