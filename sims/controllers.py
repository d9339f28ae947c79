"""Reference controllers: the "right action" that simulated teachers hold a learner to.

Both are callables ``obs -> action`` in the env's normalised action units, shape (1,), float32,
and functions of the observation alone (the policy class the learners can represent).
"""
from __future__ import annotations

import struct
from typing import Callable

import gymnasium as gym
import mujoco
import numpy as np

from .cartpole import CartPoleEnv
from .dribble import DribbleEnv


_F64 = np.dtype(np.float64)
_F32 = struct.Struct("f")  # packing rounds a float to float32 as np.float32 does, 2x faster


class CartPoleLQR:
    """Infinite-horizon discrete LQR for the cart-pole, linearised on the MuJoCo model itself.

    The gain comes from the model's own one-control-step map (central finite differences
    about the upright rest state), so it matches ``cartpole.xml`` exactly; the action is
    ``clip(-K s, -1, 1)`` with s = [x, x_dot, theta, theta_dot]. The cost on x brings the cart
    back to the centre of the track, so it balances indefinitely: from every start in the reset
    range it holds 5,000 steps with |x| well under 0.5 m, and it recovers a pole released at rest
    up to about 0.5 rad (29 degrees) from upright with the cart centred.

    Parameters
    ----------
    q : sequence of 4 floats, default (1, 1, 10, 1)
        Diagonal state cost for [x, x_dot, theta, theta_dot].
    r : float, default 1.0
        Cost of the normalised action (1 = 10 N).
    env : CartPoleEnv, optional
        Env whose model is linearised; a fresh one by default.

    Attributes
    ----------
    K_ : ndarray of shape (1, 4)
        The feedback gain (action = -K_ @ s before clipping).
    A_, B_ : ndarrays of shape (4, 4), (4, 1)
        The discrete-time linear model of one 0.02 s control step.
    """

    def __init__(self, q=(1.0, 1.0, 10.0, 1.0), r: float = 1.0, env: CartPoleEnv | None = None):
        q = np.asarray(q, dtype=np.float64)
        if q.shape != (4,) or not np.all(np.isfinite(q)) or np.any(q < 0):
            raise ValueError(
                f"The 'q' parameter of CartPoleLQR must be 4 finite numbers >= 0. Got {q!r} instead."
            )
        if not np.isfinite(r) or r <= 0:
            raise ValueError(f"The 'r' parameter of CartPoleLQR must be a number > 0. Got {r!r} instead.")
        self.q, self.r = q, float(r)
        env = env if env is not None else CartPoleEnv()
        self.A_, self.B_ = _linearise_cartpole(env)
        self.K_ = _dlqr(self.A_, self.B_, np.diag(q), np.array([[self.r]]))
        self._gain_of, self._gain = None, None  # K_ as 4 floats, for the one-state path

    def __call__(self, obs) -> np.ndarray:
        if type(obs) is np.ndarray and obs.shape == (4,) and obs.dtype is _F64:
            return np.array([self._value(obs)], dtype=np.float32)
        u = -(self.K_ @ np.asarray(obs, dtype=np.float64))
        if u.shape == (1,):  # one state: clip the scalar (np.clip costs 3x the rest; same values)
            v = u.item()
            return np.array([-1.0 if v < -1.0 else 1.0 if v > 1.0 else v], dtype=np.float32)
        return np.clip(u, -1.0, 1.0).astype(np.float32)

    def action_value(self, obs: np.ndarray) -> float:
        """``self(obs)[0]`` as a Python float, for one (4,) float64 state (a simulated teacher
        asks 50 times a simulated second: 0.6 us against 2.6 for the array form).

        The gain's dot product runs in Python floats; it may differ from the matmul in the last
        bit of a float64, never in the float32 action (none of 200,000 random states did).
        """
        if not (type(obs) is np.ndarray and obs.shape == (4,) and obs.dtype is _F64):
            x = np.asarray(obs, dtype=np.float64)
            if x.shape != (4,):
                raise ValueError(
                    f"CartPoleLQR.action_value: one state [x, x_dot, theta, theta_dot] of shape "
                    f"(4,). Got shape {x.shape} instead."
                )
            obs = x
        return self._value(obs)

    def _value(self, obs: np.ndarray) -> float:
        """`action_value` of a checked (4,) float64 state."""
        K = self.K_
        if K is not self._gain_of:
            self._gain_of, self._gain = K, [float(k) for k in np.ravel(K)]
        k0, k1, k2, k3 = self._gain
        x0, x1, x2, x3 = obs.tolist()
        v = -(k0 * x0 + k1 * x1 + k2 * x2 + k3 * x3)
        return _F32.unpack(_F32.pack(-1.0 if v < -1.0 else 1.0 if v > 1.0 else v))[0]


class DribbleController:
    """Walk fast while the ball is away, slow down to push it gently: speed as a function of rho.

    ``v(rho) = v_near`` for rho <= rho_near, ``v_far`` for rho >= rho_far, linear in between;
    the action is ``v / 50 - 1``. The slow push keeps the ball from rolling beyond rho_max
    (a push sends it at ~4-5 x the walking speed); the fast approach earns eq. (8)'s speed term
    and closes gaps. Defaults were chosen by a grid search on the mean reward per step over
    seeds (118.7 mean per step, 99 % of steps within rho_max once the ball is reached, mean
    speed ~60 mm/s) for rho_max = 300 mm; :func:`reference_controller` scales the distances
    for another rho_max.

    Parameters
    ----------
    rho_near, rho_far : float, default 0.15, 0.28
        Distances in metres where the speed ramp starts and ends.
    v_near, v_far : float, default 45, 100
        Speeds in mm/s at and below rho_near, at and above rho_far.
    """

    def __init__(self, rho_near: float = 0.15, rho_far: float = 0.28, v_near: float = 45.0, v_far: float = 100.0):
        if not (0 <= rho_near < rho_far) or not (0 <= v_near <= 100 and 0 <= v_far <= 100):
            raise ValueError(
                "DribbleController needs 0 <= rho_near < rho_far (m) and speeds in [0, 100] mm/s. "
                f"Got rho_near={rho_near!r}, rho_far={rho_far!r}, v_near={v_near!r}, v_far={v_far!r}."
            )
        self.rho_near, self.rho_far = float(rho_near), float(rho_far)
        self.v_near, self.v_far = float(v_near), float(v_far)

    def speed(self, rho: float) -> float:
        """Walking speed in mm/s for a distance rho in metres."""
        w = min(max((rho - self.rho_near) / (self.rho_far - self.rho_near), 0.0), 1.0)
        return self.v_near + w * (self.v_far - self.v_near)

    def __call__(self, obs) -> np.ndarray:
        rho = float(np.asarray(obs, dtype=np.float64).reshape(-1)[0])
        return np.array([self.speed(rho) / 50.0 - 1.0], dtype=np.float32)


def reference_controller(env_or_id) -> Callable[[np.ndarray], np.ndarray]:
    """The reference controller for an env or a Gymnasium id.

    Parameters
    ----------
    env_or_id : gymnasium.Env or str
        A (possibly wrapped) CartPoleEnv / DribbleEnv, or ``"handcoach/CartPole-v0"``,
        ``"handcoach/Dribble-v0"`` (also with the ``"handcoach.sims:"`` prefix).

    Returns
    -------
    callable
        ``obs -> action`` of shape (1,) in normalised action units.
    """
    if isinstance(env_or_id, str):
        env_id = env_or_id.split(":", 1)[-1]
        if env_id == "handcoach/CartPole-v0":
            return CartPoleLQR()
        if env_id == "handcoach/Dribble-v0":
            return DribbleController()
        raise ValueError(
            f"reference_controller: no reference controller for env id {env_or_id!r}; expected "
            "'handcoach/CartPole-v0' or 'handcoach/Dribble-v0'."
        )
    base = env_or_id.unwrapped if isinstance(env_or_id, gym.Env) else None
    if isinstance(base, CartPoleEnv):
        return CartPoleLQR(env=base)
    if isinstance(base, DribbleEnv):
        scale = base.rho_max_mm / 300.0
        return DribbleController(rho_near=0.15 * scale, rho_far=0.28 * scale)
    raise TypeError(
        "reference_controller expects a handcoach CartPoleEnv/DribbleEnv (possibly wrapped) or "
        f"their Gymnasium id. Got {env_or_id!r} instead."
    )


def _linearise_cartpole(env: CartPoleEnv, eps: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of one control step about upright rest, by central differences, in obs order."""
    model = env.model
    data = mujoco.MjData(model)

    def step(state, u):
        mujoco.mj_resetData(model, data)
        data.qpos[:] = state[0], state[2]
        data.qvel[:] = state[1], state[3]
        data.ctrl[0] = u
        mujoco.mj_step(model, data, env._n_substeps)
        return np.array([data.qpos[0], data.qvel[0], data.qpos[1], data.qvel[1]])

    A = np.zeros((4, 4))
    for i in range(4):
        e = np.zeros(4)
        e[i] = eps
        A[:, i] = (step(e, 0.0) - step(-e, 0.0)) / (2 * eps)
    B = ((step(np.zeros(4), eps) - step(np.zeros(4), -eps)) / (2 * eps)).reshape(4, 1)
    return A, B


def _dlqr(A, B, Q, R, iters: int = 10_000, tol: float = 1e-12) -> np.ndarray:
    """Gain of the discrete algebraic Riccati equation, by fixed-point iteration."""
    P = Q.copy()
    for _ in range(iters):
        K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
        P_next = Q + A.T @ P @ (A - B @ K)
        if np.max(np.abs(P_next - P)) <= tol * max(1.0, np.max(np.abs(P))):
            P = P_next
            break
        P = P_next
    return np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
