"""Experiments: the paper's Table 1 design as many independent, seeded sessions, run in parallel.

An experiment is a list of `PlannedSession`\\ s (a `SessionConfig` and the folder it goes to),
made from a `Design` by :func:`plan_table1`, and run by :func:`~handcoach.learning.runs.run_sessions` — one call of
:func:`~handcoach.learning.session.run_session` per session, in this process, in joblib worker
processes (``workers > 1``) or on a Dask distributed cluster (``scheduler=``). Everything a
session does follows from its config, so the table is the same whichever way it ran.

The experiment folder::

    experiment.json                    the Design (a rerun on the same folder must match it)
    timing.jsonl                       wall and CPU time of every session run, as they end
    sessions/dribble-keyboard/coach/s03-t1/     one session folder per (subject, trial) ...
    sessions/dribble/sarsa/r07/                 ... and per SARSA run (no teacher, no channel)
    table1.csv, table1.md, fig3.png, fig4.png   written by :mod:`handcoach.learning.table1`

Resuming: a session whose ``summary.json`` says complete is kept; a started one is resumed
from its last finished episode (the session folder's own resume); the rest run. A killed run
loses at most the episode each session in flight was playing.

Disk: each session keeps the learner weights of every `KEEP_CHECKPOINTS`-th episode and of its
last (``SessionConfig.keep_checkpoints``; ``plan_table1(keep_checkpoints=0)`` keeps all), and
every episode's small state file. Resuming needs the last only; the table and figures read
episodes.csv and the state files.

Seeds: the session seed of subject s, trial k on a problem is
``SeedSequence(design.seed, spawn_key=(problem, 0, s, k))``; SARSA run r's is
``(problem, 1, r)``. The learners of one subject-trial share the seed (the same episode starts
and the same teacher randomness: a paired comparison), and a subject's keyboard and camera
sessions share it too. Each learner's own random state is seeded from
``(problem, 2, s, k, learner)``.
"""
from __future__ import annotations

import inspect
import json
import os
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from .credit import UniformDelay
from .runs import ChannelSpec, ExperimentError, run_sessions, session_status
from .session import SessionConfig

__all__ = [
    "COLUMNS",
    "DESIGNS",
    "INTERACTIVE",
    "KEEP_CHECKPOINTS",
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

KEEP_CHECKPOINTS = 10
"""An experiment's sessions keep the learner weights of episodes 10, 20, ... and of the last
(`SessionConfig.keep_checkpoints`). Resuming reads the last only and Table 1 reads none, so
the rest are for looking at a policy part-way: every 10th gives 15 snapshots along a 150-episode
cart-pole session and 50 along a 500-episode SARSA run, for a tenth of the learner files' disk
(keeping every episode's, they were ~1.2 GB of the paper-scale table's 1.3 GB)."""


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
    camera_credit_s: tuple[float, float] | None = (0.6, 1.2)
    """Credit window (uniform, s) of the interactive learners in the hand-gesture column: the
    keyboard's 0.2-0.8 s moved later by the camera channel's own delay (forming the gesture,
    0.3 s, plus the recogniser's k = 4 frames at 30 fps; `CameraStudio.credit_window`). None
    keeps the learners' own. Measured with an oracle recogniser: with 0.2-0.8 s COACH learned
    for none of subjects 0-2, with 0.6-1.2 s for all three. (A `train-gestures --steady`
    model's 6-frame decoder puts the channel's own at 0.7-1.3 s; the designs keep 0.6-1.2.)"""
    after_end_s: float = 0.8
    """How long a subject's reaction to the end of an episode still counts (the fall they have
    just seen), credited to the episode's last steps: the upper end of the learners' credit
    window (0.2-0.8 s), within the 1 s reset between episodes. People in the paper saw the pole
    fall and pressed; without it a policy that fails within a reaction time gets no feedback."""
    seed: int = 0
    """Root of every session's seed."""
    population_seed: int = 0
    """Seed of the simulated subject population."""
    plot_every: int = 0
    """Each session redraws its curve.png every this many episodes and at its end (0: only at
    its end — a redraw costs 0.17 CPU-s, minutes over a paper-scale table)."""

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "name":
                ok, expected = isinstance(value, str) and bool(value), "a non-empty str"
            elif f.name == "after_end_s":
                ok = isinstance(value, (int, float)) and not isinstance(value, bool) and 0 <= value <= 1.0
                expected = "a number of seconds in [0, 1] (the reset between episodes)"
            elif f.name == "camera_credit_s":
                if isinstance(value, list):  # from JSON
                    value = tuple(value)
                    object.__setattr__(self, f.name, value)
                ok = value is None or (isinstance(value, tuple) and len(value) == 2
                                       and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
                                       and 0 <= value[0] < value[1])
                expected = "None or (low, high) seconds with 0 <= low < high"
            elif f.name in ("max_steps", "camera_max_steps"):
                ok = value is None or (isinstance(value, int) and not isinstance(value, bool) and value >= 1)
                expected = "None or an int >= 1"
            else:
                low = 0 if f.name.endswith(("subjects", "runs")) or "seed" in f.name or f.name == "plot_every" else 1
                ok = isinstance(value, int) and not isinstance(value, bool) and value >= low
                expected = f"an int >= {low}"
            if not ok:
                raise ValueError(f"The '{f.name}' field of Design must be {expected}. Got {value!r} instead.")

    def to_dict(self) -> dict:
        d = asdict(self)
        if d["camera_credit_s"] is not None:
            d["camera_credit_s"] = list(d["camera_credit_s"])  # as JSON has it
        return d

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
    # The hand-gesture column at the scale one 2-core machine affords in about an hour: the
    # paper's 15 subjects, one trial each, interactive cart-pole runs to episode 40 (where the
    # keyboard's COACH has long converged). Every camera step renders and recognises frames,
    # ~0.3 CPU-s per simulated second: the paper's 2 trials x 150 episodes would take ~30
    # CPU-hours once COACH balances the pole for 100 s an episode.
    "gestures40": Design(name="gestures40", trials=1, camera_episodes=40),
    # CI: the whole machinery on sessions of a few short episodes (seconds).
    "tiny": Design(
        name="tiny", trials=1,
        dribble_subjects=1, dribble_episodes=2, dribble_sarsa_runs=1, dribble_sarsa_episodes=2,
        cartpole_subjects=1, cartpole_episodes=3, camera_subjects=1, camera_episodes=2,
        cartpole_sarsa_runs=1, cartpole_sarsa_episodes=3, max_steps=60, plot_every=50,
    ),
}
"""Named designs: "paper" (Table 1 at full scale), "quick" (``--quick``), "gestures40" (the
hand-gesture column at a scale one machine affords), "tiny" (CI tests)."""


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


# ----------------------------------------------------------------------------- the plan
def _seed(*key: int) -> int:
    root, *spawn = key
    return int(np.random.SeedSequence(root, spawn_key=tuple(spawn)).generate_state(1)[0])


def _learner_seed_param(learner: str) -> bool:
    from .base import _class_of

    return "seed" in inspect.signature(_class_of(learner, "plan_table1").__init__).parameters


def plan_table1(design: Design | str = "paper", columns: Iterable[str] | None = None,
                learners: Sequence[str] = INTERACTIVE + ("sarsa",), *,
                keep_checkpoints: int = KEEP_CHECKPOINTS) -> list[PlannedSession]:
    """The sessions of Table 1 for ``design`` (a `Design` or a name in `DESIGNS`).

    Parameters
    ----------
    design : Design or str
    columns : iterable of str, optional
        Subset of `COLUMNS` (default all). SARSA cart-pole sessions are planned once for either
        cart-pole column.
    learners : sequence of str
        Subset of coach, tamer, actamer, sarsa.
    keep_checkpoints : int, default `KEEP_CHECKPOINTS`
        Each session keeps the learner weights of every this many episodes and of its last
        (0: every episode's). Not part of the design: a rerun may change it.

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
    if isinstance(keep_checkpoints, bool) or not isinstance(keep_checkpoints, int) or keep_checkpoints < 0:
        raise ValueError("The 'keep_checkpoints' parameter must be an int >= 0 (keep every Nth episode's "
                         f"learner weights and the last's; 0: all). Got {keep_checkpoints!r} instead.")
    d = design
    base = dict(max_steps=d.max_steps, population_seed=d.population_seed, plot_every=d.plot_every,
                keep_checkpoints=keep_checkpoints)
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
            delay = ({"delay": UniformDelay(*d.camera_credit_s).to_dict()}
                     if channel == "camera" and d.camera_credit_s is not None else {})
            per_step = steps or _STEPS_GUESS[(env, learner)]
            if column_base["max_steps"] is not None:
                per_step = min(per_step, column_base["max_steps"])
            cost = episodes * per_step * (_CAMERA_COST if channel == "camera" else 1.0)
            for s in range(n_subjects):
                for k in range(1, d.trials + 1):
                    params = {"seed": _seed(d.seed, p, 2, s, k, _LEARNER_KEY[learner])} if seeded else {}
                    params.update(delay)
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
        # a field added since the file was written counts as its default then
        defaults = Design().to_dict()
        stored = {**{k: v for k, v in defaults.items() if k not in stored}, **stored}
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

