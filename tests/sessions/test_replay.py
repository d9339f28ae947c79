"""handcoach replay: the same feedback at the same steps reproduces a session, or says where not."""
import json

import pytest

from handcoach.cli import main
from handcoach.learning.replay import read_events, replay_session
from handcoach.learning.session import Session, SessionConfig


@pytest.fixture(scope="module")
def simulated_session(tmp_path_factory):
    folder = tmp_path_factory.mktemp("sim") / "s"
    cfg = SessionConfig(env="cartpole", learner="coach", subject=0, episodes=3, max_steps=120)
    Session(cfg, folder).run(progress=False)
    return folder


def test_replaying_a_simulated_session_reproduces_its_episodes_and_weights(simulated_session, tmp_path):
    report = replay_session(simulated_session, tmp_path / "r", progress=False)
    assert report.ok, report.diffs
    assert report.episodes == 3 and report.events > 0
    assert (tmp_path / "r" / "episodes.csv").read_text() == (simulated_session / "episodes.csv").read_text()
    assert (tmp_path / "r" / "events.jsonl").read_text() == (simulated_session / "events.jsonl").read_text()


def test_replay_command_reports_success_with_status_0(simulated_session, capsys):
    assert main(["replay", str(simulated_session), "--quiet"]) == 0
    assert "reproduced exactly" in capsys.readouterr().out


def test_a_tampered_log_fails_the_replay_with_the_differences_listed(simulated_session, tmp_path, capsys):
    import shutil

    bad = tmp_path / "bad"
    shutil.copytree(simulated_session, bad)
    lines = (bad / "events.jsonl").read_text().splitlines()
    kept = [ln for ln in lines if json.loads(ln)["episode"] != 2]   # episode 2 taught nothing
    (bad / "events.jsonl").write_text("\n".join(kept) + "\n")
    assert main(["replay", str(bad), "--quiet"]) == 1
    out = capsys.readouterr().out
    assert "does NOT reproduce" in out and "episode 2, feedbacks: recorded" in out


def test_events_of_an_unfinished_episode_are_not_replayed(simulated_session, tmp_path):
    events = read_events(simulated_session / "events.jsonl", episodes=2)
    assert sorted(events) == [1, 2]
    all_events = read_events(simulated_session / "events.jsonl")
    assert sum(len(v) for s in all_events.values() for v in s.values()) == sum(
        int(ln.split(",")[3]) for ln in (simulated_session / "episodes.csv").read_text().splitlines()[1:])


def test_replay_of_a_folder_that_is_not_a_session_is_a_clear_error(tmp_path, capsys):
    assert main(["replay", str(tmp_path)]) == 2
    assert "not a session folder" in capsys.readouterr().err
    assert main(["replay", str(tmp_path / "missing")]) == 2
    assert "no such session folder" in capsys.readouterr().err


def test_a_broken_event_line_names_the_file_and_line(tmp_path):
    p = tmp_path / "events.jsonl"
    p.write_text('{"episode": 1, "step": 0, "t": 0.0, "kind": "correction", "value": 1}\n'
                 '{"episode": 1, "step": 1, "t": 0.02, "kind": "nudge", "value": 1}\n')
    with pytest.raises(ValueError, match=r"events\.jsonl, line 2"):
        read_events(p)
