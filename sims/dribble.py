"""1-D ball pushing by a walking humanoid, simulated in MuJoCo (``handcoach/Dribble-v0``)."""
from __future__ import annotations

import math
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from ._checks import check_action, check_render_args

_MODEL = Path(__file__).with_suffix(".xml")

CONTROL_PERIOD = 0.2
"""Seconds between speed commands (ref. [18])."""
FIELD_LENGTH = 6.0
"""The episode ends when the robot passes this x, in metres."""
BALL_START = 1.0
"""Initial ball position, metres ahead of the robot at x = 0."""
MAX_DELTA_V = 30.0
"""Largest change of walking speed per control step, mm/s (ref. [18])."""
V_MIN, V_MAX = 20.0, 100.0
"""Walking-speed range in mm/s that the walk engine achieves (ref. [18] clips to it)."""
RHO_OBS_MAX = 3.0
"""Observed distances are clipped to [0, 3] m."""
STEP_DURATION = 0.5
"""Nominal duration of one walking step (one foot's swing), seconds."""
FOOT_HALF_LENGTH = 0.08
"""Half-length of a foot, metres (a push happens when a foot's toe reaches the ball)."""
PUSH_GAIN = 1.5
"""Ball speed after a push / speed of the pushing foot: 1 + e, restitution e = 0.5 (a soft toe)."""
LIFT = 0.02
"""Swing-foot clearance, metres (drawn only)."""


class DribbleEnv(gym.Env):
    """Ball pushing in one dimension by a walking humanoid (the COACH paper's ball dribbling).

    A robot walks down a 6 m field pushing a ball with its feet. It decides only its walking
    speed; its two feet swing in a gait whose phase it does not observe, so the moment and the
    strength of each push are uncertain (the paper's "high level of uncertainty"). Follows
    the 1-D dribbling simulator of the paper's ref. [18]: 0.2 s control period, the robot starts
    at x = 0 with the ball 1 m ahead, ball friction 150 mm/s^2, walking speed changes at most
    30 mm/s per step and is clipped to [20, 100] mm/s (ref. [18] clips it so; the robot never
    stands still), multiplicative walking-speed noise. Where ref. [18] pushes the ball at 10 x
    the robot's speed once it is within 100 mm, here a push happens when the toe of a swinging
    foot reaches the ball, which leaves at 1.5 x the foot's speed (times seeded noise): a
    swinging foot moves at up to pi x the walking speed, so a push sends the ball at about
    3-5 x the walking speed, depending on the phase of the swing at contact.

    ## Action Space
    ``Box(-1, 1, (1,), float32)``: the speed command ``50 * (a + 1)`` mm/s (0..100). The walk
    engine rate-limits it (+-30 mm/s per step), adds speed noise and clips to [20, 100] mm/s.
    Out-of-range actions are clipped and counted (``info["clipped"]``,
    ``info["clipped_steps"]``); NaN, inf or a wrong shape raise ``ValueError``.

    ## Observation Space
    ``Box(0, 3, (1,), float64)``: rho, the distance from the robot (torso) to the ball centre in
    metres, clipped to [0, 3].

    ## Rewards
    Eq. (8) of the paper, with rho in mm (unclipped), v_x the walking speed achieved in the
    step in mm/s and rho_max = 300 mm::

        r = 100 + v_x                        if rho <= rho_max
        r = -100 - (rho - rho_max) + v_x     otherwise

    ``info["reward_terms"]`` holds its parts: ``possession`` (+-100), ``distance``
    (-(rho - rho_max) or 0) and ``speed`` (v_x); they sum to the reward.

    ## Comparing with the paper's Table 1
    The paper's dribbling AP (COACH 104.8, TAMER 96.2, ACTAMER 93.8, SARSA 91.6) is an
    average reward *per step*, not an episode return: eq. (8) pays at most 200 per step and
    crossing 6 m at <= 100 mm/s takes >= 300 steps, so a return is in the tens of thousands;
    and ref. [18]'s code, whose reward this is, logs ``total_reward / steps`` per episode.
    This env's return (Gymnasium's sum of rewards) is ``info["episode_return"]``; the paper's
    unit is ``info["mean_reward_per_step"]`` (both are on every step's info, final at the
    last). The approach to the ball (rho starts at 1,000 mm: about -600 per step for ~7 s)
    pulls the mean down. For scale, over seeds 0-9: the reference controller (~60 mm/s in
    possession) 117 per step (return ~57,000 over ~490 steps), a constant 50 mm/s 70, random
    actions -29; the paper's COACH 104.8, TAMER 96.2 and SARSA 91.6 sit in between.

    ## Starting State
    Robot at x = 0 walking 20 mm/s, ball at rest 1 m ahead, the gait at a random phase.

    ## Episode End
    Terminated when the robot passes x = 6 m. The ball cannot get behind the robot (feet only
    push it forward) nor be lost (it stops within ~1.5 m of a push), so there is no lost-ball
    ending; since the robot walks >= 20 mm/s it crosses within 1,500 steps. ``gym.make``
    adds a 2,000-step ``TimeLimit`` as a safety cap that a valid episode never reaches.

    ## Arguments
    rho_max_mm : float, default 300
        The security distance of eq. (8), mm.
    speed_noise : float, default 0.1
        Walking speed multiplied by ``clip(1 + 0.3 N(0, 1), 1 - s, 1 + s)`` each step (ref. [18]).
    push_noise : float, default 0.2
        Relative standard deviation of the ball's speed after a push.
    gait_noise : float, default 0.2
        Each walking step lasts ``0.5 s * (1 + U(-g, g))``.
    render_mode : {None, "rgb_array"}
    width, height : int, default 480, 320

    ## Version History
    v0: first version.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 5}

    def __init__(
        self,
        rho_max_mm: float = 300.0,
        speed_noise: float = 0.1,
        push_noise: float = 0.2,
        gait_noise: float = 0.2,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 320,
    ):
        for name, value, hi in (
            ("rho_max_mm", rho_max_mm, 3000.0),
            ("speed_noise", speed_noise, 0.9),
            ("push_noise", push_noise, 1.0),
            ("gait_noise", gait_noise, 0.9),
        ):
            if (
                isinstance(value, bool)
                or not isinstance(value, (int, float, np.integer, np.floating))
                or not 0 <= value <= hi
            ):
                raise ValueError(
                    f"The '{name}' parameter of DribbleEnv must be a number in [0, {hi}]. "
                    f"Got {value!r} instead."
                )
        check_render_args("DribbleEnv", self.metadata, render_mode, width, height)
        self.rho_max_mm = float(rho_max_mm)
        self.speed_noise = float(speed_noise)
        self.push_noise = float(push_noise)
        self.gait_noise = float(gait_noise)
        self.render_mode = render_mode
        self.width, self.height = int(width), int(height)

        self.model = mujoco.MjModel.from_xml_path(str(_MODEL))
        self.data = mujoco.MjData(self.model)
        self._h = self.model.opt.timestep
        self._n_substeps = max(1, round(CONTROL_PERIOD / self._h))
        self.dt = self._n_substeps * self._h
        self._ball_radius = float(self.model.geom("ball").size[0])
        self._mocap = {
            name: int(self.model.body(name).mocapid[0]) for name in ("torso", "foot_l", "foot_r")
        }

        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.observation_space = spaces.Box(0.0, RHO_OBS_MAX, shape=(1,), dtype=np.float64)
        self._renderer: mujoco.Renderer | None = None
        self._reset_state()

    def _reset_state(self) -> None:
        self._x = 0.0                    # robot (torso) x, m
        self._v = V_MIN / 1000.0         # walking speed, m/s
        self._feet = [0.0, 0.0]          # feet x, m
        self._swing = 0                  # index of the swinging foot
        self._liftoff = 0.0              # x of the swing foot at lift-off
        self._landing = 0.0              # where the swing foot will land
        self._tau = 0.0                  # time into the current walking step
        self._T = STEP_DURATION
        self._steps = 0
        self._return = 0.0
        self._clipped_steps = 0
        self._pushes = 0

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._reset_state()
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[0] = BALL_START
        rng = self.np_random
        self._swing = int(rng.integers(2))
        self._T = self._draw_step_duration()
        self._tau = float(rng.uniform(0.0, self._T))
        self._plan_step()
        return self._obs(), {"rho_mm": 1000.0 * self._rho(), "speed_mm_s": V_MIN}

    def step(self, action):
        a, clipped = check_action("DribbleEnv", action)
        if clipped:
            self._clipped_steps += 1
        rng = self.np_random
        command = 50.0 * (a + 1.0)                                       # mm/s
        v = 1000.0 * self._v
        v += min(max(command - v, -MAX_DELTA_V), MAX_DELTA_V)            # walk-engine rate limit
        noise = self.speed_noise
        if noise > 0:
            v *= min(max(1.0 + 0.3 * rng.standard_normal(), 1.0 - noise), 1.0 + noise)
        v = min(max(v, V_MIN), V_MAX)
        self._v = v / 1000.0
        pushes = self._walk()

        ball_x = float(self.data.qpos[0])
        rho = ball_x - self._x                                           # = self._rho()
        rho_mm = 1000.0 * rho
        if rho_mm <= self.rho_max_mm:                                    # eq. (8)
            terms = {"possession": 100.0, "distance": 0.0, "speed": v}
        else:
            terms = {"possession": -100.0, "distance": self.rho_max_mm - rho_mm, "speed": v}
        reward = terms["possession"] + terms["distance"] + terms["speed"]
        self._steps += 1
        self._return += reward
        terminated = self._x >= FIELD_LENGTH
        info = {
            "reward_terms": terms,
            "speed_mm_s": v,
            "command_mm_s": command,
            "rho_mm": rho_mm,
            "pushes": pushes,
            "robot_x_m": self._x,
            "ball_x_m": ball_x,
            "clipped": clipped,
            "clipped_steps": self._clipped_steps,
            "episode_return": self._return,
            "mean_reward_per_step": self._return / self._steps,
        }
        return np.array((min(max(rho, 0.0), RHO_OBS_MAX),)), reward, terminated, False, info

    def _walk(self) -> int:
        """Advance the gait and the ball by one control period; return the number of pushes."""
        # The hot loop of the env (20 substeps a step): the gait state lives in locals and is
        # written back before anything that reads it (_plan_step) and at the end; the arithmetic
        # is the same, operation for operation.
        model, data, h, v = self.model, self.data, self._h, self._v
        qpos, qvel = data.qpos, data.qvel
        r = self._ball_radius
        feet = self._feet
        cos, sin, pi, mj_step = math.cos, math.sin, math.pi, mujoco.mj_step
        x, tau, T = self._x, self._tau, self._T
        swing, liftoff, landing = self._swing, self._liftoff, self._landing
        pushes = 0
        for _ in range(self._n_substeps):
            x += v * h
            tau += h
            if tau >= T:                                                 # swing foot lands
                feet[swing] = landing
                tau -= T
                self._x, self._tau = x, tau
                T = self._T = self._draw_step_duration()
                swing = self._swing = 1 - swing
                self._plan_step()
                liftoff, landing = self._liftoff, self._landing
            # The swing foot follows a cosine profile from lift-off to the landing point planned
            # at lift-off (walk engines plan a step when it starts; a new speed shows from the
            # next step on).
            s = tau / T
            stride = landing - liftoff
            foot = liftoff + stride * 0.5 * (1.0 - cos(pi * s))
            foot_speed = stride * 0.5 * pi / T * sin(pi * s)
            feet[swing] = foot
            mj_step(model, data)
            toe = foot + FOOT_HALF_LENGTH
            if qpos[0] - r <= toe and foot_speed > qvel[0]:
                kick = PUSH_GAIN * foot_speed
                if self.push_noise > 0:
                    kick *= 1.0 + self.push_noise * self.np_random.standard_normal()
                qvel[0] = max(kick, foot_speed)
                qpos[0] = toe + r
                pushes += 1
        self._x, self._tau, self._T, self._swing = x, tau, T, swing
        self._pushes += pushes
        return pushes

    def _plan_step(self) -> None:
        """Plan the swing foot's landing: half a step length ahead of the torso at touch-down."""
        self._liftoff = self._feet[self._swing]
        self._landing = self._x + self._v * (self._T - self._tau) + 0.5 * self._v * self._T

    def _draw_step_duration(self) -> float:
        g = self.gait_noise
        return STEP_DURATION * (1.0 + (self.np_random.uniform(-g, g) if g > 0 else 0.0))

    def _rho(self) -> float:
        return float(self.data.qpos[0]) - self._x

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, self.height, self.width)
        mocap = self.data.mocap_pos
        mocap[self._mocap["torso"], 0] = self._x
        s = self._tau / self._T
        for i, name in enumerate(("foot_l", "foot_r")):
            mocap[self._mocap[name], 0] = self._feet[i]
            mocap[self._mocap[name], 2] = LIFT * math.sin(math.pi * s) if i == self._swing else 0.0
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)  # the tracking camera rides on a mocap body
        self._renderer.update_scene(self.data, camera="side")
        return self._renderer.render()

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def _obs(self) -> np.ndarray:
        return np.array((min(max(self._rho(), 0.0), RHO_OBS_MAX),))
