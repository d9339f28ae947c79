"""The session folder on disk: created, appended to as episodes end, checked and trimmed on resume.

Formats (all text or npz, never pickle)::

    config.json        {"format": "handcoach-session", "format_version": 1,
                        "config": {SessionConfig fields}, "env_id": ..., "performance": ...,
                        "traits": {Traits fields} | null, "learner": {"class", "params"},
                        "versions": {"handcoach", "python", "numpy", "gymnasium", "mujoco"},
                        "created": ISO time}
    events.jsonl       one JSON object per feedback taken by the learner:
                       {"episode": 3, "step": 120, "t": 57.4, "kind": "correction",
                        "value": 1, "source": "teacher"}     (episode 1-based, step 0-based;
                       a step >= the episode's steps is after its end: SessionConfig.after_end_s)
    episodes.csv       header EPISODE_COLUMNS, one row per finished episode
    checkpoints/       ep-NNNN.npz + ep-NNNN.json (learner.save after episode NNNN); with
                       SessionConfig.keep_checkpoints = N only those of episodes N, 2N, ...
                       and of the last episode are kept
                       ep-NNNN.state.json {"episode", "t_next", "wall_s"} — written last: an
                       episode is complete when its row and its state file exist (kept for
                       every episode)
    curve.png          performance per episode
    summary.json       {"episodes", "performance", "ap", "ec", "ec_smoothed", "complete"}

Crash safety: events are flushed at the end of every episode (and as the buffer fills), the
checkpoint and state file are written atomically (temporary name, then rename) before the row is
appended to episodes.csv. On resume, rows and events of an unfinished episode are cut away.
With ``keep_checkpoints``, the previous episode's learner files are deleted only after the new
episode's row is appended (and, when durable, its learner files are synced): a crash at any
moment leaves the last complete episode's checkpoint. A pruning folder resumes from its last
episode whose learner files exist (a machine crash of an unsynced session could lose the newest
ones); the episodes after it are run again, to the same rows.
"""
from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import platform
import re
import sys
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

__all__ = ["EPISODE_COLUMNS", "SessionFolder", "SessionResumeError"]

FORMAT = "handcoach-session"
FORMAT_VERSION = 1
EPISODE_COLUMNS = (
    "episode", "steps", "return", "feedbacks", "mean_reward", "positive", "negative",
    "terminated", "t_start", "t_end",
)
_INT_COLUMNS = {"episode", "steps", "feedbacks", "positive", "negative", "terminated"}
# Config fields a resume may change: how far to run, and which checkpoints to keep (neither
# changes what an episode computes).
_MAY_CHANGE = ("episodes", "keep_checkpoints")
_LEARNER_FILE = re.compile(r"ep-(\d+)\.(?:npz|json)")  # not ep-NNNN.state.json, not *.tmp


class SessionResumeError(ValueError):
    """A session folder that cannot be created or resumed (the message names the file)."""


def _versions() -> dict:
    out = {"python": platform.python_version()}
    for name in ("handcoach", "numpy", "gymnasium", "mujoco"):
        try:
            from importlib.metadata import version

            out[name] = version(name)
        except Exception:  # not installed as a distribution (e.g. a source checkout)
            mod = sys.modules.get(name)
            out[name] = getattr(mod, "__version__", None)
    return out


def _write_atomic(path: Path, text: str, sync: bool = True) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", encoding="utf-8") as fh:
        fh.write(text)
        fh.flush()
        if sync:
            os.fsync(fh.fileno())
    os.replace(tmp, path)


def _fsync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _jsonable(value):
    """Round-trip through JSON, so stored and given configs compare alike (tuples -> lists)."""
    return json.loads(json.dumps(value))


def _format_cell(value) -> str:
    if isinstance(value, float):
        return repr(value)
    return str(value)


@dataclass
class ResumeState:
    """Where a resumed session picks up."""

    episode: int          # last complete episode (0: none)
    t_next: float         # session time of the next episode's first step
    rows: list[dict]      # episodes.csv rows 1..episode
    learner: object       # the learner after `episode` (None when episode == 0)


class EventLog:
    """events.jsonl, appended as feedback is taken; flushed per episode and as it fills."""

    def __init__(self, path: Path, durable: bool = True):
        self._fh = open(path, "a", encoding="utf-8", buffering=1 << 16)
        self._durable = durable

    def write(self, episode: int, step: int, taken) -> None:
        fh = self._fh
        for fb in taken:
            dim = "" if fb.dim is None else f', "dim": {fb.dim}'
            fh.write(
                f'{{"episode": {episode}, "step": {step}, "t": {fb.t!r}, "kind": "{fb.kind}", '
                f'"value": {fb.value}, "source": {json.dumps(fb.source)}{dim}}}\n'
            )

    def flush(self) -> None:
        self._fh.flush()
        if self._durable:
            os.fsync(self._fh.fileno())

    def close(self) -> None:
        self._fh.close()


class SessionFolder:
    """The files of one session (see the module docstring)."""

    def __init__(self, path, durable: bool = True):
        self.path = Path(path)
        # durable: every episode's files reach the disk (fsync) before the next episode starts,
        # so even a power cut loses at most the episode in flight. False (experiments, whose
        # unit of loss is the session): written and flushed to the OS, which a killed process
        # does not lose; only a machine crash could.
        self.durable = durable
        self.config_path = self.path / "config.json"
        self.events_path = self.path / "events.jsonl"
        self.episodes_path = self.path / "episodes.csv"
        self.checkpoints = self.path / "checkpoints"
        self.curve_path = self.path / "curve.png"
        self.summary_path = self.path / "summary.json"

    def checkpoint(self, episode: int) -> Path:
        """Stem of the learner checkpoint after ``episode`` (``.npz`` / ``.json`` beside)."""
        return self.checkpoints / f"ep-{episode:04d}"

    def state_path(self, episode: int) -> Path:
        return self.checkpoints / f"ep-{episode:04d}.state.json"

    def learner_files(self, episode: int) -> tuple[Path, Path]:
        """The ``(.npz, .json)`` pair of the learner checkpoint after ``episode``."""
        stem = self.checkpoint(episode)
        return stem.with_name(stem.name + ".npz"), stem.with_name(stem.name + ".json")

    def has_learner(self, episode: int) -> bool:
        """Both learner files of ``episode`` exist (they may have been pruned)."""
        return all(p.is_file() for p in self.learner_files(episode))

    def prune_checkpoints(self, keep_every: int, last: int) -> list[int]:
        """Delete the learner files of every episode but ``last`` and ``keep_every``'s multiples below it.

        The state files stay. Files of episodes after ``last`` (an episode cut on resume) go too.
        ``keep_every = 0`` keeps everything.

        Returns
        -------
        list of int
            The episodes whose learner files were deleted.
        """
        if not keep_every:
            return []
        gone = set()
        for p in self.checkpoints.glob("ep-*.*"):
            m = _LEARNER_FILE.fullmatch(p.name)
            if m is None:
                continue
            episode = int(m.group(1))
            if episode != last and (episode > last or episode % keep_every):
                p.unlink(missing_ok=True)
                gone.add(episode)
        return sorted(gone)

    # ------------------------------------------------------------------ fresh session
    def create(self, config, traits, learner=None) -> None:
        """Make the folder and write config.json and empty logs; refuses a non-empty folder."""
        if self.path.exists():
            if not self.path.is_dir():
                raise SessionResumeError(f"{self.path}: exists and is not a folder.")
            if any(self.path.iterdir()):
                hint = " (it holds a session: use --resume to continue it)" if self.config_path.exists() else ""
                raise SessionResumeError(
                    f"{self.path}: the folder is not empty{hint}; choose another output folder."
                )
        self.checkpoints.mkdir(parents=True, exist_ok=True)
        meta = {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "config": _jsonable(config.to_dict()),
            "env_id": config.env_id,
            "performance": config.performance,
            "traits": None if traits is None else traits.to_dict(),
            "learner": _learner_description(learner),
            "versions": _versions(),
            "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        }
        _write_atomic(self.config_path, json.dumps(meta, indent=1) + "\n")
        _write_atomic(self.episodes_path, ",".join(EPISODE_COLUMNS) + "\n")
        _write_atomic(self.events_path, "")

    # ------------------------------------------------------------------ reading
    def read_meta(self) -> dict:
        """config.json as a dict; a clear error when it is missing or not a session's."""
        if not self.config_path.is_file():
            raise SessionResumeError(
                f"{self.path}: not a session folder (no config.json); nothing to resume."
            )
        try:
            meta = json.loads(self.config_path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise SessionResumeError(f"{self.config_path}: not readable JSON ({exc}).") from None
        if not isinstance(meta, dict) or meta.get("format") != FORMAT or not isinstance(meta.get("config"), dict):
            raise SessionResumeError(f"{self.config_path}: not a handcoach session config.")
        if meta.get("format_version") != FORMAT_VERSION:
            raise SessionResumeError(
                f"{self.config_path}: session format version {meta.get('format_version')!r}; "
                f"this handcoach reads version {FORMAT_VERSION}."
            )
        return meta

    def read_rows(self) -> list[dict]:
        """episodes.csv rows, numbers parsed; an error naming the file and line if it is broken."""
        try:
            text = self.episodes_path.read_text(encoding="utf-8")
        except OSError as exc:
            raise SessionResumeError(f"{self.episodes_path}: cannot read ({exc}).") from None
        if text and not text.endswith("\n"):
            # A half-written last line (a crash mid-append) belongs to the unfinished episode.
            text = text[: text.rfind("\n") + 1]
        reader = csv.DictReader(io.StringIO(text))
        if tuple(reader.fieldnames or ()) != EPISODE_COLUMNS:
            raise SessionResumeError(
                f"{self.episodes_path}: header {reader.fieldnames} is not {list(EPISODE_COLUMNS)}."
            )
        rows = []
        for line, raw in enumerate(reader, start=2):
            try:
                row = {k: (int(v) if k in _INT_COLUMNS else float(v)) for k, v in raw.items()}
            except (TypeError, ValueError):
                raise SessionResumeError(f"{self.episodes_path}, line {line}: not a valid row: {raw}.") from None
            if row["episode"] != len(rows) + 1:
                raise SessionResumeError(
                    f"{self.episodes_path}, line {line}: episode {row['episode']} where "
                    f"{len(rows) + 1} was expected."
                )
            rows.append(row)
        return rows

    # ------------------------------------------------------------------ resume
    def prepare_resume(self, config, learner_cls) -> ResumeState:
        """Check the folder against ``config``, load the last checkpoint, trim what came after.

        Everything is checked before anything is written: a folder from another config, a
        broken episodes.csv or an unreadable checkpoint raise `SessionResumeError` and leave
        the folder as it was.
        """
        meta = self.read_meta()
        try:
            # Through the dataclass, so a field added since the folder was written compares
            # at its default.
            stored = _jsonable(type(config).from_dict(dict(meta["config"]), where=str(self.config_path)).to_dict())
        except (TypeError, ValueError) as exc:
            raise SessionResumeError(f"{self.config_path}: not a valid session config ({exc}).") from None
        given = _jsonable(config.to_dict())
        diffs = [
            f"{k}: folder has {stored.get(k)!r}, asked for {given.get(k)!r}"
            for k in sorted(set(stored) | set(given))
            if k not in _MAY_CHANGE and stored.get(k) != given.get(k)
        ]
        if diffs:
            raise SessionResumeError(
                f"{self.config_path}: this session was run with another config; not resuming "
                f"(nothing changed). Differences: " + "; ".join(diffs)
            )
        rows = self.read_rows()
        done = len(rows)
        # A folder that prunes resumes from its last episode with learner files; in one that
        # keeps all, a missing one is damage, reported below rather than walked past.
        prunes = bool(stored.get("keep_checkpoints"))
        while done > 0 and not (self.state_path(done).is_file() and (not prunes or self.has_learner(done))):
            done -= 1
        rows = rows[:done]
        learner, t_next = None, 0.0
        if done > 0:
            state_path = self.state_path(done)
            try:
                state = json.loads(state_path.read_text(encoding="utf-8"))
                t_next = float(state["t_next"])
                if int(state["episode"]) != done:
                    raise ValueError(f"it is for episode {state['episode']}")
            except (OSError, UnicodeDecodeError, json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
                raise SessionResumeError(f"{state_path}: corrupt checkpoint state ({exc}).") from None
            try:
                learner = learner_cls.load(self.checkpoint(done))
            except ValueError as exc:  # LearnerFileError names the file
                raise SessionResumeError(f"cannot resume {self.path}: corrupt checkpoint: {exc}") from None
        # From here on the folder is changed: cut the unfinished episode away.
        _write_atomic(
            self.episodes_path,
            ",".join(EPISODE_COLUMNS) + "\n"
            + "".join(",".join(_format_cell(r[c]) for c in EPISODE_COLUMNS) + "\n" for r in rows),
        )
        self._trim_events(done)
        changed = {k: given[k] for k in _MAY_CHANGE if given[k] != stored.get(k)}
        if changed:
            meta["config"].update(changed)
            _write_atomic(self.config_path, json.dumps(meta, indent=1) + "\n")
        # The folder as an unbroken run to `done` under this policy would have left it
        # (a folder written under another policy, a kill between two deletions).
        self.prune_checkpoints(config.keep_checkpoints, done)
        return ResumeState(done, t_next, rows, learner)

    def _trim_events(self, done: int) -> None:
        if not self.events_path.exists():
            _write_atomic(self.events_path, "")
            return
        kept = []
        with open(self.events_path, encoding="utf-8") as fh:
            for line in fh:
                try:
                    if json.loads(line)["episode"] <= done:
                        kept.append(line)
                except (json.JSONDecodeError, KeyError, TypeError):
                    break  # a half-written line: the crash point
        _write_atomic(self.events_path, "".join(kept))

    # ------------------------------------------------------------------ appending
    @contextlib.contextmanager
    def event_log(self):
        log = EventLog(self.events_path, durable=self.durable)
        try:
            yield log
        finally:
            log.close()

    def finish_episode(self, learner, row: dict, *, t_next: float, wall_s: float,
                       keep_every: int = 0) -> None:
        """Checkpoint the learner, then the state file, then append the row (in that order).

        ``keep_every = N > 0``: then delete the previous episode's learner files unless it is a
        multiple of N (see `SessionConfig.keep_checkpoints`).
        """
        episode = row["episode"]
        learner.save(self.checkpoint(episode))
        _write_atomic(
            self.state_path(episode),
            json.dumps({"episode": episode, "t_next": t_next, "wall_s": round(wall_s, 4)}) + "\n",
            sync=self.durable,
        )
        with open(self.episodes_path, "a", encoding="utf-8") as fh:
            fh.write(",".join(_format_cell(row[c]) for c in EPISODE_COLUMNS) + "\n")
            fh.flush()
            if self.durable:
                os.fsync(fh.fileno())
        previous = episode - 1
        if keep_every and previous >= 1 and previous % keep_every:
            self._drop_learner(previous, after=episode)

    def _drop_learner(self, episode: int, after: int) -> None:
        """Delete ``episode``'s learner files, once ``after``'s are whole (and on disk, when durable)."""
        new = self.learner_files(after)
        if not all(p.is_file() for p in new):
            return  # a learner that saves elsewhere: never leave a folder without a checkpoint
        if self.durable:
            # learner.save renames without syncing: make the new files and their names durable
            # before the old ones go, so a power cut cannot leave neither.
            for p in new:
                _fsync(p)
            with contextlib.suppress(OSError):  # a folder cannot be opened for fsync everywhere
                _fsync(self.checkpoints)
        for p in self.learner_files(episode):
            p.unlink(missing_ok=True)

    def plot(self, config, values, ec=None, ap=None) -> None:
        from .plots import plot_curve

        subject = "" if config.subject is None or config.learner == "sarsa" else f", subject {config.subject}"
        plot_curve(
            self.curve_path, values, ec=ec, ap=ap,
            title=f"{config.learner} on {config.env}{subject}, seed {config.seed}",
            ylabel="steps balanced" if config.performance == "return" and config.env == "cartpole"
            else config.performance.replace("_", " "),
        )

    def write_summary(self, result, complete: bool) -> None:
        _write_atomic(self.summary_path, json.dumps({
            "episodes": len(result.rows),
            "performance": result.performance,
            "ap": result.ap,
            "ec": result.ec,
            "ec_smoothed": result.ec_smoothed,
            "complete": complete,
        }, indent=1) + "\n")


def _learner_description(learner) -> dict | None:
    if learner is None:
        return None
    from .base import _encode

    get_params = getattr(learner, "get_params", None)
    params = {}
    if callable(get_params):
        params = {k: _encode(v) for k, v in get_params().items()}
    try:
        params = _jsonable(params)
    except (TypeError, ValueError):
        params = {k: repr(v) for k, v in params.items()}
    return {"class": type(learner).__name__, "params": params}
