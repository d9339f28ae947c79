import dataclasses
from pathlib import Path

from handcoach.learning.session import Session, SessionConfig

CONFIG = SessionConfig(env="cartpole", learner="coach", subject=0, seed=2, episodes=3, max_steps=40)


def _files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file() and p.name != "curve.png"}


def test_a_session_not_synced_per_episode_writes_the_same_files(tmp_path):
    Session(CONFIG, tmp_path / "a").run(progress=False)
    Session(CONFIG, tmp_path / "b", durable=False).run(progress=False)
    a, b = _files(tmp_path / "a"), _files(tmp_path / "b")
    assert a.keys() == b.keys() and "episodes.csv" in a
    assert a["episodes.csv"] == b["episodes.csv"] and a["events.jsonl"] == b["events.jsonl"]


def test_plot_every_zero_draws_the_curve_only_at_the_end(tmp_path, monkeypatch):
    from handcoach.learning import session_io

    calls = []
    monkeypatch.setattr(session_io.SessionFolder, "plot",
                        lambda self, cfg, values, ec=None, ap=None: calls.append(len(values)))
    Session(dataclasses.replace(CONFIG, plot_every=0), tmp_path / "s").run(progress=False)
    assert calls == [3]
    calls.clear()
    Session(dataclasses.replace(CONFIG, plot_every=1), tmp_path / "t").run(progress=False)
    assert calls == [1, 2, 3, 3]
