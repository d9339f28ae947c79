"""Running an experiment's sessions: in this process, in joblib workers, or on a Dask cluster.

:func:`run_sessions` runs every planned session that is not finished, one
:func:`~handcoach.learning.session.run_session` call each, and reports progress over the
sessions with the time left. Sessions are independent and seeded, so the results do not depend
on where or in which order they ran. A `ChannelSpec` says how a worker builds a session's
feedback channel (the camera channel of ``handcoach.gestures``) without this part importing it.
"""
from __future__ import annotations

import importlib
import json
import os
import shutil
import time
import traceback
import warnings
from collections import Counter
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Sequence

from .session import SessionConfig

if TYPE_CHECKING:
    from .experiments import PlannedSession

__all__ = ["ChannelSpec", "ExperimentError", "run_sessions", "session_status"]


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
    d.pop("keep_checkpoints")  # nor which learner files are kept (a rerun may change it)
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
            # not fsynced per episode: an experiment's unit of loss is the session (a killed
            # worker loses nothing written), and the syncs cost minutes over a table
            run_session(cfg, folder, channel_factory=factory, resume=status == "partial", progress=False,
                        durable=False)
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
    ticks0 = _cpu_ticks()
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
            "cpu_s": cpu, "steal": _steal_fraction(ticks0, _cpu_ticks())}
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


def _cpu_ticks() -> tuple[int, int] | None:
    """``(all, steal)`` CPU ticks of the machine so far (Linux's /proc/stat), or None elsewhere.

    Steal is the time the hypervisor gave this virtual machine's CPUs to other guests: on a
    shared VM it decides wall times as much as the code does, so a run reports it."""
    try:
        with open("/proc/stat", encoding="ascii") as fh:
            fields = fh.readline().split()
        if fields[0] != "cpu":
            return None
        ticks = [int(v) for v in fields[1:9]]  # user nice system idle iowait irq softirq steal
    except (OSError, ValueError, IndexError):
        return None
    return sum(ticks), ticks[7]


def _steal_fraction(start, end) -> float | None:
    """The fraction of the machine's CPU time stolen between two `_cpu_ticks` readings."""
    if start is None or end is None or end[0] <= start[0]:
        return None
    return (end[1] - start[1]) / (end[0] - start[0])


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
