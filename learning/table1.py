"""Table 1 and Figs. 3-4 from an experiment folder: EC and AP per column and learner, with spread.

Per session (episodes.csv of each finished session folder; the performance column of its
problem: cart-pole steps balanced, dribbling the average reward per step as the paper reports):

- AP: mean of the last five episodes (the paper's definition);
- EC: :func:`~handcoach.learning.metrics.episodes_to_threshold`, the first episode k whose
  mean over episodes k..k+4 reaches 90 % of the session's AP (robust to one bad episode);
- EC band: :func:`~handcoach.learning.metrics.episodes_to_convergence`, the first episode from
  which every episode stays within 10 % of AP (strict; undefined if the curve never settles).

Per column and learner: median and interquartile range (IQR, 25-75 %) over the sessions, and the
sessions counted. ``table1.csv`` holds the numbers only, so the same sessions give the same file
however they were run; ``table1.md`` adds the paper's values, the run's timing and a discussion.
"""
from __future__ import annotations

import csv
import io
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from .experiments import COLUMNS, PlannedSession, session_status
from .metrics import average_performance, episodes_to_convergence, episodes_to_threshold
from .session_io import SessionFolder

__all__ = ["PAPER_TABLE1", "SessionRecord", "collect_records", "plot_fig3", "plot_fig4",
           "summarise", "write_table1"]

PAPER_TABLE1: dict[str, dict[str, tuple[float, float]]] = {
    "dribble": {"tamer": (11, 96.2), "actamer": (11, 93.8), "coach": (3, 104.8), "sarsa": (21, 91.6)},
    "cartpole-keyboard": {"tamer": (89, 188), "actamer": (68, 196), "coach": (25, 4317), "sarsa": (461, 1125)},
    "cartpole-camera": {"tamer": (40, 150), "actamer": (79, 166), "coach": (22, 3383), "sarsa": (461, 1125)},
}
"""The paper's Table 1: column -> learner -> (EC, AP)."""

LEARNER_ORDER = ("tamer", "actamer", "coach", "sarsa")  # the paper's row order
_LABEL = {"coach": "COACH", "tamer": "TAMER", "actamer": "ACTAMER", "sarsa": "SARSA(λ)"}
_COLOUR = {"coach": "tab:red", "tamer": "tab:blue", "actamer": "tab:green", "sarsa": "tab:grey"}
CSV_COLUMNS = (
    "column", "learner", "sessions", "planned", "ec_median", "ec_q25", "ec_q75",
    "ec_band_median", "ec_band_settled", "ap_median", "ap_q25", "ap_q75", "ap_mean",
    "ec_of_mean_curve", "paper_ec", "paper_ap",
)


@dataclass
class SessionRecord:
    """A finished session's curve and metrics."""

    key: str
    columns: tuple[str, ...]
    learner: str
    subject: int | None
    trial: int
    values: np.ndarray
    """Performance per episode (episode 1 first)."""
    ec: int
    ec_band: int | None
    ap: float
    wall_s: float
    """Wall time the session's episodes took (sum over its checkpoints' state files)."""


def collect_records(sessions: Sequence[PlannedSession], out) -> list[SessionRecord]:
    """Read every finished session of ``sessions`` in ``out/sessions`` (unfinished ones are left out)."""
    records = []
    for s in sessions:
        path = Path(out) / "sessions" / s.key
        if session_status(path, s.config) != "done":
            continue
        folder = SessionFolder(path)
        rows = folder.read_rows()[: s.config.episodes]
        values = np.array([float(r[s.config.performance]) for r in rows])
        wall = 0.0
        for r in rows:
            try:
                wall += float(json.loads(folder.state_path(r["episode"]).read_text())["wall_s"])
            except (OSError, ValueError, KeyError, TypeError):
                pass  # timing is informative only
        records.append(SessionRecord(
            s.key, s.columns, s.learner, s.subject, s.trial, values,
            ec=episodes_to_threshold(values), ec_band=episodes_to_convergence(values),
            ap=average_performance(values), wall_s=wall,
        ))
    return records


def _quartiles(x: Sequence[float]) -> tuple[float, float, float]:
    q25, q50, q75 = np.percentile(np.asarray(x, dtype=float), [25, 50, 75])
    return float(q50), float(q25), float(q75)


def summarise(records: Sequence[SessionRecord], sessions: Sequence[PlannedSession]) -> list[dict]:
    """One row per (column, learner) planned: the CSV_COLUMNS fields (None where no data)."""
    planned: dict[tuple[str, str], int] = {}
    for s in sessions:
        for c in s.columns:
            planned[(c, s.learner)] = planned.get((c, s.learner), 0) + 1
    rows = []
    for column in COLUMNS:
        for learner in LEARNER_ORDER:
            if (column, learner) not in planned:
                continue
            mine = [r for r in records if column in r.columns and r.learner == learner]
            paper_ec, paper_ap = PAPER_TABLE1[column][learner]
            row = dict.fromkeys(CSV_COLUMNS)
            row.update(column=column, learner=learner, sessions=len(mine),
                       planned=planned[(column, learner)], paper_ec=paper_ec, paper_ap=paper_ap)
            if mine:
                row["ec_median"], row["ec_q25"], row["ec_q75"] = _quartiles([r.ec for r in mine])
                row["ap_median"], row["ap_q25"], row["ap_q75"] = _quartiles([r.ap for r in mine])
                row["ap_mean"] = float(np.mean([r.ap for r in mine]))
                settled = [r.ec_band for r in mine if r.ec_band is not None]
                row["ec_band_settled"] = len(settled)
                # Unsettled sessions count as "after the last episode" so the median stays honest.
                n = min(len(r.values) for r in mine)
                band = [r.ec_band if r.ec_band is not None else n + 1 for r in mine]
                row["ec_band_median"] = float(np.median(band))
                curve = np.mean(np.stack([r.values[:n] for r in mine]), axis=0)
                row["ec_of_mean_curve"] = episodes_to_threshold(curve)
            rows.append(row)
    return rows


def _cell(value) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(round(value, 6))
    return str(value)


def table_csv(rows: Sequence[dict]) -> str:
    """``table1.csv`` text: the numbers only (no timings), so it is reproducible."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for row in rows:
        w.writerow([_cell(row[c]) for c in CSV_COLUMNS])
    return buf.getvalue()


def _num(x: float | None, big: bool) -> str:
    if x is None:
        return "–"
    if big:
        return f"{x:,.0f}"
    return f"{x:.1f}" if abs(x) < 1000 else f"{x:,.0f}"


def _spread(median, q25, q75, big: bool, integer: bool = False) -> str:
    if median is None:
        return "–"
    fmt = (lambda v: f"{v:.0f}") if integer else (lambda v: _num(v, big))
    return f"{fmt(median)} [{fmt(q25)}–{fmt(q75)}]"


def table_markdown(rows: Sequence[dict]) -> str:
    """The Table 1 comparison as a Markdown table (ours: median [IQR]; the paper's beside)."""
    lines = [
        "| problem / channel | learner | EC ours, median [IQR] | EC paper | AP ours, median [IQR] "
        "| AP paper | EC band (settled) | sessions |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for row in rows:
        big = row["column"] != "dribble"
        settled = "" if row["ec_band_settled"] is None else f" ({row['ec_band_settled']}/{row['sessions']})"
        band = "–" if row["ec_band_median"] is None else f"{row['ec_band_median']:.0f}{settled}"
        lines.append(
            f"| {COLUMNS[row['column']][2]} | {_LABEL[row['learner']]} "
            f"| {_spread(row['ec_median'], row['ec_q25'], row['ec_q75'], big, integer=True)} "
            f"| {row['paper_ec']:.0f} "
            f"| {_spread(row['ap_median'], row['ap_q25'], row['ap_q75'], big)} "
            f"| {_num(float(row['paper_ap']), big)} | {band} "
            f"| {row['sessions']}/{row['planned']} |"
        )
    return "\n".join(lines) + "\n"


def comparison(rows: Sequence[dict]) -> list[str]:
    """Sentences saying, column by column, whether COACH is ahead (AP highest, EC lowest)."""
    out = []
    for column in COLUMNS:
        mine = {r["learner"]: r for r in rows if r["column"] == column and r["ap_median"] is not None}
        if "coach" not in mine or len(mine) < 2:
            continue
        others = {k: v for k, v in mine.items() if k != "coach"}
        c = mine["coach"]
        best_ap = max(others, key=lambda k: others[k]["ap_median"])
        big = column != "dribble"
        head = COLUMNS[column][2]
        ap_ok = c["ap_median"] > others[best_ap]["ap_median"]
        ap_txt = (f"AP {_num(c['ap_median'], big)} vs {_num(others[best_ap]['ap_median'], big)} "
                  f"for {_LABEL[best_ap]}, the next best")
        # EC is how soon a curve settles at its own level: a curve that never rose settles at
        # once (EC 1) and says nothing about speed. EC is compared only with learners that got
        # to at least half of COACH's AP.
        if c["ap_median"] > 0:
            learners = {k: v for k, v in others.items() if v["ap_median"] >= 0.5 * c["ap_median"]}
        else:
            learners = dict(others)
        low = [k for k in LEARNER_ORDER if k in others and k not in learners]
        flat_txt = (f"; EC not compared with {', '.join(_LABEL[k] for k in low)}, below half of "
                    "COACH's AP" if low else "")
        if not learners:
            verdict = "ahead on AP" if ap_ok else "**not** ahead on AP"
            others_ec = ", ".join(f"{_LABEL[k]} {others[k]['ec_median']:.0f}"
                                  for k in LEARNER_ORDER if k in others)
            out.append(f"- {head}: COACH {verdict}; no other learner reached half of its AP, so EC "
                       f"(how soon a curve settles at its own level) compares unlike things ({ap_txt}; "
                       f"EC: COACH {c['ec_median']:.0f}, {others_ec}, each at its own level).")
            continue
        best_ec = min(learners, key=lambda k: learners[k]["ec_median"])
        ec_ok = c["ec_median"] < learners[best_ec]["ec_median"]
        ec_tie = c["ec_median"] == learners[best_ec]["ec_median"]
        ec_txt = f"EC {c['ec_median']:.0f} vs {learners[best_ec]['ec_median']:.0f} for {_LABEL[best_ec]}{flat_txt}"
        if ap_ok and ec_ok:
            out.append(f"- {head}: COACH ahead on both, as in the paper ({ap_txt}; {ec_txt}).")
        elif ap_ok and ec_tie:
            out.append(f"- {head}: COACH ahead on AP and level on EC ({ap_txt}; {ec_txt}).")
        else:
            lost = " and ".join(x for x, ok in (("AP", ap_ok), ("EC", ec_ok or ec_tie)) if not ok)
            level = " (level on EC)" if ec_tie else ""
            out.append(f"- {head}: COACH **not** ahead on {lost}{level} ({ap_txt}; {ec_txt}).")
    return out


def design_summary(design) -> str:
    """One sentence on what a design runs (for table1.md)."""
    d = design
    steps = "" if d.max_steps is None else f"; episodes capped at {d.max_steps} steps"
    if d.after_end_s:
        steps += f"; a subject's reaction up to {d.after_end_s:g} s after an episode ends still counts"
    if d.camera_max_steps is not None and d.camera_max_steps != d.max_steps:
        steps += f"; hand-gesture episodes capped at {d.camera_max_steps:,} steps"
    return (f"Dribbling: {d.dribble_subjects} subjects × {d.trials} trial(s), {d.dribble_episodes} "
            f"episodes; {d.dribble_sarsa_runs} SARSA runs × {d.dribble_sarsa_episodes} episodes. "
            f"Cart-pole: keyboard {d.cartpole_subjects} subjects × {d.trials} trial(s), "
            f"{d.cartpole_episodes} episodes; hand gestures {d.camera_subjects} subjects × "
            f"{d.trials} trial(s), {d.camera_episodes} episodes; {d.cartpole_sarsa_runs} SARSA runs × "
            f"{d.cartpole_sarsa_episodes} episodes (one set, in both cart-pole columns){steps}.")


def write_table1(out, sessions: Sequence[PlannedSession], *, design=None,
                 run_info: dict | None = None, notes: str = "") -> dict[str, Path]:
    """Write table1.csv, table1.md, fig3.png and fig4.png into ``out`` from its finished sessions.

    Parameters
    ----------
    out : path-like
        The experiment folder (sessions under ``out/sessions``).
    sessions : sequence of PlannedSession
        The plan (what counts, and how many were planned).
    design : Design, optional
        Named and summarised in table1.md.
    run_info : dict, optional
        ``{"wall_s", "ran", "kept", "where"}`` of the run that wrote the table (for table1.md).
    notes : str
        A paragraph of discussion appended to table1.md.

    Returns
    -------
    dict
        ``{"csv", "md", "fig3", "fig4"}`` -> path (figures only when their column has data).
    """
    out = Path(out)
    records = collect_records(sessions, out)
    rows = summarise(records, sessions)
    paths = {"csv": out / "table1.csv", "md": out / "table1.md"}
    _write(paths["csv"], table_csv(rows))
    md = [f"# Table 1 — simulated subjects ({design.name if design else 'experiment'} design)", ""]
    if design is not None:
        md += [design_summary(design), ""]
    md += [
          "EC: episodes to convergence (the first episode k whose mean over episodes k..k+4 "
          "reaches 90 % of the session's AP); AP: mean performance of the last 5 episodes (dribbling: average reward "
          "per step, eq. 8; cart-pole: steps balanced, 5,000 = the optimum). Ours: median and "
          "interquartile range over sessions (each simulated subject × trial, or SARSA run). "
          "EC band: first episode from which every episode stays within 10 % of AP (median; "
          "sessions that never settle count as one past the last episode), with how many settled.",
          "", table_markdown(rows), "## COACH against the others", ""]
    md += comparison(rows) or ["- No column has COACH and another learner finished yet."]
    if notes:
        md += ["", notes.strip()]
    if run_info:
        total = sum(r.wall_s for r in records)
        md += ["", "## This run", "",
               f"{len(records)} of {len(sessions)} planned sessions finished; this run ran "
               f"{run_info.get('ran', 0)} and kept {run_info.get('kept', 0)} in "
               f"{run_info.get('wall_s', 0) / 60:.1f} min wall time {run_info.get('where', '')}; "
               f"its sessions used {run_info.get('cpu_s', 0) / 60:.1f} min of CPU (the finished "
               f"sessions' episodes add up to {total / 60:.1f} min of one worker's wall time; "
               "timing.jsonl has each session's)." + _steal_note(run_info.get("steal"))]
    _write(paths["md"], "\n".join(md) + "\n")
    if any("dribble" in r.columns for r in records):
        paths["fig3"] = plot_fig3(records, out / "fig3.png")
    if any(c.startswith("cartpole") for r in records for c in r.columns):
        paths["fig4"] = plot_fig4(records, out / "fig4.png")
    return paths


def _write(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


# ----------------------------------------------------------------------------- figures
def _curves(ax, records: Sequence[SessionRecord], column: str, ylabel: str) -> None:
    for learner in ("coach", "tamer", "actamer", "sarsa"):
        mine = [r for r in records if column in r.columns and r.learner == learner]
        if not mine:
            continue
        n = min(len(r.values) for r in mine)
        v = np.stack([r.values[:n] for r in mine])
        x = np.arange(1, n + 1)
        lo, hi = np.percentile(v, [25, 75], axis=0)
        ax.fill_between(x, lo, hi, color=_COLOUR[learner], alpha=0.18, linewidth=0)
        ax.plot(x, v.mean(axis=0), color=_COLOUR[learner], linewidth=1.6,
                label=f"{_LABEL[learner]} (n={len(mine)})")
    ax.set_xlabel("episode")
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")


def _figure(path: Path, panels: list[tuple[str, str, str]], records, suptitle: str,
            log: bool = False) -> Path:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(panels), figsize=(6.4 * len(panels), 4.0), dpi=100, squeeze=False,
                             sharey=True)
    try:
        for ax, (column, title, ylabel) in zip(axes[0], panels):
            _curves(ax, records, column, ylabel)
            if log:  # 15 steps and 5,000 on one axis: the learners that stay low stay visible
                ax.set_yscale("log")
            ax.set_title(title, fontsize=10)
        fig.suptitle(suptitle, fontsize=11)
        fig.tight_layout()
        tmp = path.with_name(path.name + ".tmp")
        fig.savefig(tmp, format="png")
        os.replace(tmp, path)
    finally:
        plt.close(fig)
    return path


def plot_fig3(records: Sequence[SessionRecord], path) -> Path:
    """Fig. 3: dribbling learning curves, mean over sessions with the 25-75 % band."""
    return _figure(Path(path), [("dribble", "Ball dribbling (keyboard)", "average reward per step (eq. 8)")],
                   records, "Fig. 3 — mean over sessions, band: 25–75 % of sessions")


def plot_fig4(records: Sequence[SessionRecord], path) -> Path:
    """Fig. 4: cart-pole learning curves, keyboard and hand gestures side by side."""
    label = "steps balanced (log scale)"
    panels = [(c, COLUMNS[c][2], label) for c in ("cartpole-keyboard", "cartpole-camera")
              if any(c in r.columns and r.learner != "sarsa" for r in records)]
    return _figure(Path(path), panels or [("cartpole-keyboard", COLUMNS["cartpole-keyboard"][2], label)],
                   records, "Fig. 4 — mean over sessions, band: 25–75 % of sessions", log=True)


# ----------------------------------------------------------------------------- the whole thing
def run_table1(out, design="paper", *, columns=None, learners=None, channels=None, workers: int = 1,
               scheduler=None, progress: bool = True, notes: str | None = None,
               keep_checkpoints: int | None = None) -> dict:
    """Run Table 1's sessions (those of ``columns``) into ``out`` and write the table and figures.

    The table covers every column of the design whose sessions exist in ``out``, so columns can
    be run in separate calls (say the camera column later, on another machine).

    Parameters
    ----------
    out : path-like
        Experiment folder (created; ``experiment.json`` records the design).
    design : Design or str
        A `Design` or a name in `DESIGNS` ("paper", "quick", "tiny").
    columns : iterable of str, optional
        Columns to run now (default all of `COLUMNS`).
    learners : sequence of str, optional
        Learners to run now (default all four); the table shows the others' sessions found.
    channels : dict, optional
        ``{"camera": ChannelSpec(...)}`` for the hand-gesture column.
    workers, scheduler, progress
        See :func:`~handcoach.learning.experiments.run_sessions`.
    notes : str, optional
        Discussion for table1.md (default: the standing notes on simulated subjects).
    keep_checkpoints : int, optional
        Each session keeps the learner weights of every this many episodes and of its last;
        0 keeps all (default: `~handcoach.learning.experiments.KEEP_CHECKPOINTS`).

    Returns
    -------
    dict
        ``{"paths": {...}, "run": run_sessions' dict, "rows": summarised rows}``.

    Raises
    ------
    ExperimentError
        Some sessions failed (the table of the others is written first).
    """
    from .experiments import DESIGNS, KEEP_CHECKPOINTS, ExperimentError, design_file, plan_table1, run_sessions

    if isinstance(design, str):
        if design not in DESIGNS:
            raise ValueError(f"Unknown design {design!r}. Choose one of: {', '.join(DESIGNS)}.")
        design = DESIGNS[design]
    keep = KEEP_CHECKPOINTS if keep_checkpoints is None else keep_checkpoints
    plan = plan_table1(design, keep_checkpoints=keep)
    selected = list(COLUMNS) if columns is None else list(columns)
    some = {} if learners is None else {"learners": tuple(learners)}
    todo = plan_table1(design, selected, keep_checkpoints=keep, **some)
    design_file(out, design, channels)
    failure = None
    try:
        run = run_sessions(todo, out, channels=channels, workers=workers, scheduler=scheduler,
                           progress=progress)
    except ExperimentError as exc:
        failure, run = exc, dict(exc.run)
    run["where"] = (f"on the Dask cluster at {scheduler}" if scheduler is not None
                    else "in one process" if workers == 1 else f"with {workers} joblib worker processes")
    paths = write_table1(out, plan, design=design, run_info=run,
                         notes=NOTES if notes is None else notes)
    if failure is not None:
        raise failure
    records = collect_records(plan, out)
    return {"paths": paths, "run": run, "rows": summarise(records, plan)}


def _steal_note(steal) -> str:
    """What the hypervisor took while the run ran (see `runs._cpu_ticks`), as a sentence."""
    if steal is None:
        return ""
    return (f" While it ran, the hypervisor gave {100 * steal:.1f} % of this machine's CPU time to "
            "other guests (steal, /proc/stat): wall times on a shared VM vary with it.")


NOTES = """\
## Why the numbers differ from the paper's

These subjects are simulated (`handcoach.learning.teachers`), not the paper's 10 and 15 people,
and that moves every column in known directions:

- **The teacher knows the answer.** A simulated teacher's "right action" is the env's reference
  controller (an LQR on cart-pole, the speed rule on dribbling). A COACH teacher holds the arrow
  for sign(a* - a) whenever the action is off by more than its dead band, so the direction of a
  correction is wrong only on the teacher's mistake rate (2-8 % of presses). COACH therefore
  tends to reach the 5,000-step cap on cart-pole (AP 5,000 where people reached 4,317) when it
  learns at all; a session that does not learn in time stays near the start (tens of steps),
  which is why the spread of COACH's AP can be wide.
- **No practice, no fatigue beyond the model.** The paper counts each subject's trials 3 and 4,
  after two practice trials; a simulated subject neither improves with practice nor learns
  what the learner needs. Trials are repeats with new seeds (new starts, delays, lapses).
- **Evaluations are harder to give well at 50 Hz.** TAMER and ACTAMER hear reward/punishment
  once per key press, at most a few presses a second, with a 0.25-0.4 s reaction delay: on
  cart-pole they get feedback on a small fraction of the steps, and what they learn depends on
  the credit window (uniform 0.2-0.8 s) matching the teacher's delay. People in the paper did
  no better there (AP 150-196), but the exact level depends on the teacher model.
- **The reaction to a fall counts.** A simulated subject's feedback up to 0.8 s after an
  episode ends (the fall it has just seen) is credited to the episode's last steps, as a
  person's press at the fall would be. Without it, a policy that drops the pole within one
  reaction time (about 15 steps) never hears about it: on cart-pole TAMER then locks into the
  shortest episodes and some COACH sessions never start learning.
- **The hand-gesture channel is slower than the keys.** A gesture is held at least 0.5 s and
  changing gesture takes 0.3 s, so corrections come in fewer, longer holds than arrow-key
  presses, and the recogniser misses, delays or confuses some (a correction read with the wrong
  sign pushes the policy the wrong way); the learners credit gesture feedback 0.6-1.2 s back
  instead of 0.2-0.8 s, the keyboard's window moved by the channel's own delay. Each camera
  step also renders and recognises frames (about 0.3 s of CPU per simulated second here, a
  hundred times a keyboard step's cost), so smaller designs run that column with fewer trials
  or episodes.
- **SARSA(λ) meets our envs, not the paper's.** Its numbers depend on our cart-pole (40°
  failure angle, five force levels), our dribbling simulator (a MuJoCo rewrite of ref. [18])
  and the episodes it gets; the paper does not give its features' widths, α, λ or ε.
- **EC is defined here**, since the paper does not define it (see above); the strict "band"
  definition is given beside it and is much later for learners whose curves keep jumping.
"""
"""Standing discussion of where simulated subjects and the paper's people differ (table1.md)."""
