"""Training the recogniser from annotated clips (``handcoach train-gestures``).

Windows are cut the way the pipeline cuts them: every clip is run through `HandFinder`
(background subtraction, tracking), and on each sampled frame

- inside a segment: the window at the annotated box (if the clip has boxes) and every track's
  window that overlaps the hand (or, without boxes, the only track's window), labelled with
  the segment's gesture — so the SVMs see both clean and tracker-cut hands; tracks that do
  not touch the hand (other movers) are "none";
- outside every segment (away from its edges, where a pose may already show): every track's
  window, labelled "none";
- on clips without segments (no-hand footage): also windows at random boxes, labelled "none".

LBP histograms are computed once; the SVMs' ``C`` and the "none" ``threshold`` are chosen by
cross-validation grouped by clip (`GroupKFold`: no clip has frames on both sides), scored by
the balanced accuracy over the five gestures and none.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np
from sklearn.metrics import balanced_accuracy_score
from sklearn.model_selection import GroupKFold

from handcoach.gestures.classifier import GestureSVMs
from handcoach.gestures.descriptor import LBPTransformer
from handcoach.gestures.model_io import GestureModel
from handcoach.gestures.pipeline import HandFinder, RecognizerConfig
from handcoach.gestures.roi import box_iou

__all__ = ["TrainConfig", "collect_windows", "train_model"]

NONE = "none"


@dataclass(frozen=True)
class TrainConfig:
    """How `train_model` builds its training set and searches hyper-parameters."""

    recognizer: RecognizerConfig = field(default_factory=RecognizerConfig)
    """Stage settings of the recogniser being trained (saved into the model)."""
    C_grid: tuple = (0.01, 0.03, 0.1)
    """Candidate SVM regularisations."""
    threshold_grid: tuple = (-0.25, 0.0, 0.25, 0.5)
    """Candidate "none" thresholds on the best gesture score."""
    n_splits: int = 4
    """Cross-validation folds (grouped by clip; fewer if there are fewer clips)."""
    frame_step: int = 2
    """Use every n-th frame (neighbouring frames are near duplicates)."""
    edge_margin_s: float = 0.3
    """Frames this close to a segment's start or end give no "none" window."""
    min_overlap: float = 0.3
    """The tracker's window is a hand example when its IoU with the annotated box is at least this."""
    random_none_per_clip: int = 20
    """Random-box "none" windows per clip without segments."""
    lbp: dict = field(default_factory=dict)
    """Keyword parameters of `LBPTransformer` (P, R, method, grid)."""
    seed: int = 0
    """Seeds the random "none" boxes and the SVM solvers."""

    def __post_init__(self):
        for name in ("n_splits", "frame_step", "random_none_per_clip"):
            v = getattr(self, name)
            low = 2 if name == "n_splits" else (1 if name == "frame_step" else 0)
            if isinstance(v, bool) or not isinstance(v, int) or v < low:
                raise ValueError(f"The '{name}' field of TrainConfig must be an int >= {low}. Got {v!r} instead.")
        if not self.C_grid or any(not (isinstance(c, (int, float)) and c > 0) for c in self.C_grid):
            raise ValueError(f"The 'C_grid' field of TrainConfig must be numbers > 0. Got {self.C_grid!r} instead.")
        if not self.threshold_grid:
            raise ValueError("The 'threshold_grid' field of TrainConfig must hold at least one threshold.")


def _near_segment_edge(i, segments, margin_frames):
    return any(s.start - margin_frames <= i < s.end + margin_frames for s in segments)


def collect_windows(clips, config: TrainConfig | None = None, progress=None):
    """Run `HandFinder` over ``clips`` and cut labelled windows.

    Returns
    -------
    windows : (n, side, side) uint8
    labels : (n,) str — a gesture or "none"
    groups : (n,) int — index of the clip each window came from
    """
    config = config if config is not None else TrainConfig()
    rng = np.random.default_rng(config.seed)
    wins, labels, groups = [], [], []
    for ci, clip in enumerate(clips):
        ann = clip.annotation
        segments = ann.segments if ann is not None else ()
        boxes = {b.frame: b.as_xywh() for b in (ann.boxes if ann is not None else ())}
        margin = int(round(config.edge_margin_s * clip.fps))
        finder = HandFinder(config.recognizer)
        w, h = clip.frame_size
        random_frames = set()
        if not segments and config.random_none_per_clip:
            k = min(config.random_none_per_clip, clip.n_frames)
            random_frames = set(rng.choice(clip.n_frames, size=k, replace=False).tolist())
            random_frames = {f - f % config.frame_step for f in random_frames}

        def add(win, label):
            if win is not None:
                wins.append(win.copy())
                labels.append(label)
                groups.append(ci)

        for i, t, frame in clip.frames():
            obs = finder(frame, t)
            if progress is not None:
                progress.update(1)
            gesture = ann.gesture_at(i) if ann is not None else None
            if i % config.frame_step:
                continue
            if gesture is not None:
                box = boxes.get(i)
                if box is not None:
                    add(finder.window(box, restrict=False), gesture)
                for _, tbox, win in obs.tracks:
                    iou = 1.0 if box is None and len(obs.tracks) == 1 else box_iou(tbox, box)
                    if iou >= config.min_overlap:
                        add(win, gesture)
                    elif iou == 0.0:
                        add(win, NONE)  # another mover, away from the hand
            elif not _near_segment_edge(i, segments, margin):
                for _, _, win in obs.tracks:
                    add(win, NONE)
            if i in random_frames:
                side = float(rng.uniform(0.15, 0.5) * min(w, h))
                x, y = rng.uniform(0, w - side), rng.uniform(0, h - side)
                add(finder.window((x, y, side, side), restrict=False), NONE)
    n = len(wins)
    if n == 0:
        return np.zeros((0, 1, 1), np.uint8), np.zeros(0, str), np.zeros(0, int)
    return np.stack(wins), np.asarray(labels), np.asarray(groups)


def train_model(clips, config: TrainConfig | None = None, progress: bool = True, log=print) -> GestureModel:
    """Train the five SVMs on ``clips`` (list of `handcoach.datasets.Clip`).

    Parameters
    ----------
    clips : list of Clip
        Annotated clips; clips without segments give "none" windows.
    config : TrainConfig, optional
    progress : bool
        Show tqdm bars (window collection, cross-validation).
    log : callable
        Where the CV table and the summary are printed.

    Raises
    ------
    ValueError
        If the clips hold no gesture, or fewer than two clips (grouped CV needs two).
    """
    from tqdm.auto import tqdm

    config = config if config is not None else TrainConfig()
    clips = list(clips)
    if len(clips) < 2:
        raise ValueError(f"train_model needs at least 2 clips for cross-validation grouped by clip. Got {len(clips)}.")
    total = sum(c.n_frames for c in clips)
    with tqdm(total=total, desc="windows", unit="frame", disable=not progress) as bar:
        windows, y, groups = collect_windows(clips, config, progress=bar)
    present = sorted(set(y.tolist()) - {NONE})
    if not present:
        raise ValueError("train_model: the clips hold no gesture window (no segments, or the hand was never found).")
    if NONE not in y:
        raise ValueError("train_model: no 'none' window (frames outside segments or clips without gestures are needed).")
    side = config.recognizer.window_side
    descriptor = LBPTransformer(window_shape=(side, side), **config.lbp)
    X = descriptor.fit_transform(windows.reshape(len(windows), -1))
    counts = {g: int(np.sum(y == g)) for g in present + [NONE]}
    log(f"training windows: {len(y)} from {len(clips)} clips  " + "  ".join(f"{g}={n}" for g, n in counts.items()))

    n_groups = len(set(groups.tolist()))
    n_splits = min(config.n_splits, n_groups)
    cv = list(GroupKFold(n_splits=n_splits).split(X, y, groups)) if n_splits >= 2 else []
    results = []
    if cv:
        with tqdm(total=len(config.C_grid) * len(cv), desc="cross-validation", unit="fit",
                  disable=not progress) as bar:
            for C in config.C_grid:
                decisions = np.full((len(y), len(present)), np.nan)
                for train, test in cv:
                    clf = GestureSVMs(C=C, random_state=config.seed).fit(X[train], y[train])
                    s = clf.scores(X[test])
                    cols = [present.index(str(g)) for g in clf.gestures_]
                    decisions[np.ix_(test, cols)] = s
                    bar.update(1)
                decisions = np.nan_to_num(decisions, nan=-np.inf)
                for thr in config.threshold_grid:
                    best = decisions.argmax(axis=1)
                    pred = np.where(decisions.max(axis=1) >= thr, np.asarray(present)[best], NONE)
                    score = balanced_accuracy_score(y, pred)
                    results.append({"C": C, "threshold": thr, "balanced_accuracy": float(score)})
                bar.set_postfix(C=C, best=max(r["balanced_accuracy"] for r in results if r["C"] == C))
        log(f"cross-validation ({n_splits} folds grouped by clip), balanced accuracy over gestures + none:")
        for r in results:
            log(f"  C={r['C']:<6g} threshold={r['threshold']:<6g} {r['balanced_accuracy']:.3f}")
        # Ties (common on easy data): the higher threshold (fewer false alarms), then the smaller C.
        best = max(results, key=lambda r: (round(r["balanced_accuracy"], 3), r["threshold"], -r["C"]))
        C, thr = best["C"], best["threshold"]
        log(f"chosen: C={C:g} threshold={thr:g} (CV balanced accuracy {best['balanced_accuracy']:.3f})")
    else:
        C, thr = config.C_grid[0], config.threshold_grid[0]
    classifier = GestureSVMs(C=C, threshold=thr, random_state=config.seed).fit(X, y)
    info = {
        "clips": [str(c.path) for c in clips],
        "clip_windows": np.bincount(groups, minlength=len(clips)).tolist() if len(groups) else [0] * len(clips),
        "windows": counts,
        "cv": results,
        "C": C,
        "threshold": thr,
        "train_config": _config_dict(config),
    }
    return GestureModel(config.recognizer, descriptor, classifier, info)


def _config_dict(config):
    d = asdict(config)
    return {k: (list(v) if isinstance(v, tuple) else v) for k, v in d.items()}
