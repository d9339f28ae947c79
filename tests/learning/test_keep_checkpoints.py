"""Keeping fewer checkpoints: which learner files stay, crash safety, resume, replay, Table 1.

Short cart-pole sessions (7 episodes of at most 40 steps, ~0.1 s each once warm) with the real
learners, so the learners' own save/load and random state are what is pinned.
"""
from __future__ import annotations

import dataclasses
import json
import pathlib
from pathlib import Path

import numpy as np
import pytest

from handcoach.cli import main
from handcoach.commands.experiment import keep_checkpoints as parse_keep
from handcoach.learning import session_io
from handcoach.learning.experiments import KEEP_CHECKPOINTS, plan_table1, run_sessions, session_status
from handcoach.learning.replay import replay_session
from handcoach.learning.session import Session, SessionConfig, SessionResumeError, load_session_config
from handcoach.learning.table1 import collect_records

SARSA = SessionConfig(env="cartpole", learner="sarsa", subject=None, seed=2, episodes=7, max_steps=40,
                      plot_every=0, keep_checkpoints=3)
COACH = dataclasses.replace(SARSA, learner="coach", subject=0)


def learner_episodes(folder: Path, suffix: str = ".npz") -> list[int]:
    """Episodes whose learner file ``ep-NNNN<suffix>`` is in the folder's checkpoints."""
    return sorted(int(p.name[3:7]) for p in (folder / "checkpoints").glob(f"ep-????{suffix}"))


def state_episodes(folder: Path) -> list[int]:
    return sorted(int(p.name[3:7]) for p in (folder / "checkpoints").glob("ep-????.state.json"))


def arrays(folder: Path, episode: int) -> dict[str, np.ndarray]:
    with np.load(folder / "checkpoints" / f"ep-{episode:04d}.npz", allow_pickle=False) as data:
        return {k: np.array(data[k]) for k in data.files}


def assert_same_session(a: Path, b: Path, last: int = 7) -> None:
    """The same rows, events, kept learner files, and last checkpoint (arrays and state)."""
    for name in ("episodes.csv", "events.jsonl"):
        assert (a / name).read_text() == (b / name).read_text(), name
    assert learner_episodes(a) == learner_episodes(b)
    assert learner_episodes(a, ".json") == learner_episodes(b, ".json")
    x, y = arrays(a, last), arrays(b, last)
    assert x.keys() == y.keys() and all(np.array_equal(x[k], y[k]) for k in x)
    meta = [json.loads((f / "checkpoints" / f"ep-{last:04d}.json").read_text()) for f in (a, b)]
    assert meta[0]["state"] == meta[1]["state"]  # the learner's random state too


@pytest.mark.parametrize("durable", [True, False])
def test_every_third_keeps_the_learner_files_of_episodes_3_6_and_the_last_of_7(tmp_path, durable):
    Session(SARSA, tmp_path / "s", durable=durable).run(progress=False)
    assert learner_episodes(tmp_path / "s") == [3, 6, 7]
    assert learner_episodes(tmp_path / "s", ".json") == [3, 6, 7]
    assert state_episodes(tmp_path / "s") == list(range(1, 8))  # read per episode: all kept


def test_the_default_keeps_every_episodes_learner_files(tmp_path):
    cfg = dataclasses.replace(SARSA, keep_checkpoints=0)
    assert SessionConfig().keep_checkpoints == 0
    assert SessionConfig(keep_checkpoints=None).keep_checkpoints == 0
    Session(cfg, tmp_path / "s").run(progress=False)
    assert learner_episodes(tmp_path / "s") == list(range(1, 8))


def test_a_pruned_session_stopped_and_resumed_equals_an_unbroken_unpruned_one(tmp_path):
    Session(dataclasses.replace(SARSA, keep_checkpoints=0), tmp_path / "all").run(progress=False)
    for _ in range(3):  # 2 + 2 + 3 episodes, each part resuming from the last checkpoint
        Session(SARSA, tmp_path / "parts").run(resume=(tmp_path / "parts").exists(), progress=False,
                                               stop_after=3 if _ == 2 else 2)
    assert (tmp_path / "parts" / "episodes.csv").read_text() == (tmp_path / "all" / "episodes.csv").read_text()
    x, y = arrays(tmp_path / "parts", 7), arrays(tmp_path / "all", 7)
    assert x.keys() == y.keys() and all(np.array_equal(x[k], y[k]) for k in x)
    assert learner_episodes(tmp_path / "parts") == [3, 6, 7]


class Crash(RuntimeError):
    pass


def _crash_before_state_file(monkeypatch, folder):
    real = session_io._write_atomic

    def write(path, text, sync=True):
        if Path(path).name == "ep-0005.state.json":
            raise Crash("simulated crash")
        real(path, text, sync)

    monkeypatch.setattr(session_io, "_write_atomic", write)


def _crash_before_row(monkeypatch, folder):
    appends = []

    def fake_open(file, mode="r", *args, **kwargs):
        if Path(file).name == "episodes.csv" and mode == "a":
            appends.append(file)
            if len(appends) == 5:
                raise Crash("simulated crash")
        return open(file, mode, *args, **kwargs)

    monkeypatch.setattr(session_io, "open", fake_open, raising=False)


def _crash_at_unlink(n):
    """Crash at the n-th deletion of a learner file (5: before episode 4's; 6: between its two)."""

    def patch(monkeypatch, folder):
        real = pathlib.Path.unlink
        calls = []

        def unlink(self, missing_ok=False):
            if self.parent.name == "checkpoints":
                calls.append(self.name)
                if len(calls) == n:
                    raise Crash("simulated crash")
            real(self, missing_ok=missing_ok)

        monkeypatch.setattr(pathlib.Path, "unlink", unlink)

    return patch


@pytest.mark.parametrize("crash", [_crash_before_state_file, _crash_before_row, _crash_at_unlink(5),
                                   _crash_at_unlink(6)],
                         ids=["before-state-file", "before-row", "before-pruning", "mid-pruning"])
def test_a_crash_anywhere_in_episode_5s_checkpointing_leaves_a_resumable_folder(tmp_path, monkeypatch, crash):
    Session(SARSA, tmp_path / "unbroken").run(progress=False)
    folder = tmp_path / "crashed"
    with monkeypatch.context() as m:
        crash(m, folder)
        with pytest.raises(Crash):
            Session(SARSA, folder).run(progress=False)
    done = len((folder / "episodes.csv").read_text().splitlines()) - 1
    assert done in (4, 5)
    assert session_io.SessionFolder(folder).has_learner(done)  # the last episode's learner is whole
    Session(SARSA, folder).run(resume=True, progress=False)
    assert_same_session(folder, tmp_path / "unbroken")


def test_a_pruning_folder_whose_newest_learner_files_are_lost_resumes_from_the_last_kept(tmp_path):
    # What a machine crash of an unsynced (experiment) session could leave: the row, not the weights.
    Session(SARSA, tmp_path / "unbroken").run(progress=False)
    folder = tmp_path / "s"
    Session(SARSA, folder).run(progress=False, stop_after=5)
    (folder / "checkpoints" / "ep-0005.npz").unlink()
    Session(SARSA, folder).run(resume=True, progress=False)  # from episode 3, the last kept
    assert_same_session(folder, tmp_path / "unbroken")


def test_a_folder_keeping_all_with_a_lost_checkpoint_is_still_an_error_naming_it(tmp_path):
    cfg = dataclasses.replace(SARSA, keep_checkpoints=0)
    folder = tmp_path / "s"
    Session(cfg, folder).run(progress=False, stop_after=3)
    (folder / "checkpoints" / "ep-0003.npz").unlink()
    with pytest.raises(SessionResumeError, match="ep-0003.npz"):
        Session(cfg, folder).run(resume=True, progress=False)
    assert learner_episodes(folder, ".json") == [1, 2, 3]  # nothing deleted


def test_a_resume_may_change_the_setting_and_prunes_what_came_before(tmp_path):
    Session(SARSA, tmp_path / "unbroken").run(progress=False)
    folder = tmp_path / "s"
    Session(dataclasses.replace(SARSA, keep_checkpoints=0), folder).run(progress=False, stop_after=5)
    assert learner_episodes(folder) == [1, 2, 3, 4, 5]
    Session(SARSA, folder).run(resume=True, progress=False)
    assert_same_session(folder, tmp_path / "unbroken")
    assert load_session_config(folder).keep_checkpoints == 3


def test_an_old_config_without_the_field_loads_resumes_and_keeps_every_checkpoint(tmp_path):
    cfg = dataclasses.replace(SARSA, keep_checkpoints=0)
    folder = tmp_path / "old"
    Session(cfg, folder).run(progress=False, stop_after=3)
    meta = json.loads((folder / "config.json").read_text())
    del meta["config"]["keep_checkpoints"]  # as written before the field existed
    (folder / "config.json").write_text(json.dumps(meta, indent=1) + "\n")
    assert load_session_config(folder) == cfg
    Session(cfg, folder).run(resume=True, progress=False)
    assert learner_episodes(folder) == list(range(1, 8))
    assert "keep_checkpoints" not in json.loads((folder / "config.json").read_text())["config"]
    # An experiment planned with pruning takes the old folder as its finished session.
    assert session_status(folder, dataclasses.replace(cfg, keep_checkpoints=KEEP_CHECKPOINTS)) == "done"


def test_replay_of_a_pruned_session_is_exact_and_still_compares_the_last_weights(tmp_path):
    folder = tmp_path / "s"
    Session(COACH, folder).run(progress=False)
    assert learner_episodes(folder) == [3, 6, 7]
    report = replay_session(folder, tmp_path / "r", progress=False)
    assert report.ok, report.diffs
    assert learner_episodes(tmp_path / "r") == [3, 6, 7]
    tampered = arrays(folder, 7)
    key = sorted(tampered)[0]
    tampered[key] = tampered[key] + 1.0
    np.savez(folder / "checkpoints" / "ep-0007.npz", **tampered)
    report = replay_session(folder, tmp_path / "r2", progress=False)
    assert any(d == f"checkpoint ep-0007.npz: array {key!r} differs" for d in report.diffs), report.diffs


def test_table1_sums_the_wall_time_of_every_episode_of_a_pruned_session(tmp_path):
    plan = plan_table1("tiny", columns=["cartpole-keyboard"], learners=["sarsa"], keep_checkpoints=2)
    assert [s.config.keep_checkpoints for s in plan] == [2]
    run_sessions(plan, tmp_path, progress=False)
    folder = tmp_path / "sessions" / plan[0].key
    assert learner_episodes(folder) == [2, 3]
    (record,) = collect_records(plan, tmp_path)
    walls = [json.loads((folder / "checkpoints" / f"ep-{e:04d}.state.json").read_text())["wall_s"]
             for e in (1, 2, 3)]
    assert record.wall_s == pytest.approx(sum(walls)) and all(w > 0 for w in walls)


def test_experiments_keep_every_10th_by_default_and_0_keeps_all():
    assert KEEP_CHECKPOINTS == 10
    assert {s.config.keep_checkpoints for s in plan_table1("quick")} == {10}
    assert {s.config.keep_checkpoints for s in plan_table1("tiny", keep_checkpoints=0)} == {0}


@pytest.mark.parametrize("bad", [-1, 2.5, "3", True])
def test_keep_checkpoints_is_validated_naming_the_field_and_value(bad):
    with pytest.raises(ValueError, match=rf"The 'keep_checkpoints' field of SessionConfig must be an int >= 0.*Got {bad!r} instead"):
        SessionConfig(keep_checkpoints=bad)
    with pytest.raises(ValueError, match=rf"The 'keep_checkpoints' parameter must be an int >= 0.*Got {bad!r} instead"):
        plan_table1("tiny", keep_checkpoints=bad)


def test_experiment_flag_takes_all_or_a_count_and_refuses_anything_else(tmp_path, capsys):
    assert (parse_keep(None), parse_keep("all"), parse_keep("ALL"), parse_keep("0"), parse_keep("25")) == \
        (KEEP_CHECKPOINTS, 0, 0, 0, 25)
    for bad in ("-3", "ten", "2.5"):
        code = main(["experiment", "table1", "--design", "tiny", "--out", str(tmp_path / "t1"),
                     "--keep-checkpoints", bad])
        assert code == 2
        err = capsys.readouterr().err
        assert f"handcoach experiment: error: --keep-checkpoints must be 'all' or an int >= 0" in err
        assert f"Got {bad!r} instead." in err
    assert not (tmp_path / "t1").exists()  # refused before anything ran
