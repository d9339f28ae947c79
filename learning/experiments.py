"""Experiments: the paper's Table 1 design as many independent, seeded sessions, run in parallel.

An experiment is a list of `PlannedSession`\\ s (a `SessionConfig` and the folder it goes to),
made from a `Design` by :func:`plan_table1`, and run by :func:`run_sessions` — one call of
:func:`~handcoach.learning.session.run_session` per session, in this process, in joblib worker
processes (``workers > 1``) or on a Dask distributed cluster (``scheduler=``). Everything a
session does follows from its config, so the table is the same whichever way it ran.

The experiment folder::

    experiment.json                    the Design (a rerun on the same folder must match it)
    sessions/dribble-keyboard/coach/s03-t1/     one session folder per (subject, trial) ...
    sessions/dribble/sarsa/r07/                 ... and per SARSA run (no teacher, no channel)
    table1.csv, table1.md, fig3.png, fig4.png   written by :mod:`handcoach.learning.table1`

Resuming: a session whose ``summary.json`` says complete is kept; a started one is resumed
from its last finished episode (the session folder's own resume); the rest run. A killed run
loses at most the episode each session in flight was playing.

Seeds: the session seed of subject s, trial k on a problem is
``SeedSequence(design.seed, spawn_key=(problem, 0, s, k))``; SARSA run r's is
``(problem, 1, r)``. The learners of one subject-trial share the seed (the same episode starts
and the same teacher randomness: a paired comparison), and a subject's keyboard and camera
sessions share it too. Each learner's own random state is seeded from
``(problem, 2, s, k, learner)``.
"""
from __future__ import annotations

import importlib
import inspect
import json
import os
import shutil
import time
import traceback
import warnings
from collections import Counter
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Callable, Iterable, Sequence

import numpy as np

from .session import SessionConfig

__all__ = [
    "COLUMNS",
    "DESIGNS",
    "INTERACTIVE",
    "ChannelSpec",
    "Design",
    "ExperimentError",
    "design_file",
    "PlannedSession",
    "plan_table1",
    "run_sessions",
    "session_status",
]

INTERACTIVE = ("coach", "tamer", "actamer")
"""The learners taught by a (simulated) person; SARSA learns alone from the env's reward."""

# Table 1's three columns: name -> (env, channel of the interactive learners, heading).
COLUMNS: dict[str, tuple[str, str, str]] = {
    "dribble": ("dribble", "keyboard", "Ball dribbling"),
    "cartpole-keyboard": ("cartpole", "keyboard", "Cart-pole (keyboard)"),
    "cartpole-camera": ("cartpole", "camera", "Cart-pole (hand gestures)"),
}
# Stable integer keys for the seed derivation (never renumber: seeds would change).
_PROBLEM_KEY = {"dribble": 0, "cartpole": 1}
_LEARNER_KEY = {"coach": 0, "tamer": 1, "actamer": 2, "sarsa": 3}
# Rough steps per episode, for scheduling the longest sessions first and for the time estimate.
_STEPS_GUESS = {("cartpole", "coach"): 3500, ("cartpole", "tamer"): 300,
                ("cartpole", "actamer"): 300, ("cartpole", "sarsa"): 400}
_DRIBBLE_STEPS_GUESS = 450
_CAMERA_COST = 25.0  # a rendered and recognised frame costs tens of times a keyboard step


@dataclass(frozen=True)
class Design:
    """How many subjects, trials, runs and episodes make Table 1 (the paper's by default).

    The paper (Sect. 4): dribbling, 10 subjects with COACH, TAMER and ACTAMER by keyboard;
    cart-pole, 15 subjects first by keyboard then by hand gestures; each subject's last two of
    four trials count; 50 SARSA runs; interactive cart-pole runs end at episode 150, SARSA
    converges by episode 500. The paper does not say how long its dribbling runs were (Fig. 3);
    50 episodes covers SARSA's EC of 21 more than twice.
    """

    name: str = "paper"
    """Label written into experiment.json and table1.md."""
    trials: int = 2
    """Counted trials per subject and learner (the paper's trials 3 and 4)."""
    dribble_subjects: int = 10
    """Simulated subjects on dribbling."""
    dribble_episodes: int = 50
    """Episodes of an interactive dribbling session."""
    dribble_sarsa_runs: int = 50
    """SARSA runs on dribbling."""
    dribble_sarsa_episodes: int = 50
    """Episodes of a SARSA dribbling run."""
    cartpole_subjects: int = 15
    """Simulated subjects on cart-pole with the keyboard."""
    cartpole_episodes: int = 150
    """Episodes of an interactive cart-pole session (keyboard)."""
    camera_subjects: int = 15
    """Simulated subjects on cart-pole with hand gestures (the first ones of the keyboard's)."""
    camera_episodes: int = 150
    """Episodes of an interactive cart-pole session (hand gestures)."""
    cartpole_sarsa_runs: int = 50
    """SARSA runs on cart-pole (one set, shown in both cart-pole columns as in the paper)."""
    cartpole_sarsa_episodes: int = 500
    """Episodes of a SARSA cart-pole run."""
    max_steps: int | None = None
    """Step cap per episode; None keeps the envs' own (5,000 for cart-pole, the optimum)."""
    camera_max_steps: int | None = None
    """Step cap per episode of the hand-gesture column (None: as ``max_steps``). Every camera
    step renders and recognises frames, so a small design may cap these episodes shorter."""
    after_end_s: float = 0.8
    """How long a subject's reaction to the end of an episode still counts (the fall they have
    just seen), credited to the episode's last steps: the upper end of the learners' credit
    window (0.2-0.8 s), within the 1 s reset between episodes. People in the paper saw the pole
    fall and pressed; without it a policy that fails within a reaction time gets no feedback."""
    seed: int = 0
    """Root of every session's seed."""
    population_seed: int = 0
    """Seed of the simulated subject population."""
    plot_every: int = 25
    """Each session redraws its curve.png every this many episodes (and at its end)."""

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "name":
                ok, expected = isinstance(value, str) and bool(value), "a non-empty str"
            elif f.name == "after_end_s":
                ok = isinstance(value, (int, float)) and not isinstance(value, bool) and 0 <= value <= 1.0
                expected = "a number of seconds in [0, 1] (the reset between episodes)"
            elif f.name in ("max_steps", "camera_max_steps"):
                ok = value is None or (isinstance(value, int) and not isinstance(value, bool) and value >= 1)
                expected = "None or an int >= 1"
            else:
                low = 0 if f.name.endswith(("subjects", "runs")) or "seed" in f.name else 1
                ok = isinstance(value, int) and not isinstance(value, bool) and value >= low
                expected = f"an int >= {low}"
            if not ok:
                raise ValueError(f"The '{f.name}' field of Design must be {expected}. Got {value!r} instead.")

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict, where: str = "Design") -> "Design":
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ValueError(f"{where}: unknown design field(s) {unknown}; expected some of {sorted(names)}.")
        return cls(**data)


DESIGNS: dict[str, Design] = {
    "paper": Design(),
    # A few subjects and fewer episodes: still every column, learner and metric (a few minutes).
    "quick": Design(
        name="quick", trials=1,
        dribble_subjects=3, dribble_episodes=15, dribble_sarsa_runs=4, dribble_sarsa_episodes=30,
        cartpole_subjects=4, cartpole_episodes=40, camera_subjects=2, camera_episodes=15,
        cartpole_sarsa_runs=4, cartpole_sarsa_episodes=150, camera_max_steps=1000, plot_every=10,
    ),
    # CI: the whole machinery on sessions of a few short episodes (seconds).
    "tiny": Design(
        name="tiny", trials=1,
        dribble_subjects=1, dribble_episodes=2, dribble_sarsa_runs=1, dribble_sarsa_episodes=2,
        cartpole_subjects=1, cartpole_episodes=3, camera_subjects=1, camera_episodes=2,
        cartpole_sarsa_runs=1, cartpole_sarsa_episodes=3, max_steps=60, plot_every=50,
    ),
}
"""Named designs: "paper" (Table 1 at full scale), "quick" (``--quick``), "tiny" (CI tests)."""


@dataclass(frozen=True)
class PlannedSession:
    """One session of an experiment: where it goes and what it is."""

    key: str
    """Folder under ``<experiment>/sessions/``, e.g. ``cartpole-camera/coach/s03-t2``."""
    columns: tuple[str, ...]
    """The Table 1 columns the session counts in (SARSA cart-pole: both cart-pole columns)."""
    learner: str
    subject: int | None
    """Simulated subject (None for SARSA)."""
    trial: int
    """Trial of the subject (1-based), or the SARSA run number (1-based)."""
    config: SessionConfig
    cost: float = 1.0
    """Rough relative cost (episodes x expected steps), for ordering and the time estimate."""


@dataclass(frozen=True)
class ChannelSpec:
    """How to build a session's channel factory anywhere (a Dask worker too): a dotted path and kwargs.

    ``import_module(module).<attr>(config, **kwargs)`` is called once per session with its
    `SessionConfig` (subject, seed, env) and must return that session's channel factory,
    ``factory(bus, seed_sequence) -> FeedbackChannel`` (called once per episode). The spec is
    plain data, so it pickles and travels to workers, where the heavy parts (a recogniser
    model, a renderer) are built.

    Parameters
    ----------
    target : str
        ``"package.module:attribute"``, e.g. ``"handcoach.gestures.camera_channel:..."``.
    kwargs : dict
        Keyword arguments of the target, JSON-ready.
    """

    target: str
    kwargs: dict = field(default_factory=dict)

    def __post_init__(self):
        module, sep, attr = self.target.partition(":") if isinstance(self.target, str) else ("", "", "")
        if not (sep and module and attr):
            raise ValueError(
                f"The 'target' of ChannelSpec must be 'package.module:attribute'. Got {self.target!r} instead."
            )
        if not isinstance(self.kwargs, dict):
            raise ValueError(f"The 'kwargs' of ChannelSpec must be a dict. Got {self.kwargs!r} instead.")

    def build(self, config: SessionConfig) -> Callable:
        """Import the target and call it with ``config`` and the kwargs: the channel factory."""
        module, _, attr = self.target.partition(":")
        try:
            obj = importlib.import_module(module)
            for part in attr.split("."):
                obj = getattr(obj, part)
        except (ImportError, AttributeError) as exc:
            raise ValueError(f"Cannot import the channel factory {self.target!r}: {exc}") from None
        factory = obj(config, **self.kwargs)
        if not callable(factory):
            raise TypeError(f"{self.target}(config, **kwargs) must return a callable channel factory. Got {factory!r}.")
        return factory


class ExperimentError(RuntimeError):
    """Some sessions of an experiment failed; the message names their folders and the first error.

    ``run`` holds what `run_sessions` returns otherwise (counts and times).
    """

    run: dict = {}


# ----------------------------------------------------------------------------- the plan
def _seed(*key: int) -> int:
    root, *spawn = key
    return int(np.random.SeedSequence(root, spawn_key=tuple(spawn)).generate_state(1)[0])


def _learner_seed_param(learner: str) -> bool:
    from .base import _class_of

    return "seed" in inspect.signature(_class_of(learner, "plan_table1").__init__).parameters


def plan_table1(design: Design | str = "paper", columns: Iterable[str] | None = None,
                learners: Sequence[str] = INTERACTIVE + ("sarsa",)) -> list[PlannedSession]:
    """The sessions of Table 1 for ``design`` (a `Design` or a name in `DESIGNS`).

    Parameters
    ----------
    design : Design or str
    columns : iterable of str, optional
        Subset of `COLUMNS` (default all). SARSA cart-pole sessions are planned once for either
        cart-pole column.
    learners : sequence of str
        Subset of coach, tamer, actamer, sarsa.

    Returns
    -------
    list of PlannedSession
        In a fixed order (column, learner, subject, trial); keys are unique.
    """
    if isinstance(design, str):
        if design not in DESIGNS:
            raise ValueError(f"Unknown design {design!r}. Choose one of: {', '.join(DESIGNS)}.")
        design = DESIGNS[design]
    if not isinstance(design, Design):
        raise TypeError(f"design must be a Design or a name. Got {type(design).__name__} instead.")
    columns = list(COLUMNS) if columns is None else list(columns)
    for c in columns:
        if c not in COLUMNS:
            raise ValueError(f"Unknown Table 1 column {c!r}. Choose from: {', '.join(COLUMNS)}.")
    for name in learners:
        if name not in _LEARNER_KEY:
            raise ValueError(f"Unknown learner {name!r}. Choose from: {', '.join(_LEARNER_KEY)}.")
    d = design
    base = dict(max_steps=d.max_steps, population_seed=d.population_seed, plot_every=d.plot_every)
    per_column = {
        "dribble": (d.dribble_subjects, d.dribble_episodes),
        "cartpole-keyboard": (d.cartpole_subjects, d.cartpole_episodes),
        "cartpole-camera": (d.camera_subjects, d.camera_episodes),
    }
    sarsa = {"dribble": (d.dribble_sarsa_runs, d.dribble_sarsa_episodes),
             "cartpole": (d.cartpole_sarsa_runs, d.cartpole_sarsa_episodes)}
    planned: list[PlannedSession] = []
    sarsa_done: set[str] = set()
    for column in (c for c in COLUMNS if c in columns):
        env, channel, _ = COLUMNS[column]
        p = _PROBLEM_KEY[env]
        n_subjects, episodes = per_column[column]
        steps = _DRIBBLE_STEPS_GUESS if env == "dribble" else None
        column_base = dict(base, after_end_s=float(d.after_end_s))
        if channel == "camera" and d.camera_max_steps is not None:
            column_base["max_steps"] = d.camera_max_steps
        for learner in (x for x in INTERACTIVE if x in learners):
            seeded = _learner_seed_param(learner)
            per_step = steps or _STEPS_GUESS[(env, learner)]
            if column_base["max_steps"] is not None:
                per_step = min(per_step, column_base["max_steps"])
            cost = episodes * per_step * (_CAMERA_COST if channel == "camera" else 1.0)
            for s in range(n_subjects):
                for k in range(1, d.trials + 1):
                    params = {"seed": _seed(d.seed, p, 2, s, k, _LEARNER_KEY[learner])} if seeded else {}
                    cfg = SessionConfig(env=env, learner=learner, learner_params=params, subject=s,
                                        seed=_seed(d.seed, p, 0, s, k), episodes=episodes,
                                        channel=channel, **column_base)
                    planned.append(PlannedSession(f"{env}-{channel}/{learner}/s{s:02d}-t{k}", (column,),
                                                  learner, s, k, cfg, cost))
        if "sarsa" in learners and env not in sarsa_done:
            sarsa_done.add(env)
            runs, episodes = sarsa[env]
            in_columns = tuple(c for c in COLUMNS if COLUMNS[c][0] == env)
            seeded = _learner_seed_param("sarsa")
            cost = episodes * (steps or _STEPS_GUESS[(env, "sarsa")])
            for r in range(1, runs + 1):
                params = {"seed": _seed(d.seed, p, 2, r, 0, _LEARNER_KEY["sarsa"])} if seeded else {}
                cfg = SessionConfig(env=env, learner="sarsa", learner_params=params, subject=None,
                                    seed=_seed(d.seed, p, 1, r), episodes=episodes, **base)
                planned.append(PlannedSession(f"{env}/sarsa/r{r:02d}", in_columns, "sarsa", None, r, cfg, cost))
    return planned


# ----------------------------------------------------------------------------- status
def session_status(folder, config: SessionConfig) -> str:
    """``"done"``, ``"partial"`` (started: resume it) or ``"new"`` for a session folder.

    Raises
    ------
    ValueError
        The folder holds a session of another config (other than a shorter run of this one,
        which is ``"partial"``: it is continued to ``config.episodes``), or is not a session.
    """
    from .session import load_session_config

    folder = Path(folder)
    if not folder.exists() or (folder.is_dir() and not any(folder.iterdir())):
        return "new"
    if folder.is_dir() and not (folder / "config.json").exists() and not any(p.is_file() for p in folder.rglob("*")):
        # Killed while the session created its folders, before config.json: nothing to keep.
        shutil.rmtree(folder)
        return "new"
    stored = load_session_config(folder)  # SessionResumeError (a ValueError) names the file
    a, b = _comparable(stored), _comparable(config)
    if a != b:
        diffs = [f"{k}: folder has {a.get(k)!r}, planned {b.get(k)!r}" for k in sorted(a) if a.get(k) != b.get(k)]
        raise ValueError(
            f"{folder}: holds a session of another experiment design ({'; '.join(diffs)}). "
            "Use another --out folder, or the options that made it."
        )
    summary = folder / "summary.json"
    if summary.is_file() and stored.episodes >= config.episodes:
        try:
            data = json.loads(summary.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError):
            return "partial"
        if data.get("complete") and int(data.get("episodes", 0)) >= config.episodes:
            return "done"
    return "partial"


def _comparable(config: SessionConfig) -> dict:
    d = json.loads(json.dumps(config.to_dict()))
    d.pop("episodes")
    d.pop("plot_every")  # how often a curve is redrawn changes nothing a session computes
    return d


# ----------------------------------------------------------------------------- running
def _run_one(key: str, config: dict, folder: str, channel: dict | None) -> dict:
    """Run (or resume) one session; plain data in and out so that it travels to any worker."""
    t0, c0 = time.perf_counter(), time.thread_time()
    try:
        from .session import run_session

        cfg = SessionConfig.from_dict(config)
        factory = ChannelSpec(**channel).build(cfg) if channel else None
        status = session_status(folder, cfg)
        if status != "done":
            run_session(cfg, folder, channel_factory=factory, resume=status == "partial", progress=False)
        return {"key": key, "ok": True, "wall_s": time.perf_counter() - t0,
                "cpu_s": time.thread_time() - c0, "status": status}
    except Exception as exc:  # reported with its folder; the other sessions go on
        return {"key": key, "ok": False, "wall_s": time.perf_counter() - t0, "cpu_s": time.thread_time() - c0,
                "error": f"{type(exc).__name__}: {exc}", "traceback": traceback.format_exc()}


def run_sessions(sessions: Sequence[PlannedSession], out, *, channels: dict[str, ChannelSpec] | None = None,
                 workers: int = 1, scheduler=None, progress: bool = True) -> dict:
    """Run every session of ``sessions`` that is not finished in ``out/sessions``.

    Parameters
    ----------
    sessions : sequence of PlannedSession
    out : path-like
        The experiment folder.
    channels : dict, optional
        Channel name -> `ChannelSpec`, for sessions whose ``config.channel`` is not the
        keyboard (``{"camera": ChannelSpec("handcoach.gestures...:...", {...})}``).
    workers : int, default 1
        Worker processes (joblib); 1 runs the sessions in this process. Ignored with a scheduler.
    scheduler : str or distributed.Client, optional
        Address of a Dask distributed scheduler (``"tcp://host:8786"``), or a Client: the
        sessions run on its workers, which must see ``out`` at the same path.
    progress : bool
        A tqdm bar over the sessions with the time left (weighted by each session's cost).

    Returns
    -------
    dict
        ``{"planned", "kept", "ran", "wall_s", "cpu_s"}``: counts, this call's wall time and the
        CPU time its sessions used (``timing.jsonl`` in ``out`` has one line per session).

    Raises
    ------
    ValueError
        Before anything runs: a session needs a channel that ``channels`` lacks, or a folder
        holds a session of another design.
    ExperimentError
        After all sessions ran: the ones that failed, with the first traceback.
    """
    out = Path(out)
    channels = dict(channels or {})
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"The 'workers' parameter must be an int >= 1. Got {workers!r} instead.")
    for ch in {s.config.channel for s in sessions} - {"keyboard"} - set(channels):
        raise ValueError(
            f"Sessions on the {ch!r} channel need a channel factory: pass channels={{{ch!r}: ChannelSpec(...)}}."
        )
    keys = [s.key for s in sessions]
    if len(set(keys)) != len(keys):
        raise ValueError("The planned sessions' keys must be unique (two sessions would share a folder).")
    pending = []
    for s in sessions:
        folder = out / "sessions" / s.key
        if session_status(folder, s.config) != "done":
            pending.append(s)
    kept = len(sessions) - len(pending)
    # In rounds: the first session of every (column, learner), then the second, ...; a run stopped
    # early (a shared machine, a deadline) then has every row of the table. Longest first within
    # a round, so that the workers end a round together.
    rank, seen = {}, Counter()
    for s in sessions:
        rank[s.key] = seen[(s.columns, s.learner)]
        seen[(s.columns, s.learner)] += 1
    pending.sort(key=lambda s: (rank[s.key], -s.cost))
    calls = [(s.key, s.config.to_dict(), str(out / "sessions" / s.key),
              None if s.config.channel == "keyboard" else asdict(channels[s.config.channel]))
             for s in pending]
    cost = {s.key: s.cost for s in pending}
    t0 = time.perf_counter()
    bar = None
    if progress and pending:
        from tqdm.auto import tqdm

        # The bar advances by each session's estimated cost, so the time left weighs a long
        # cart-pole COACH session more than a short TAMER one.
        bar = tqdm(total=sum(cost.values()), dynamic_ncols=True,
                   bar_format="{desc} {percentage:3.0f}%|{bar}| [{elapsed}<{remaining}]")
        bar.set_description_str(f"sessions 0/{len(pending)} ({kept} kept)")
    failures, done, cpu = [], 0, 0.0
    out.mkdir(parents=True, exist_ok=True)
    try:
        for result in _execute(calls, workers, scheduler):
            done += 1
            cpu += result["cpu_s"]
            _log_timing(out, result)
            if not result["ok"]:
                failures.append(result)
            if bar is not None:
                bar.set_description_str(f"sessions {done}/{len(pending)} ({kept} kept"
                                        + (f", {len(failures)} failed)" if failures else ")"), refresh=False)
                bar.update(cost[result["key"]])
    finally:
        if bar is not None:
            bar.close()
    info = {"planned": len(sessions), "kept": kept, "ran": len(pending), "wall_s": time.perf_counter() - t0,
            "cpu_s": cpu}
    if failures:
        first = failures[0]
        names = ", ".join(str(out / "sessions" / f["key"]) for f in failures[:5])
        more = f" and {len(failures) - 5} more" if len(failures) > 5 else ""
        error = ExperimentError(
            f"{len(failures)} of {len(pending)} sessions failed ({names}{more}); the others are "
            f"kept, rerun to retry. First error: {first['error']}\n{first['traceback']}"
        )
        error.run = info
        raise error
    return info


def _log_timing(out: Path, result: dict) -> None:
    """Append a session's wall and CPU time to ``out/timing.jsonl`` (what a run cost, for the record)."""
    line = {"key": result["key"], "ok": result["ok"], "wall_s": round(result["wall_s"], 3),
            "cpu_s": round(result["cpu_s"], 3), "status": result.get("status")}
    with open(out / "timing.jsonl", "a", encoding="utf-8") as fh:
        fh.write(json.dumps(line) + "\n")


def _execute(calls: list[tuple], workers: int, scheduler):
    """Yield each call's result as it finishes: here, in joblib processes, or on Dask."""
    if not calls:
        return
    if scheduler is not None:
        yield from _execute_dask(calls, scheduler)
    elif workers == 1 or len(calls) == 1:
        for call in calls:
            yield _run_one(*call)
    else:
        from joblib import Parallel, delayed

        # One BLAS thread per worker: the learners' vectors are small and the cores are few.
        parallel = Parallel(n_jobs=workers, backend="loky", return_as="generator_unordered",
                            batch_size=1, pre_dispatch="n_jobs", inner_max_num_threads=1)
        with warnings.catch_warnings():
            # Between sessions loky replaces a worker whose memory grew (the camera's sprite
            # caches do) and goes on with a fresh one; nothing is lost, the warning only alarms.
            warnings.filterwarnings("ignore", message="A worker stopped while some jobs", category=UserWarning)
            yield from parallel(delayed(_run_one)(*call) for call in calls)


def _execute_dask(calls, scheduler):
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise ValueError("--scheduler needs Dask distributed: pip install 'handcoach[dask]'.") from None
    own = not isinstance(scheduler, Client)
    try:
        client = Client(scheduler) if own else scheduler
    except (OSError, TimeoutError, ValueError) as exc:
        raise ValueError(f"Cannot reach the Dask scheduler at {scheduler!r}: {exc}") from None
    try:
        futures = [client.submit(_run_one, *call, key=f"handcoach-session-{call[0]}-{os.getpid()}", pure=False)
                   for call in calls]
        for future in as_completed(futures):
            yield future.result()
    finally:
        if own:
            client.close()


def design_file(out, design: Design, channels: dict[str, ChannelSpec] | None = None) -> Path:
    """Write ``out/experiment.json`` for ``design``, or check that the one there matches.

    ``channels`` (the specs of the non-keyboard channels, e.g. which gesture model) are
    recorded beside the design, for the record; they are not compared.

    Raises
    ------
    ValueError
        The folder holds an experiment of another design (the message lists the differences).
    """
    out = Path(out)
    path = out / "experiment.json"
    meta = {"format": "handcoach-experiment", "format_version": 1, "design": design.to_dict(),
            "channels": {}}
    if path.is_file():
        try:
            meta = json.loads(path.read_text(encoding="utf-8"))
            stored = meta["design"]
        except (OSError, UnicodeDecodeError, json.JSONDecodeError, KeyError, TypeError) as exc:
            raise ValueError(f"{path}: not a handcoach experiment file ({exc}).") from None
        given = design.to_dict()
        if stored != given:
            diffs = [f"{k}: {stored.get(k)!r} there, {given[k]!r} asked" for k in given if stored.get(k) != given[k]]
            raise ValueError(
                f"{path}: this folder holds the {stored.get('name')!r} experiment, not this one "
                f"({'; '.join(diffs)}). Use another --out, or the same options as before."
            )
        if not channels:
            return path
    out.mkdir(parents=True, exist_ok=True)
    meta.setdefault("channels", {}).update({k: asdict(v) for k, v in (channels or {}).items()})
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(meta, indent=1) + "\n", encoding="utf-8")
    os.replace(tmp, path)
    return path

