"""Cart-pole balancing with a continuous force, simulated in MuJoCo (``handcoach/CartPole-v0``)."""
from __future__ import annotations

import math
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from ._checks import check_action, check_render_args, check_state

_MODEL = Path(__file__).with_suffix(".xml")

CONTROL_PERIOD = 0.02
"""Seconds between actions (Gymnasium's CartPole-v1 tau)."""
X_THRESHOLD = 2.4
"""The cart fails beyond this distance from the track centre, in metres."""
MAX_FORCE = 10.0
"""Newtons for action +1 (the actuator gear in cartpole.xml)."""

_mj_step = mujoco.mj_step  # bound once: step() runs hundreds of thousands of times a session
# mj_step(m, d) without its nstep argument when one step will do: the binding's overload with
# nstep costs ~2 us more a call (~15 % of the RK4 step itself).


class CartPoleEnv(gym.Env):
    """Cart-pole balancing with a continuous force, simulated in MuJoCo.

    The classic task of Barto, Sutton & Anderson (1983) with Gymnasium CartPole-v1's
    constants: cart 1.0 kg on a frictionless track, pole 0.1 kg with half-length 0.5 m,
    g = 9.8 m/s^2, a 0.02 s control period. The physics lives in ``cartpole.xml``; its
    trajectories agree with the textbook equations (integrated by RK4 at 1 ms) to better than
    1e-5 over 1 s of varying force.

    ## Action Space
    ``Box(-1, 1, (1,), float32)``: the force on the cart, normalised; the cart is pushed with
    ``10 N * a`` (positive pushes towards +x). Values outside [-1, 1] are clipped and counted
    (``info["clipped"]``, ``info["clipped_steps"]``); NaN, inf or a wrong shape raise
    ``ValueError``.

    ## Observation Space
    ``Box((4,), float64)``: ``[x, x_dot, theta, theta_dot]`` (Gymnasium CartPole-v1's order):
    cart position (m) and velocity (m/s), pole angle from upright (rad, positive when the pole
    leans towards +x) and its angular velocity (rad/s).

    ## Rewards
    +1 for every step, the terminating one included, so an episode's return is the number of
    steps the pole was balanced (as the COACH paper's Table 1 counts it).

    ## Starting State
    Every state variable uniform in [-0.05, 0.05]. ``reset(options={"state": [x, x_dot,
    theta, theta_dot]})`` starts from a given state instead.

    ## Episode End
    Terminated when ``|x| > 2.4`` m or ``|theta|`` exceeds the failure angle. Truncated at
    5,000 steps (the paper's optimum) by the ``TimeLimit`` that ``gym.make`` adds.

    The failure angle is the ``fail_angle_deg`` argument. The paper does not state it; its
    authors' public COACH cart-pole (COACH-gym) fails at 40 degrees, the default here;
    ``gym.make("handcoach/CartPole-v0", fail_angle_deg=12)`` gives Gymnasium's classic task.
    The angle decides whether the paper's episodes-to-convergence are reachable.

    ## Arguments
    fail_angle_deg : float, default 40.0
        Failure angle in degrees, in (0, 180).
    render_mode : {None, "rgb_array"}
        ``"rgb_array"`` renders offscreen (``MUJOCO_GL=egl`` without a display).
    width, height : int, default 480, 320
        Size of rendered frames in pixels (at most 640 x 480, the model's offscreen buffer).

    ## Version History
    v0: first version.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(
        self,
        fail_angle_deg: float = 40.0,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 320,
    ):
        if (
            isinstance(fail_angle_deg, bool)
            or not isinstance(fail_angle_deg, (int, float, np.integer, np.floating))
            or not 0 < fail_angle_deg < 180
        ):
            raise ValueError(
                "The 'fail_angle_deg' parameter of CartPoleEnv must be a number in (0, 180) "
                f"degrees. Got {fail_angle_deg!r} instead."
            )
        check_render_args("CartPoleEnv", self.metadata, render_mode, width, height)
        self.fail_angle_deg = float(fail_angle_deg)
        self.render_mode = render_mode
        self.width, self.height = int(width), int(height)

        self.model = mujoco.MjModel.from_xml_path(str(_MODEL))
        self.data = mujoco.MjData(self.model)
        self._n_substeps = max(1, round(CONTROL_PERIOD / self.model.opt.timestep))
        self.dt = self._n_substeps * self.model.opt.timestep
        self._fail_angle = math.radians(self.fail_angle_deg)

        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        # Finite bounds a balancing episode never reaches (velocities: 10 N on 1.1 kg
        # across a 4.8 m track gives < 10 m/s; a falling pole < 10 rad/s).
        high = np.array([2 * X_THRESHOLD, 20.0, 2 * self._fail_angle, 40.0])
        self.observation_space = spaces.Box(-high, high, dtype=np.float64)

        self._renderer: mujoco.Renderer | None = None
        self._clipped_steps = 0
        self._views_of = None  # the MjData that _ctrl, _qpos, _qvel view (bound at the first step)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if options and options.get("state") is not None:
            state = check_state("CartPoleEnv", options["state"], 4)
        else:
            state = self.np_random.uniform(-0.05, 0.05, size=4)
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = state[0], state[2]
        self.data.qvel[:] = state[1], state[3]
        mujoco.mj_forward(self.model, self.data)
        self._clipped_steps = 0
        return self._obs(), {"clipped_steps": 0, "fail_angle_deg": self.fail_angle_deg}

    def step(self, action):
        u, clipped = check_action("CartPoleEnv", action)
        if clipped:
            self._clipped_steps += 1
        data = self.data
        if data is not self._views_of:  # views of ctrl/qpos/qvel: cheaper than the properties
            self._views_of, self._ctrl, self._qpos, self._qvel = data, data.ctrl, data.qpos, data.qvel
        self._ctrl[0] = u
        if self._n_substeps == 1:
            _mj_step(self.model, data)
        else:
            _mj_step(self.model, data, self._n_substeps)
        x, theta = self._qpos.tolist()
        x_dot, theta_dot = self._qvel.tolist()
        terminated = x < -X_THRESHOLD or x > X_THRESHOLD or abs(theta) > self._fail_angle
        info = {"clipped": clipped, "clipped_steps": self._clipped_steps, "force_n": MAX_FORCE * u}
        return np.array((x, x_dot, theta, theta_dot)), 1.0, terminated, False, info

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, self.height, self.width)
        self._renderer.update_scene(self.data, camera="side")
        return self._renderer.render()

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def _obs(self) -> np.ndarray:
        x, theta = self.data.qpos.tolist()
        x_dot, theta_dot = self.data.qvel.tolist()
        return np.array((x, x_dot, theta, theta_dot))
