"""Dribble-v0: ref. [18]'s walking rules, eq. (8), the push, episode end, rendering."""
import gymnasium as gym
import numpy as np
import pytest

from handcoach.sims import DribbleEnv


def quiet_env(**kwargs):
    return DribbleEnv(speed_noise=0.0, push_noise=0.0, gait_noise=0.0, **kwargs)


def test_starts_with_robot_at_zero_ball_one_metre_ahead_at_20_mm_s():
    env = DribbleEnv()
    obs, info = env.reset(seed=3)
    assert obs.shape == (1,) and obs.dtype == np.float64
    assert obs[0] == pytest.approx(1.0)
    assert info["speed_mm_s"] == 20.0
    assert env.dt == pytest.approx(0.2)


def test_first_step_reward_is_eq_8_by_hand():
    # Command 0 mm/s from 20 mm/s: the speed floor keeps 20 mm/s, the robot walks 4 mm, the
    # ball (1 m ahead) is untouched: rho = 996 mm > 300, r = -100 - (996 - 300) + 20 = -776.
    env = quiet_env()
    env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(np.array([-1.0], dtype=np.float32))
    assert info["speed_mm_s"] == 20.0
    assert info["rho_mm"] == pytest.approx(996.0)
    assert reward == pytest.approx(-776.0)
    assert info["reward_terms"] == pytest.approx({"possession": -100.0, "distance": -696.0, "speed": 20.0})
    assert obs[0] == pytest.approx(0.996)


def test_speed_changes_at_most_30_mm_s_per_step():
    env = quiet_env()
    env.reset(seed=0)
    speeds = [env.step(np.array([1.0], dtype=np.float32))[4]["speed_mm_s"] for _ in range(4)]
    assert speeds == pytest.approx([50.0, 80.0, 100.0, 100.0])
    speeds = [env.step(np.array([-1.0], dtype=np.float32))[4]["speed_mm_s"] for _ in range(4)]
    assert speeds == pytest.approx([70.0, 40.0, 20.0, 20.0])   # and never below 20


def test_reward_is_the_sum_of_its_terms_and_follows_eq_8():
    env = gym.make("handcoach/Dribble-v0")
    env.reset(seed=1)
    rng = np.random.default_rng(0)
    total, steps, inside = 0.0, 0, 0
    while True:
        _, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, 1).astype(np.float32))
        terms, rho, v = info["reward_terms"], info["rho_mm"], info["speed_mm_s"]
        expected = 100 + v if rho <= 300 else -100 - (rho - 300) + v
        assert reward == pytest.approx(expected) == pytest.approx(sum(terms.values()))
        total += reward
        steps += 1
        inside += rho <= 300
        if terminated or truncated:
            break
    assert terminated and not truncated
    assert info["episode_return"] == pytest.approx(total)
    assert info["mean_reward_per_step"] == pytest.approx(total / steps)
    assert inside > 0


def test_a_foot_pushes_the_ball_forward_and_friction_stops_it():
    env = quiet_env()
    env.reset(seed=0)
    ball = []
    pushes = 0
    for _ in range(120):                              # walk at 60 mm/s for 24 s
        _, _, _, _, info = env.step(np.array([0.2], dtype=np.float32))
        ball.append(info["ball_x_m"])
        pushes += info["pushes"]
    assert pushes > 0
    assert ball[0] == 1.0 and ball[-1] > 1.5          # pushed down the field
    assert np.all(np.diff(ball) >= -1e-9)              # never backwards (beyond solver creep)
    assert info["rho_mm"] > 0                         # the ball stays ahead of the robot


def test_episode_ends_when_the_robot_crosses_the_6_m_field():
    env = gym.make("handcoach/Dribble-v0")
    env.reset(seed=0)
    steps = 0
    while True:
        _, _, terminated, truncated, info = env.step(np.array([1.0], dtype=np.float32))
        steps += 1
        if terminated or truncated:
            break
    assert terminated and info["robot_x_m"] >= 6.0
    assert 6.0 / 0.1 / 0.2 <= steps < 6.0 / 0.08 / 0.2   # ~100 mm/s (speed noise 10 %)
    assert env.spec.max_episode_steps == 2000


def test_observation_is_clipped_to_three_metres():
    env = quiet_env()
    env.reset(seed=0)
    env.data.qpos[0] = 5.0                            # ball far down the field
    obs, _, _, _, info = env.step(np.array([-1.0], dtype=np.float32))
    assert obs[0] == 3.0 and info["rho_mm"] > 3000


@pytest.mark.parametrize("name", ["rho_max_mm", "speed_noise", "push_noise", "gait_noise"])
def test_bad_parameters_are_rejected_with_their_name(name):
    with pytest.raises(ValueError, match=name):
        DribbleEnv(**{name: -1.0})


def test_render_shows_the_orange_ball_on_green_grass():
    env = DribbleEnv(render_mode="rgb_array", width=240, height=160)
    env.reset(seed=0)
    for _ in range(40):
        env.step(np.array([1.0], dtype=np.float32))
    frame = env.render()
    env.close()
    assert frame.shape == (160, 240, 3) and frame.dtype == np.uint8
    r, g, b = (frame[..., i].astype(int) for i in range(3))
    assert np.count_nonzero((g > r + 40) & (g > b + 40)) > frame.shape[0] * frame.shape[1] // 4
    assert np.count_nonzero((r > 200) & (g > 80) & (g < 170) & (b < 60)) > 10
