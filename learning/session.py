"""Teaching sessions: env + learner + feedback source + seed -> a session folder, written as it goes.

The step loop (:func:`~handcoach.learning.loop.run_episode`) and the feedback sources live in
:mod:`handcoach.learning.loop`; this module wires them into a session written to disk.

The session folder (see :mod:`handcoach.learning.session_io` for the formats)::

    config.json          the SessionConfig, env id, subject traits, package versions
    events.jsonl         every feedback taken: {"episode", "step", "t", "kind", "value", "source"}
    episodes.csv         one row per finished episode (episode,steps,return,feedbacks,...)
    checkpoints/         ep-NNNN.npz + ep-NNNN.json (learner) + ep-NNNN.state.json (session);
                         with ``keep_checkpoints = N`` the learner files of episodes N, 2N, ...
                         and the last only (the state files of all)
    curve.png            performance per episode (updated every few episodes)
    summary.json         EC and AP (both EC definitions) when the session ends

Determinism: episode e (1-based) draws its env seed, teacher and channel randomness from
``SeedSequence(seed, spawn_key=(e,))``; the learner's own random state is in its checkpoint.
So a resumed session writes the same ``episodes.csv`` as an unbroken one.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Callable

import numpy as np

from .features import RBFFeatures
from .feedback import FeedbackBus
from .loop import (
    ChannelFactory,
    EpisodeStats,
    FeedbackSource,
    NoSource,
    TeacherSource,
    keyboard_channel,
    run_episode,
)
from .metrics import average_performance, episodes_to_convergence, episodes_to_threshold
from .session_io import (
    EPISODE_COLUMNS,
    SessionFolder,
    SessionResumeError,
)
from .teachers import SimulatedTeacher, Traits, subject_traits

__all__ = [
    "ENVS",
    "EPISODE_COLUMNS",
    "NoSource",
    "PERFORMANCE",
    "SessionResumeError",
    "keyboard_channel",
    "EpisodeStats",
    "FeedbackSource",
    "Session",
    "SessionConfig",
    "SessionResult",
    "TeacherSource",
    "episode_seeds",
    "load_session_config",
    "run_episode",
    "run_session",
]

# Short names of the two problems -> Gymnasium ids (registered by ``import handcoach.sims``).
ENVS = {"cartpole": "handcoach/CartPole-v0", "dribble": "handcoach/Dribble-v0"}
# What "performance" means per problem (the column EC/AP and curve.png use): cart-pole is
# steps balanced (= the return); dribbling is the average reward per step, as the paper's
# Table 1 reports it (the return of a dribbling episode grows with its length, i.e. slowness).
PERFORMANCE = {"cartpole": "return", "dribble": "mean_reward"}
CHANNELS = ("keyboard", "camera")


@dataclass(frozen=True)
class SessionConfig:
    """Everything that makes a session what it is (written to ``config.json``).

    Two sessions with equal configs produce the same episodes, bit for bit.
    """

    env: str = "cartpole"
    """Problem: "cartpole" or "dribble" (or a full Gymnasium id)."""
    env_kwargs: dict = field(default_factory=dict)
    """Keyword arguments of ``gym.make`` (e.g. ``{"fail_angle_deg": 40.0}``)."""
    learner: str = "coach"
    """coach, tamer, actamer or sarsa."""
    learner_params: dict = field(default_factory=dict)
    """Constructor parameters of the learner, JSON-ready (defaults: the literature's)."""
    subject: int | None = 0
    """Simulated subject number (its traits come from ``subject_traits``); None: no teacher."""
    population_seed: int = 0
    """Seed of the simulated population ``subject`` is drawn from."""
    traits: dict | None = None
    """Explicit teacher traits overriding the subject's (field names of ``Traits``)."""
    seed: int = 0
    """Session seed: env starts, teacher and channel randomness, learner initialisation."""
    episodes: int = 30
    """Number of episodes to run (a resumed session may raise it)."""
    channel: str = "keyboard"
    """How the teacher's signal reaches the bus: "keyboard" or "camera" (needs a factory)."""
    source: str = "teacher"
    """Feedback source: "teacher" (simulated), or a name given with a ``source_factory``."""
    source_params: dict = field(default_factory=dict)
    """Parameters of a custom source (video path, model path, ...), JSON-ready."""
    max_steps: int | None = None
    """Step cap per episode; None keeps the env's own (5,000 for cart-pole)."""
    reset_pause_s: float = 1.0
    """Session-clock time between episodes (the reset a person watches)."""
    after_end_s: float = 0.0
    """How long feedback given after an episode's last step still counts (<= reset_pause_s):
    a person reacting to the fall they just saw. 0 (default): the reset cuts the reaction off."""
    plot_every: int = 5
    """Redraw ``curve.png`` every this many episodes (and at the end; 0: only at the end)."""
    keep_checkpoints: int = 0
    """Keep the learner weights (``checkpoints/ep-NNNN.npz`` + ``.json``) of episodes N, 2N,
    3N, ... and of the last episode; the others' are deleted once the next episode's are
    written. 0 (default; None means the same): every episode's. The state files
    (``ep-NNNN.state.json``) always stay. Changes nothing a session computes, so a resume may
    change it (config.json then records the new value)."""

    def __post_init__(self):
        def bad(name, expected):
            return ValueError(
                f"The '{name}' field of SessionConfig must be {expected}. "
                f"Got {getattr(self, name)!r} instead."
            )

        if not isinstance(self.env, str) or not self.env:
            raise bad("env", f"one of {sorted(ENVS)} or a Gymnasium id")
        if not isinstance(self.learner, str) or not self.learner:
            raise bad("learner", "a learner name (coach, tamer, actamer, sarsa)")
        for name in ("env_kwargs", "learner_params", "source_params"):
            if not isinstance(getattr(self, name), dict):
                raise bad(name, "a dict")
        if self.traits is not None and not isinstance(self.traits, dict):
            raise bad("traits", "None or a dict of Traits fields")
        if self.subject is not None and (
            isinstance(self.subject, bool) or not isinstance(self.subject, int) or self.subject < 0
        ):
            raise bad("subject", "None or an int >= 0")
        for name in ("seed", "population_seed"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise bad(name, "an int >= 0")
        if isinstance(self.episodes, bool) or not isinstance(self.episodes, int) or self.episodes < 1:
            raise bad("episodes", "an int >= 1")
        if self.channel not in CHANNELS:
            raise bad("channel", f"one of {CHANNELS}")
        if not isinstance(self.source, str) or not self.source:
            raise bad("source", "a source name")
        if self.max_steps is not None and (
            isinstance(self.max_steps, bool) or not isinstance(self.max_steps, int) or self.max_steps < 1
        ):
            raise bad("max_steps", "None or an int >= 1")
        if not (isinstance(self.reset_pause_s, (int, float)) and 0 <= self.reset_pause_s < math.inf):
            raise bad("reset_pause_s", "a number of seconds >= 0")
        if not (isinstance(self.after_end_s, (int, float)) and 0 <= self.after_end_s <= self.reset_pause_s):
            raise bad("after_end_s", f"a number of seconds in [0, reset_pause_s = {self.reset_pause_s}]")
        if isinstance(self.plot_every, bool) or not isinstance(self.plot_every, int) or self.plot_every < 0:
            raise bad("plot_every", "an int >= 0 (0: only at the end)")
        if self.keep_checkpoints is None:
            object.__setattr__(self, "keep_checkpoints", 0)  # one spelling of "all" in config.json
        if (isinstance(self.keep_checkpoints, bool) or not isinstance(self.keep_checkpoints, int)
                or self.keep_checkpoints < 0):
            raise bad("keep_checkpoints", "an int >= 0 (keep every Nth episode's learner weights and "
                                          "the last's; 0: every episode's)")

    @property
    def env_id(self) -> str:
        return ENVS.get(self.env, self.env)

    @property
    def performance(self) -> str:
        """The episodes.csv column that EC, AP and curve.png are computed on."""
        return PERFORMANCE.get(self.env, "return")

    def teacher_traits(self) -> Traits | None:
        """The simulated teacher's traits (None when the session has no simulated teacher)."""
        if self.traits is not None:
            return Traits.from_dict(self.traits)
        if self.subject is None:
            return None
        return subject_traits(self.subject, self.population_seed)

    def to_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def from_dict(cls, data: dict, where: str = "SessionConfig") -> "SessionConfig":
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ValueError(f"{where}: unknown config field(s) {unknown}; expected some of {sorted(names)}.")
        return cls(**data)


def episode_seeds(seed: int, episode: int) -> dict[str, np.random.SeedSequence]:
    """The seed sequences of episode ``episode`` (1-based): env, teacher, channel, learner."""
    env_ss, teacher_ss, channel_ss, learner_ss = np.random.SeedSequence(
        seed, spawn_key=(episode,)
    ).spawn(4)
    return {"env": env_ss, "teacher": teacher_ss, "channel": channel_ss, "learner": learner_ss}


# ----------------------------------------------------------------------------- sessions
@dataclass
class SessionResult:
    """A finished (or stopped) session: per-episode rows and the Table 1 metrics."""

    folder: Path
    rows: list[dict]
    performance: str
    ec: int | None = None
    ec_smoothed: int | None = None
    ap: float | None = None

    @property
    def returns(self) -> list[float]:
        return [float(r[self.performance]) for r in self.rows]


SourceFactory = Callable[["SessionConfig", FeedbackBus, object], FeedbackSource]
"""``factory(config, bus, learner) -> FeedbackSource``, replacing the simulated teacher."""


class Session:
    """One teaching session, written to ``out_dir`` as it goes.

    Parameters
    ----------
    config : SessionConfig
    out_dir : path-like
        The session folder. A fresh session needs it absent or empty.
    channel_factory : callable, optional
        ``factory(bus, seed_sequence) -> FeedbackChannel`` for the teacher's signal (default:
        the keyboard). Required for ``config.channel == "camera"``.
    source_factory : callable, optional
        ``factory(config, bus, learner) -> FeedbackSource``: feedback from somewhere other than
        a simulated teacher (a video replay through the recogniser, a live keyboard).
    env_factory : callable, optional
        ``factory(config) -> gymnasium.Env``; default ``gym.make(config.env_id, **env_kwargs)``.
    learner_factory : callable, optional
        ``factory(config, env) -> Learner``; default ``make_learner(config.learner, env,
        **config.learner_params)``. Resuming loads ``type(learner).load(checkpoint)``.

    Examples
    --------
    >>> cfg = SessionConfig(env="cartpole", learner="coach", subject=0, episodes=30)
    >>> result = Session(cfg, "/tmp/coach-s0").run()          # doctest: +SKIP
    >>> result.ec, result.ap                                    # doctest: +SKIP
    """

    def __init__(self, config: SessionConfig, out_dir, *, channel_factory: ChannelFactory | None = None,
                 source_factory: SourceFactory | None = None,
                 env_factory: Callable[[SessionConfig], object] | None = None,
                 learner_factory: Callable[[SessionConfig, object], object] | None = None,
                 durable: bool = True):
        if not isinstance(config, SessionConfig):
            raise TypeError(f"config must be a SessionConfig. Got {type(config).__name__} instead.")
        if config.channel == "camera" and channel_factory is None and source_factory is None:
            raise ValueError(
                "The 'camera' channel needs a channel_factory (handcoach.gestures provides it; "
                "the CLI wires it). Use channel='keyboard' for the signal without pixels."
            )
        if config.source != "teacher" and source_factory is None:
            raise ValueError(
                f"The feedback source {config.source!r} needs a source_factory; "
                "only 'teacher' (the simulated teacher) is built in."
            )
        self.config = config
        self.folder = SessionFolder(out_dir, durable=durable)
        self.channel_factory = channel_factory
        self.source_factory = source_factory
        self.env_factory = env_factory or _make_env
        self.learner_factory = learner_factory or _make_learner

    # -- building blocks
    def _make_source(self, bus, learner):
        cfg = self.config
        if self.source_factory is not None:
            return self.source_factory(cfg, bus, learner)
        kind = getattr(learner, "listens_to", None)
        traits = cfg.teacher_traits()
        if kind is None or traits is None:
            return NoSource()
        teacher = SimulatedTeacher(cfg.env_id, traits, np.random.default_rng(cfg.seed))
        return TeacherSource(teacher, bus, kind, self.channel_factory)

    # -- running
    def run(self, *, resume: bool = False, progress: bool = True,
            stop_after: int | None = None) -> SessionResult:
        """Run (or resume) the session to ``config.episodes`` episodes.

        Parameters
        ----------
        resume : bool
            Continue the session in the folder from its last complete episode. The folder's
            config must equal this one (``episodes`` may grow); otherwise nothing is touched.
        progress : bool
            Show a tqdm bar (one tick per episode, the last return beside it).
        stop_after : int, optional
            Stop after this many episodes in this call (tests and time-boxed runs).

        Raises
        ------
        SessionResumeError (a ValueError)
            The folder is not a session, holds another config, or a checkpoint is unreadable.
        """
        cfg = self.config
        folder = self.folder
        env = self.env_factory(cfg)
        try:
            learner = self.learner_factory(cfg, env)
            # The simulated person's traits go into config.json only when one teaches.
            teaches = cfg.source == "teacher" and getattr(learner, "listens_to", None) is not None
            traits = cfg.teacher_traits() if teaches else None
            if resume:
                state = folder.prepare_resume(cfg, type(learner))
                if state.learner is not None:
                    learner = state.learner
                done, t_next, rows = state.episode, state.t_next, state.rows
            else:
                folder.create(cfg, traits, learner=learner)
                done, t_next, rows = 0, 0.0, []
            dt = float(env.unwrapped.dt)
            bus = FeedbackBus()
            if isinstance(getattr(learner, "features", None), RBFFeatures):
                # Compiled features (and SARSA's step) ready before a live source starts its clock.
                from ._compiled import warm_up

                warm_up()
            source = self._make_source(bus, learner)
            perf = cfg.performance
            last = cfg.episodes if stop_after is None else min(cfg.episodes, done + stop_after)
            bar = None
            if progress and last > done:
                from tqdm.auto import tqdm

                bar = tqdm(total=cfg.episodes, initial=done, unit="ep",
                           desc=f"{cfg.learner} {cfg.env}", dynamic_ncols=True)
            try:
                with folder.event_log() as log:
                    for episode in range(done + 1, last + 1):
                        seeds = episode_seeds(cfg.seed, episode)
                        source.start_episode(episode, seeds, t_next)
                        wall = time.perf_counter()
                        try:
                            stats = run_episode(
                                env, learner, bus, source, episode=episode,
                                env_seed=int(seeds["env"].generate_state(1)[0]),
                                t0=t_next, dt=dt, max_steps=cfg.max_steps, on_feedback=log.write,
                                after_end_s=cfg.after_end_s,
                            )
                        finally:
                            source.end_episode()
                        wall = time.perf_counter() - wall
                        log.flush()
                        row = stats.row()
                        t_next = stats.t_end + cfg.reset_pause_s
                        folder.finish_episode(learner, row, t_next=t_next, wall_s=wall,
                                              keep_every=cfg.keep_checkpoints)
                        rows.append(row)
                        if bar is not None:
                            bar.set_postfix_str(f"{perf}={row[perf]:.4g} steps={row['steps']}")
                            bar.update(1)
                        if cfg.plot_every and episode % cfg.plot_every == 0:
                            folder.plot(cfg, [r[perf] for r in rows])
            finally:
                if bar is not None:
                    bar.close()
        finally:
            env.close()
        result = SessionResult(folder.path, rows, perf)
        if rows:
            values = result.returns
            result.ap = average_performance(values)
            result.ec = episodes_to_convergence(values)
            result.ec_smoothed = episodes_to_threshold(values)
            folder.plot(cfg, values, ec=result.ec, ap=result.ap)
            folder.write_summary(result, complete=len(rows) >= cfg.episodes)
        return result


def _make_learner(cfg: SessionConfig, env):
    import inspect

    from .base import LEARNERS, _class_of, _decode, make_learner

    params = {k: _decode(v) for k, v in cfg.learner_params.items()}
    if cfg.learner in LEARNERS and "seed" not in params:
        # A learner with randomness of its own (exploration, ties) is seeded from the session
        # seed unless the config says otherwise; its state then travels in the checkpoints.
        if "seed" in inspect.signature(_class_of(cfg.learner, "SessionConfig")).parameters:
            params["seed"] = int(np.random.SeedSequence(cfg.seed, spawn_key=(0,)).generate_state(1)[0])
    return make_learner(cfg.learner, env, **params)


def _make_env(cfg: SessionConfig):
    import gymnasium as gym

    import handcoach.sims  # noqa: F401  (registers the handcoach/ ids)

    kwargs = dict(cfg.env_kwargs)
    if cfg.max_steps is not None:
        kwargs.setdefault("max_episode_steps", cfg.max_steps)
    if cfg.env not in ENVS and "/" not in cfg.env:
        raise ValueError(f"Unknown env {cfg.env!r}. Choose one of: {', '.join(ENVS)}.")
    try:
        return gym.make(cfg.env_id, disable_env_checker=True, **kwargs)
    except gym.error.Error as exc:
        raise ValueError(f"Cannot make env {cfg.env_id!r} with {kwargs}: {exc}") from None


def run_session(config: SessionConfig, out_dir, channel_factory: ChannelFactory | None = None,
                resume: bool = False, *, progress: bool = True,
                source_factory: SourceFactory | None = None,
                stop_after: int | None = None, durable: bool = True) -> SessionResult:
    """Run a session into ``out_dir`` (see :class:`Session`); ``resume`` continues one.
    ``durable=False``: episodes are not fsynced (see `SessionFolder`)."""
    return Session(config, out_dir, channel_factory=channel_factory,
                   source_factory=source_factory, durable=durable).run(resume=resume, progress=progress,
                                                      stop_after=stop_after)



def load_session_config(folder) -> SessionConfig:
    """The `SessionConfig` stored in a session folder's config.json (to resume or replay it)."""
    f = SessionFolder(folder)
    return SessionConfig.from_dict(f.read_meta()["config"], where=str(f.config_path))
