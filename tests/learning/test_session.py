"""Sessions: the folder written as it goes, resume equal to an unbroken run, bad folders refused.

The stand-ins (a 1-D drift env, a one-weight learner) learn in milliseconds, so these tests pin
the session machinery, not a learner.
"""
from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from handcoach.learning.feedback import Feedback, FeedbackBus
from handcoach.learning.session import (
    EPISODE_COLUMNS,
    Session,
    SessionConfig,
    SessionResumeError,
    TeacherSource,
    load_session_config,
    run_episode,
)
from handcoach.learning.teachers import SimulatedTeacher


class DriftEnv(gym.Env):
    """x drifts by (a - 0.5) * dt each step; reward 1 per step; fails at |x| > 0.5.

    The right action is 0.5 (a* = 0.5 whatever the state): a learner that ends at 0.5 lasts the
    whole ``max_steps``.
    """

    metadata = {"render_modes": []}
    dt = 0.05

    def __init__(self, max_steps: int = 200):
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (1,), np.float64)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.max_steps = max_steps

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x = float(self.np_random.uniform(-0.05, 0.05))
        self.k = 0
        return np.array([self.x]), {}

    def step(self, action):
        self.x += (float(action[0]) - 0.5) * 0.5 * self.dt + float(self.np_random.normal(0, 0.002))
        self.k += 1
        terminated = abs(self.x) > 0.5
        return np.array([self.x]), 1.0, terminated, self.k >= self.max_steps, {}


class OneWeight:
    """a = w + noise; a correction moves w by 0.01 h. Saves npz + json, random state included."""

    listens_to = "correction"

    def __init__(self, w: float = -0.5, seed: int = 0):
        self.w = float(w)
        self.rng = np.random.default_rng(seed)

    def act(self, obs):
        return np.array([np.clip(self.w + self.rng.normal(0, 0.01), -1, 1)])

    def update(self, obs, action, reward, feedback, next_obs, terminated, t):
        for fb in feedback:
            if fb.kind == "correction":
                self.correct(fb.value, fb.t)

    def correct(self, h, t_f, dim=None):
        self.w += 0.01 * h

    def end_episode(self):
        pass

    def save(self, path):
        path = Path(path)
        np.savez(path.with_name(path.name + ".npz"), w=np.array([self.w]))
        path.with_name(path.name + ".json").write_text(json.dumps({"rng": self.rng.bit_generator.state}))

    @classmethod
    def load(cls, path):
        path = Path(path)
        try:
            with np.load(path.with_name(path.name + ".npz"), allow_pickle=False) as d:
                w = float(d["w"][0])
            state = json.loads(path.with_name(path.name + ".json").read_text())["rng"]
        except Exception as exc:
            raise ValueError(f"{path}: unreadable checkpoint ({exc})") from None
        learner = cls(w)
        learner.rng.bit_generator.state = state
        return learner


def toy_teacher_source(config, bus, learner):
    teacher = SimulatedTeacher(None, config.teacher_traits(), np.random.default_rng(0),
                               controller=lambda obs: np.array([0.5]))
    return TeacherSource(teacher, bus, learner.listens_to)


def toy_session(config, folder, env_cls=None):
    """A Session on DriftEnv with OneWeight and a simulated teacher (a* = 0.5)."""
    env_cls = env_cls or DriftEnv
    return Session(config, folder, env_factory=lambda cfg: env_cls(cfg.max_steps or 200),
                   learner_factory=lambda cfg, env: OneWeight(seed=cfg.seed),
                   source_factory=toy_teacher_source)


class CrashingEnv(DriftEnv):
    """DriftEnv that raises in the middle of episode ``CRASH_EPISODE`` (a simulated crash)."""

    CRASH_EPISODE = 4
    resets = 0

    def reset(self, *, seed=None, options=None):
        CrashingEnv.resets += 1
        return super().reset(seed=seed, options=options)

    def step(self, action):
        if CrashingEnv.resets == self.CRASH_EPISODE and self.k == 30:
            raise RuntimeError("simulated crash")
        return super().step(action)


CONFIG = SessionConfig(env="toy/Drift-v0", learner="oneweight", subject=1, seed=3, episodes=6,
                       max_steps=120, plot_every=3)


def _files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_session_folder_holds_config_events_episodes_checkpoints_and_curve(tmp_path):
    result = toy_session(CONFIG, tmp_path / "s").run(progress=False)
    folder = tmp_path / "s"
    meta = json.loads((folder / "config.json").read_text())
    assert meta["config"]["seed"] == 3 and meta["config"]["subject"] == 1
    assert meta["traits"]["reaction_mean"] >= 0.2
    assert {"handcoach", "numpy", "gymnasium", "python"} <= set(meta["versions"])
    lines = (folder / "episodes.csv").read_text().splitlines()
    assert lines[0] == ",".join(EPISODE_COLUMNS)
    assert len(lines) == 7
    events = [json.loads(line) for line in (folder / "events.jsonl").read_text().splitlines()]
    assert events and set(events[0]) == {"episode", "step", "t", "kind", "value", "source"}
    for row in result.rows:  # every feedback taken is logged, with its episode and step
        logged = [e for e in events if e["episode"] == row["episode"]]
        assert len(logged) == row["feedbacks"]
        assert all(0 <= e["step"] < row["steps"] for e in logged)
    for e in range(1, 7):
        for suffix in (".npz", ".json", ".state.json"):
            assert (folder / "checkpoints" / f"ep-{e:04d}{suffix}").is_file()
    assert (folder / "curve.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["episodes"] == 6 and summary["ap"] == result.ap
    assert load_session_config(folder) == CONFIG


def test_toy_teacher_teaches_the_toy_learner(tmp_path):
    result = toy_session(CONFIG, tmp_path / "s").run(progress=False)
    steps = [r["steps"] for r in result.rows]
    assert steps[0] < 60 and steps[-1] == 120  # fails fast at first, lasts the cap at the end


def test_resume_after_a_crash_writes_the_same_episodes_as_an_unbroken_run(tmp_path):
    toy_session(CONFIG, tmp_path / "unbroken").run(progress=False)
    CrashingEnv.resets = 0
    with pytest.raises(RuntimeError, match="simulated crash"):
        toy_session(CONFIG, tmp_path / "crashed", env_cls=CrashingEnv).run(progress=False)
    rows = (tmp_path / "crashed" / "episodes.csv").read_text().splitlines()
    assert len(rows) == 1 + 3  # the crash lost only the current episode
    toy_session(CONFIG, tmp_path / "crashed").run(resume=True, progress=False)
    for name in ("episodes.csv", "events.jsonl"):
        assert (tmp_path / "crashed" / name).read_text() == (tmp_path / "unbroken" / name).read_text()


def test_stopping_and_resuming_in_steps_equals_one_run(tmp_path):
    toy_session(CONFIG, tmp_path / "one").run(progress=False)
    for _ in range(3):
        toy_session(CONFIG, tmp_path / "parts").run(resume=(tmp_path / "parts").exists(),
                                                    progress=False, stop_after=2)
    assert (tmp_path / "parts" / "episodes.csv").read_text() == (tmp_path / "one" / "episodes.csv").read_text()


def test_resume_may_run_more_episodes(tmp_path):
    toy_session(CONFIG, tmp_path / "s").run(progress=False)
    more = SessionConfig(**{**CONFIG.to_dict(), "episodes": 8})
    result = toy_session(more, tmp_path / "s").run(resume=True, progress=False)
    assert [r["episode"] for r in result.rows] == list(range(1, 9))
    assert load_session_config(tmp_path / "s").episodes == 8


def test_resume_from_another_config_is_refused_and_touches_nothing(tmp_path):
    folder = tmp_path / "s"
    toy_session(CONFIG, folder).run(progress=False, stop_after=2)
    before = _files(folder)
    other = SessionConfig(**{**CONFIG.to_dict(), "seed": 4, "subject": 2})
    with pytest.raises(SessionResumeError, match=r"config.json.*seed: folder has 3, asked for 4.*subject"):
        toy_session(other, folder).run(resume=True, progress=False)
    assert _files(folder) == before


def test_corrupt_checkpoint_is_named_and_nothing_is_overwritten(tmp_path):
    folder = tmp_path / "s"
    toy_session(CONFIG, folder).run(progress=False, stop_after=2)
    (folder / "checkpoints" / "ep-0002.npz").write_bytes(b"not a zip")
    before = _files(folder)
    with pytest.raises(SessionResumeError, match="ep-0002"):
        toy_session(CONFIG, folder).run(resume=True, progress=False)
    assert _files(folder) == before


def test_folders_that_are_not_sessions_are_refused(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(SessionResumeError, match="not a session folder"):
        toy_session(CONFIG, tmp_path / "empty").run(resume=True, progress=False)
    (tmp_path / "busy").mkdir()
    (tmp_path / "busy" / "notes.txt").write_text("mine")
    with pytest.raises(SessionResumeError, match="not empty"):
        toy_session(CONFIG, tmp_path / "busy").run(progress=False)
    assert (tmp_path / "busy" / "notes.txt").read_text() == "mine"
    (tmp_path / "broken").mkdir()
    (tmp_path / "broken" / "config.json").write_text("{nope")
    with pytest.raises(SessionResumeError, match="broken.config.json: not readable JSON"):
        toy_session(CONFIG, tmp_path / "broken").run(resume=True, progress=False)


def test_config_fields_are_validated_by_name():
    with pytest.raises(ValueError, match="'episodes' field of SessionConfig must be an int >= 1"):
        SessionConfig(episodes=0)
    with pytest.raises(ValueError, match="'channel'"):
        SessionConfig(channel="telepathy")
    with pytest.raises(ValueError, match="'subject'"):
        SessionConfig(subject=-1)
    with pytest.raises(ValueError, match="camera.*channel_factory"):
        Session(SessionConfig(channel="camera"), "/tmp/never-made")


class _Scripted:
    """A feedback source that publishes given events when their time comes (a replayed log)."""

    def __init__(self, bus, events):
        self.bus, self.events = bus, list(events)

    def start_episode(self, episode, seeds, t0):
        pass

    def step(self, t, obs, action):
        while self.events and self.events[0].t <= t + DriftEnv.dt:
            self.bus.publish(self.events.pop(0))

    def end_episode(self):
        pass


def test_run_episode_gives_each_step_the_feedback_said_before_it_ends():
    bus = FeedbackBus()
    said = [Feedback(0.0, "correction", 1, "replay"), Feedback(0.12, "correction", 1, "replay"),
            Feedback(0.125, "correction", -1, "replay")]
    source = _Scripted(bus, said)
    learner = OneWeight(w=0.5)
    seen = []
    stats = run_episode(DriftEnv(10), learner, bus, source, episode=1, env_seed=0, t0=0.0,
                        dt=DriftEnv.dt, on_feedback=lambda e, k, taken: seen.append((k, taken)))
    assert [(k, [fb.t for fb in taken]) for k, taken in seen] == [(0, [0.0]), (2, [0.12, 0.125])]
    assert stats.steps == 10 and stats.feedbacks == 3
    assert (stats.positive, stats.negative) == (2, 1)
    assert learner.w == pytest.approx(0.51)


def test_feedback_after_the_last_step_counts_only_within_after_end_s():
    # The episode lasts 10 steps (0.5 s); a correction comes 0.3 s after its end.
    for after_end_s, expected_w in ((0.0, 0.5), (0.5, 0.51)):
        bus = FeedbackBus()
        source = _Scripted(bus, [Feedback(0.8, "correction", 1, "replay")])
        learner = OneWeight(w=0.5)
        seen = []
        stats = run_episode(DriftEnv(10), learner, bus, source, episode=1, env_seed=0, t0=0.0,
                            dt=DriftEnv.dt, after_end_s=after_end_s,
                            on_feedback=lambda e, k, taken: seen.append(k))
        assert stats.steps == 10 and stats.t_end == pytest.approx(0.5)
        assert learner.w == pytest.approx(expected_w)
        assert seen == ([] if after_end_s == 0 else [15])  # logged at the tick after the end
        assert stats.feedbacks == len(seen)


def test_teacher_goes_on_reacting_after_the_end_without_inventing_steps():
    from handcoach.learning.teachers import Traits

    traits = Traits(reaction_mean=0.3, reaction_sd=0.0, lapse_start=0.0, lapse_end=0.0,
                    mistake_rate=0.0)
    teacher = SimulatedTeacher(None, traits, np.random.default_rng(0), controller=lambda o: np.array([1.0]))
    source = TeacherSource(teacher, FeedbackBus(), "correction")
    from handcoach.learning.session import episode_seeds

    source.start_episode(1, episode_seeds(0, 1), 0.0)
    for k in range(10):  # 0.2 s of a wrong action: too short for a 0.3 s reaction
        source.step(k * 0.02, np.zeros(1), np.zeros(1))
    assert source.bus.pending() == 0
    for k in range(10, 30):
        source.after_end(k * 0.02)
    assert len(teacher._times) == 10
    taken = source.bus.take(1.0)
    assert taken and taken[0].t == pytest.approx(0.30) and {fb.value for fb in taken} == {1}
