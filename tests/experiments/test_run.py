"""Running an experiment: resumable, the same table by joblib, in-process or on Dask, camera stand-in."""
import json
import shutil
import textwrap

import pytest

from handcoach.learning.experiments import (
    ChannelSpec,
    ExperimentError,
    design_file,
    DESIGNS,
    plan_table1,
    run_sessions,
    session_status,
)
from handcoach.learning.table1 import run_table1, write_table1

# Two columns of the tiny design, COACH and SARSA only: 3 sessions of a few 60-step episodes.
COLUMNS = ["dribble", "cartpole-keyboard"]
LEARNERS = ["coach", "sarsa"]


def tiny_plan(columns=COLUMNS, learners=LEARNERS):
    return plan_table1("tiny", columns=columns, learners=learners)


@pytest.fixture(scope="module")
def inline_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("inline")
    plan = tiny_plan()
    info = run_sessions(plan, out, workers=1, progress=False)
    write_table1(out, plan)
    return out, plan, info


def test_every_planned_session_gets_a_finished_folder(inline_run):
    out, plan, info = inline_run
    assert info["ran"] == len(plan) == 4 and info["kept"] == 0
    for s in plan:
        folder = out / "sessions" / s.key
        assert session_status(folder, s.config) == "done"
        rows = (folder / "episodes.csv").read_text().splitlines()
        assert len(rows) == 1 + s.config.episodes


def test_a_rerun_keeps_finished_sessions_and_runs_only_the_rest(inline_run, tmp_path):
    out, plan, _ = inline_run
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    # One session never started, one killed after its first episode (no summary.json yet).
    shutil.rmtree(copy / "sessions" / plan[0].key)
    killed = copy / "sessions" / plan[1].key
    (killed / "summary.json").unlink()
    lines = (killed / "episodes.csv").read_text().splitlines(keepends=True)
    (killed / "episodes.csv").write_text("".join(lines[:2]))
    for state in sorted((killed / "checkpoints").glob("ep-*.state.json"))[1:]:
        state.unlink()
    assert session_status(killed, plan[1].config) == "partial"
    info = run_sessions(plan, copy, workers=1, progress=False)
    assert (info["ran"], info["kept"]) == (2, 2)
    # Resumed and rerun sessions end exactly as the unbroken ones.
    for s in plan[:2]:
        assert (copy / "sessions" / s.key / "episodes.csv").read_text() == \
            (out / "sessions" / s.key / "episodes.csv").read_text()
    write_table1(copy, plan)
    assert (copy / "table1.csv").read_text() == (out / "table1.csv").read_text()


def test_joblib_workers_and_a_dask_cluster_give_the_same_table(inline_run, tmp_path):
    distributed = pytest.importorskip("distributed")
    out, plan, _ = inline_run
    run_sessions(plan, tmp_path / "joblib", workers=2, progress=False)
    write_table1(tmp_path / "joblib", plan)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None, local_directory=str(tmp_path / "dask-scratch")) as cluster:
        run_sessions(plan, tmp_path / "dask", scheduler=cluster.scheduler_address, progress=False)
    write_table1(tmp_path / "dask", plan)
    expected = (out / "table1.csv").read_text()
    assert (tmp_path / "joblib" / "table1.csv").read_text() == expected
    assert (tmp_path / "dask" / "table1.csv").read_text() == expected
    assert expected.count("\n") == 1 + 2 + 2 + 1  # header, 2 dribble rows, 2 + 1 cart-pole rows


def test_a_folder_of_another_design_is_refused_before_anything_runs(inline_run, tmp_path):
    out, plan, _ = inline_run
    other = plan_table1(DESIGNS["tiny"].__class__(**{**DESIGNS["tiny"].to_dict(), "max_steps": 61}),
                        columns=COLUMNS, learners=LEARNERS)
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    before = (copy / "sessions" / other[0].key / "episodes.csv").read_text()
    with pytest.raises(ValueError, match=r"holds a session of another experiment design \(max_steps: folder has 60, planned 61\)"):
        run_sessions(other, copy, workers=1, progress=False)
    assert (copy / "sessions" / other[0].key / "episodes.csv").read_text() == before


def test_experiment_json_refuses_another_design(tmp_path):
    design_file(tmp_path, DESIGNS["tiny"])
    design_file(tmp_path, DESIGNS["tiny"])  # the same design: fine
    with pytest.raises(ValueError, match="holds the 'tiny' experiment, not this one"):
        design_file(tmp_path, DESIGNS["quick"])


def test_camera_sessions_need_a_channel_spec(tmp_path):
    plan = tiny_plan(columns=["cartpole-camera"], learners=["coach"])
    with pytest.raises(ValueError, match=r"Sessions on the 'camera' channel need a channel factory"):
        run_sessions(plan, tmp_path, progress=False)
    assert not (tmp_path / "sessions").exists()


STAND_IN = textwrap.dedent('''
    """A stand-in camera: the keyboard's signal, late by 0.1 s, as source "gestures"."""
    from handcoach.learning.feedback import Feedback

    class LateChannel:
        def __init__(self, bus, lag):
            self.bus, self.lag, self.sent = bus, lag, 0

        def send(self, t, signal):
            if signal.kind is not None:
                self.bus.publish(Feedback(t + self.lag, signal.kind, signal.value, "gestures"))

        def close(self):
            pass

    def late_factory(config, lag=0.1):
        assert config.channel == "camera" and config.subject == 0
        return lambda bus, seeds: LateChannel(bus, lag)

    def broken_factory(config):
        def make(bus, seeds):
            raise RuntimeError("camera unplugged")
        return make
''')


@pytest.fixture
def stand_in(tmp_path, monkeypatch):
    (tmp_path / "standin_camera.py").write_text(STAND_IN)
    monkeypatch.syspath_prepend(str(tmp_path))
    return "standin_camera"


def test_the_camera_column_runs_through_the_channel_spec(tmp_path, stand_in):
    out = tmp_path / "exp"
    spec = ChannelSpec(f"{stand_in}:late_factory", {"lag": 0.1})
    result = run_table1(out, "tiny", columns=["cartpole-camera"], channels={"camera": spec},
                        progress=False)
    events = (out / "sessions/cartpole-camera/coach/s00-t1/events.jsonl").read_text().splitlines()
    assert events and all(json.loads(e)["source"] == "gestures" for e in events)
    rows = {(r["column"], r["learner"]): r for r in result["rows"]}
    assert rows[("cartpole-camera", "coach")]["sessions"] == 1
    assert rows[("cartpole-keyboard", "coach")]["sessions"] == 0  # not run: counted as 0 of 1
    assert {"csv", "md", "fig4"} <= set(result["paths"])


def test_failed_sessions_are_reported_by_folder_and_the_rest_kept(tmp_path, stand_in):
    plan = tiny_plan(columns=["cartpole-camera"], learners=["coach", "sarsa"])
    spec = ChannelSpec(f"{stand_in}:broken_factory")
    with pytest.raises(ExperimentError, match=r"1 of 2 sessions failed \(.*cartpole-camera/coach/s00-t1\).*camera unplugged"):
        run_sessions(plan, tmp_path, channels={"camera": spec}, progress=False)
    sarsa = next(s for s in plan if s.learner == "sarsa")
    assert session_status(tmp_path / "sessions" / sarsa.key, sarsa.config) == "done"


def test_a_folder_left_empty_by_a_kill_is_started_afresh(tmp_path):
    (plan,) = tiny_plan(columns=["dribble"], learners=["coach"])
    folder = tmp_path / "sessions" / plan.key
    (folder / "checkpoints").mkdir(parents=True)  # killed before config.json was written
    assert session_status(folder, plan.config) == "new"
    assert not folder.exists()


def test_steal_is_the_stolen_share_of_the_machines_cpu_ticks_between_two_readings():
    from handcoach.learning.runs import _cpu_ticks, _steal_fraction

    assert _steal_fraction((1000, 40), (1400, 140)) == 0.25
    assert _steal_fraction(None, (1400, 140)) is None
    assert _steal_fraction((1000, 40), (1000, 40)) is None  # no time passed: nothing to say
    ticks = _cpu_ticks()
    if ticks is not None:  # Linux: all ticks, of which the stolen ones
        assert 0 <= ticks[1] <= ticks[0]


def test_the_run_reports_the_steal_it_measured_in_the_table(inline_run, tmp_path):
    out, plan, info = inline_run
    assert "steal" in info
    folder = tmp_path / "t"
    shutil.copytree(out, folder)
    write_table1(folder, plan, run_info={**info, "steal": 0.123})
    assert "gave 12.3 % of this machine's CPU time to other guests" in (folder / "table1.md").read_text()
    write_table1(folder, plan, run_info={**info, "steal": None})
    assert "other guests" not in (folder / "table1.md").read_text()
