"""`handcoach simulate`: every learner on both problems, learning, kill + resume, bad input."""
import json
import signal
import subprocess
import sys
import time

import pytest

from handcoach.cli import main


@pytest.mark.parametrize("env", ["cartpole", "dribble"])
@pytest.mark.parametrize("learner", ["coach", "tamer", "actamer", "sarsa"])
def test_every_learner_runs_through_simulate(tmp_path, capsys, env, learner):
    out = tmp_path / "s"
    code = main(["simulate", "--env", env, "--learner", learner, "--subject", "1", "--episodes", "2",
                 "--max-steps", "40", "--seed", "5", "--out", str(out), "--quiet"])
    assert code == 0
    printed = capsys.readouterr().out
    assert "AP " in printed and "EC " in printed
    rows = (out / "episodes.csv").read_text().splitlines()
    assert len(rows) == 3
    meta = json.loads((out / "config.json").read_text())
    assert meta["config"]["learner"] == learner
    if learner == "sarsa":
        assert meta["traits"] is None and meta["config"]["subject"] is None
        assert (out / "events.jsonl").read_text() == ""
    else:
        assert meta["traits"]["reaction_mean"] >= 0.2


def test_coach_on_cartpole_learns_within_a_few_short_episodes(tmp_path):
    # Episodes capped at 500 steps (10 s) keep this short: the simulated teacher's corrections
    # turn a pole that falls within two seconds into one balanced for the whole cap.
    out = tmp_path / "s"
    assert main(["simulate", "--env", "cartpole", "--learner", "coach", "--subject", "5",
                 "--seed", "5", "--episodes", "12", "--max-steps", "500", "--out", str(out),
                 "--quiet"]) == 0
    rows = [line.split(",") for line in (out / "episodes.csv").read_text().splitlines()[1:]]
    steps = [int(r[1]) for r in rows]
    feedbacks = [int(r[3]) for r in rows]
    assert max(steps[:3]) < 150
    assert max(steps[-3:]) == 500
    assert min(feedbacks[:3]) > 0


# The simulate command alone, as `handcoach simulate` runs it, without importing every other
# command's dependencies (the vision stack) in each child process.
_SIMULATE = (
    "import argparse, sys\n"
    "from handcoach.commands import simulate\n"
    "p = argparse.ArgumentParser(); simulate.add_arguments(p)\n"
    "sys.exit(simulate.run(p.parse_args(sys.argv[1:])))\n"
)


def test_killed_session_resumes_to_the_same_episodes_as_an_unbroken_one(tmp_path, capsys):
    # Dribbling: episodes of 300 steps take a good fraction of a second, so the kill lands
    # mid-session.
    args = ["--env", "dribble", "--learner", "coach", "--subject", "2", "--episodes", "8",
            "--max-steps", "300", "--seed", "1", "--quiet"]
    killed = subprocess.Popen([sys.executable, "-c", _SIMULATE, *args, "--out", str(tmp_path / "b")],
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not (tmp_path / "b" / "checkpoints" / "ep-0002.state.json").exists():
        assert killed.poll() is None, killed.stderr.read()
        assert time.monotonic() < deadline
        time.sleep(0.005)
    killed.send_signal(signal.SIGKILL)
    killed.wait()
    done = len((tmp_path / "b" / "episodes.csv").read_text().splitlines()) - 1
    assert 2 <= done < 8
    assert main(["simulate", *args, "--out", str(tmp_path / "a")]) == 0
    assert main(["simulate", "--resume", str(tmp_path / "b"), "--quiet"]) == 0
    for name in ("episodes.csv", "events.jsonl"):
        assert (tmp_path / "b" / name).read_text() == (tmp_path / "a" / name).read_text()


def test_resume_with_other_arguments_is_refused_naming_the_field(tmp_path, capsys):
    out = tmp_path / "s"
    assert main(["simulate", "--env", "dribble", "--learner", "coach", "--episodes", "1",
                 "--max-steps", "20", "--out", str(out), "--quiet"]) == 0
    before = (out / "episodes.csv").read_text()
    assert main(["simulate", "--resume", str(out), "--learner", "tamer", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "handcoach simulate: error:" in err and "learner: folder has 'coach', asked for 'tamer'" in err
    assert (out / "episodes.csv").read_text() == before


def test_bad_arguments_give_one_line_errors(tmp_path, capsys):
    assert main(["simulate", "--subject", "-1", "--out", str(tmp_path / "x")]) == 2
    assert "--subject must be an int >= 0" in capsys.readouterr().err
    assert main(["simulate", "--env", "dribble", "--fail-angle", "12", "--out", str(tmp_path / "x")]) == 2
    assert "--fail-angle applies to cart-pole only" in capsys.readouterr().err
    assert main(["simulate", "--episodes", "2"]) == 2
    assert "give --out DIR" in capsys.readouterr().err
    assert main(["simulate", "--resume", str(tmp_path / "nothing-here")]) == 2
    assert "not a session folder" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["simulate", "--learner", "dqn", "--out", str(tmp_path / "x")])
    assert not (tmp_path / "x").exists()
