"""Replay a session from its log: the same feedback at the same steps must give the same episodes.

A session folder holds everything that made the session what it was: the config (env, learner,
its parameters, the seed that fixes every env start) and ``events.jsonl`` (every feedback the
learner took, with the episode and step that took it). `ReplaySource` gives those events again
at exactly those steps; `replay_session` runs a fresh session with it and compares the new
``episodes.csv`` (and the last checkpoint's weights) with the recorded ones, cell by cell.

Whoever the teacher was — a simulated one, a video through the recogniser, a live camera, the
keyboard — the replay needs neither the teacher nor the recogniser.
"""
from __future__ import annotations

import json
import math
import tempfile
from collections import defaultdict
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .feedback import Feedback
from .session import Session, load_session_config
from .session_io import EPISODE_COLUMNS, SessionFolder

__all__ = ["ReplaySource", "ReplayReport", "read_events", "replay_session"]


def read_events(path, episodes: int | None = None) -> dict[int, dict[int, list[Feedback]]]:
    """events.jsonl as ``{episode: {step: [Feedback, ...]}}`` (episodes beyond ``episodes`` skipped).

    Raises
    ------
    ValueError
        Naming the file and line of a record that is not an event.
    """
    path = Path(path)
    out: dict[int, dict[int, list[Feedback]]] = defaultdict(lambda: defaultdict(list))
    try:
        fh = open(path, encoding="utf-8")
    except OSError as exc:
        raise ValueError(f"{path}: cannot read the event log ({exc}).") from None
    with fh:
        for line_no, line in enumerate(fh, start=1):
            if not line.strip():
                continue
            try:
                rec = json.loads(line)
                episode, step = rec["episode"], rec["step"]
                if not (isinstance(episode, int) and isinstance(step, int) and episode >= 1 and step >= 0):
                    raise ValueError("episode and step must be ints >= 1 and >= 0")
                if episodes is not None and episode > episodes:
                    continue
                fb = Feedback.from_dict({k: v for k, v in rec.items() if k not in ("episode", "step")})
            except (json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
                if not line.endswith("\n"):
                    break  # a half-written last line: the crash point of an unfinished episode
                raise ValueError(f"{path}, line {line_no}: not a feedback event ({exc}).") from None
            out[episode][step].append(fb)
    return out


class ReplaySource:
    """A feedback source that publishes logged events at the step that took them.

    Parameters
    ----------
    events : dict
        ``{episode: {step: [Feedback, ...]}}`` as `read_events` returns.
    bus : FeedbackBus
    """

    def __init__(self, events, bus):
        self.events = events
        self.bus = bus
        self._now: dict[int, list[Feedback]] = {}
        self._k = 0
        self.published = 0

    def start_episode(self, episode, seeds, t0) -> None:
        self._now = self.events.get(episode, {})
        self._k = 0

    def step(self, t, obs, action) -> None:
        for fb in self._now.get(self._k, ()):
            self.bus.publish(fb)
            self.published += 1
        self._k += 1

    def end_episode(self) -> None:
        pass


@dataclass
class ReplayReport:
    """What `replay_session` found."""

    folder: Path
    replay_folder: Path
    episodes: int
    events: int
    diffs: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.diffs


def _same(a, b) -> bool:
    if isinstance(a, float) or isinstance(b, float):
        return a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b))
    return a == b


def replay_session(folder, out=None, *, progress: bool = True, max_diffs: int = 20) -> ReplayReport:
    """Re-run the session in ``folder`` from its config and events; compare its episodes.

    Parameters
    ----------
    folder : path-like
        A session folder (config.json, events.jsonl, episodes.csv).
    out : path-like, optional
        Where the replayed session is written (absent or empty); default a temporary folder,
        removed afterwards.
    progress : bool
        A tqdm bar over the episodes.

    Returns
    -------
    ReplayReport
        ``.ok`` when every cell of every episodes.csv row and the last checkpoint's arrays are
        equal; ``.diffs`` lists the differences otherwise (``episode 3, return: recorded 412.0,
        replayed 398.0``).

    Raises
    ------
    ValueError
        When the folder is not a session folder or its logs are unreadable (naming the file).
    """
    original = SessionFolder(folder)
    config = load_session_config(folder)
    rows = original.read_rows()
    if not rows:
        raise ValueError(f"{original.episodes_path}: no finished episode to replay.")
    events = read_events(original.events_path, episodes=len(rows))
    n_events = sum(len(v) for steps in events.values() for v in steps.values())
    cfg = replace(config, episodes=len(rows))

    def factory(_cfg, bus, _learner):
        return ReplaySource(events, bus)

    tmp = None
    if out is None:
        tmp = tempfile.TemporaryDirectory(prefix="handcoach-replay-")
        out = Path(tmp.name) / "replay"
    try:
        session = Session(cfg, out, source_factory=factory)
        result = session.run(progress=progress)
        report = ReplayReport(Path(folder), Path(out), len(rows), n_events)
        replayed = result.rows
        diffs = report.diffs
        if len(replayed) != len(rows):
            diffs.append(f"episodes: recorded {len(rows)}, replayed {len(replayed)}")
        for a, b in zip(rows, replayed):
            for col in EPISODE_COLUMNS:
                if not _same(a[col], b[col]):
                    diffs.append(f"episode {a['episode']}, {col}: recorded {a[col]!r}, replayed {b[col]!r}")
        if not diffs:
            diffs.extend(_compare_checkpoints(original, session.folder, len(rows)))
        if len(diffs) > max_diffs:
            more = len(diffs) - max_diffs
            del diffs[max_diffs:]
            diffs.append(f"... and {more} more differences")
        return report
    finally:
        if tmp is not None:
            tmp.cleanup()


def _compare_checkpoints(a: SessionFolder, b: SessionFolder, episode: int) -> list[str]:
    pa = a.checkpoint(episode).with_suffix(".npz")
    pb = b.checkpoint(episode).with_suffix(".npz")
    if not pa.is_file():
        return []  # an old or trimmed folder: the rows were the check
    with np.load(pa, allow_pickle=False) as za, np.load(pb, allow_pickle=False) as zb:
        diffs = []
        for key in sorted(set(za.files) | set(zb.files)):
            if key not in za.files or key not in zb.files:
                diffs.append(f"checkpoint {pa.name}: array {key!r} only in one of the two")
            elif not np.array_equal(za[key], zb[key]):
                diffs.append(f"checkpoint {pa.name}: array {key!r} differs")
    return diffs
