"""rollout(), `handcoach rollout` and `handcoach demo`."""
import cv2
import pytest

from handcoach.cli import main
from handcoach.sims import make_env, make_policy, rollout


def test_rollout_reseeds_each_episode_so_episodes_rerun_alone():
    env = make_env("dribble")
    three = rollout(env, make_policy("random", env, seed=5), episodes=3, seed=10)
    again = rollout(env, make_policy("random", env, seed=5), episodes=1, seed=10)
    assert [r.seed for r in three] == [10, 11, 12]
    assert three[0] == again[0]


def test_cli_rollout_prints_one_line_per_episode_and_a_summary(capsys):
    assert main(["rollout", "--env", "cartpole", "--policy", "zero", "--episodes", "2", "--seed", "1"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("episode 1: steps ") and ", return " in lines[0]
    assert lines[1].startswith("episode 2: steps ")
    assert lines[2].startswith("cartpole, zero policy, 2 episode(s) from seed 1: mean steps ")


def test_cli_rollout_reference_cartpole_reaches_the_cap(capsys):
    assert main(["rollout", "--env", "cartpole", "--max-steps", "300"]) == 0
    assert capsys.readouterr().out.splitlines()[0] == "episode 1: steps 300, return 300.0"


@pytest.mark.parametrize("argv, message", [
    (["--env", "pendulum"], "--env must be one of ['cartpole', 'dribble']"),
    (["--env", "cartpole", "--policy", "lqr"], "--policy must be one of"),
    (["--env", "cartpole", "--episodes", "0"], "--episodes must be >= 1"),
    (["--env", "cartpole", "--video", "out.gif"], "unsupported video extension"),
])
def test_cli_rollout_errors_are_one_clear_line(capsys, argv, message):
    assert main(["rollout", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("handcoach rollout: error: ") and message in err


@pytest.mark.parametrize("suffix", [".mp4", ".mkv"])
def test_cli_rollout_writes_a_video_of_every_step(tmp_path, suffix):
    path = tmp_path / f"dribble{suffix}"
    assert main(["rollout", "--env", "dribble", "--max-steps", "6", "--video", str(path)]) == 0
    cap = cv2.VideoCapture(str(path))
    frames = 0
    while cap.read()[0]:
        frames += 1
    assert frames == 7                                 # the reset frame and six steps


def test_demo_first_stage_rolls_out_both_reference_controllers(capsys):
    # The whole demo (render, train, teach) is tested with the teaching sessions; its first
    # stage is the reference rollouts, which belong here.
    from handcoach.commands.demo import demo_reference_controllers

    results = demo_reference_controllers(seed=0)
    assert [r.steps for r in results][0] == 5000
    out = capsys.readouterr().out
    assert "cart-pole, LQR: 5000 steps, return 5000.0" in out
    assert "ball dribbling" in out and "mean reward per step" in out
