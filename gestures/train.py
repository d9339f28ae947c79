"""Training the recogniser from annotated clips (``handcoach train-gestures``).

Windows are cut the way the pipeline cuts them: every clip is run through `HandFinder`
(background subtraction, tracking), and on each sampled frame

- inside a segment: the window at the annotated box (if the clip has boxes) and at
  ``jitter`` boxes shifted and scaled about it, and every track's
  window that overlaps the hand (or, without boxes, the only track's window), labelled with
  the segment's gesture — so the SVMs see both clean and tracker-cut hands; tracks that do
  not touch the hand (other movers) are "none";
- outside every segment (away from its edges, where a pose may already show): every track's
  window, labelled "none";
- on clips without segments (no-hand footage): also windows at random boxes, labelled "none".

LBP histograms are computed once; the SVMs' ``C`` and the "none" ``threshold`` are chosen by
cross-validation grouped by clip (`GroupKFold`: no clip has frames on both sides). The frames'
balanced accuracy over the five gestures and none is printed, but the choice is made on events,
as the evaluation counts them: the hold decoder is replayed on the held-out clips' tracks
(`replay_events`) and the F1 of events is maximised (recall: the detection rate; precision:
detections among detections and false alarms) — frame accuracy barely moved between C values
whose false alarms differed by half.
"""
from __future__ import annotations

import hashlib
import json
import os
import sys
import zlib
from dataclasses import asdict, dataclass, field, replace
from functools import partial
from pathlib import Path

import numpy as np
from sklearn.metrics import balanced_accuracy_score
from sklearn.model_selection import GroupKFold

from handcoach.gestures.classifier import GestureSVMs
from handcoach.gestures.cnn import valid_channels
from handcoach.gestures.descriptor import LBPTransformer
from handcoach.gestures.localiser import CHANNELS as LOCALISER_CHANNELS, VIEWS
from handcoach.gestures.model_io import GestureModel
from handcoach.gestures.pipeline import HandFinder, RecognizerConfig
from handcoach.gestures.roi import box_iou, boxes_about

__all__ = ["TrainConfig", "WindowCache", "collect_windows", "train_model", "fit_box_scorer"]

NONE = "none"


@dataclass(frozen=True)
class TrainConfig:
    """How `train_model` builds its training set and searches hyper-parameters."""

    recognizer: RecognizerConfig = field(default_factory=RecognizerConfig)
    """Stage settings of the recogniser being trained (saved into the model)."""
    C_grid: tuple = (0.01, 0.03, 0.1)
    """Candidate SVM regularisations."""
    threshold_grid: tuple = (-0.25, -0.125, 0.0, 0.125, 0.25, 0.5)
    """Candidate "none" thresholds on the best gesture score (`train-gestures --steady` adds
    0.625 and 0.75: the mean of a steady run scores higher than its frames' least)."""
    n_splits: int = 4
    """Cross-validation folds (grouped by clip; fewer if there are fewer clips). 0: none — one
    fit at the grids' first C and threshold (a CNN on many clips: each fold costs a fit)."""
    frame_step: int = 2
    """Use every n-th frame (neighbouring frames are near duplicates)."""
    edge_margin_s: float = 0.3
    """Frames this close to a segment's start or end give no "none" window."""
    min_overlap: float = 0.3
    """The tracker's window is a hand example when its IoU with the annotated box is at least this."""
    random_none_per_clip: int = 20
    """Random-box "none" windows per clip without segments."""

    select: str = "events"
    """What the cross-validation maximises: "events" (F1 of the replayed decoder's events —
    fewer false alarms) or "frames" (the frames' balanced accuracy — a higher detection rate
    with many more false alarms)."""
    lbp: dict = field(default_factory=dict)
    """Keyword parameters of `LBPTransformer` (P, R, method, grid, hog_cell, ternary). ``{"hog_cell": 8}``
    appends HOG to the LBP histograms: on held-out renders as many detections with a third of
    the false alarms, but through the camera channel, at the "none" threshold the
    cross-validation picks, fewer of the posed corrections read (issue 5) — so not the default."""
    jitter: int = 2
    """Extra hand windows per annotated frame, at the annotated box shifted (up to 10 % of its
    size) and scaled (up to 15 %) at random, cut as the tracker's windows are (confined to the
    box): the tracker's box is never the annotated one, and the SVMs read a box a little off
    wrongly without them. Measured (issue 5, trainall -> two held-out sets): 0 -> 2 took
    detection 62.1 % / 62.0 % -> 70.1 % / 63.0 %, false alarms 2.11 / 3.78 -> 2.11 / 4.32 per
    minute; through the camera channel (c40 model, 8 scripted subjects) precision 63.0 % both,
    coverage 38.9 % -> 42.4 %. 0: the annotated box only."""
    jitter_shift: float = 0.1
    """The jittered boxes' centres move by up to this fraction of the box's width and height."""
    jitter_scale: float = 0.15
    """The jittered boxes' sides are scaled by ``exp(u)``, ``u`` uniform in +-this. Wider
    jitter, to match the tracker's boxes (on held-out renders the annotated box's width is
    0.6-1.05 of the tracked one's, its centre -0.16-0.12 of its width off, quartiles), was
    measured worse (issue 5: 40 clips, five held-out sets, 245 segments; ``jitter_shift`` 0.25,
    ``jitter_scale`` 0.4): 67.7 % detected with 12.0 false alarms per minute against 66.5 % with
    8.4, and 60 % / 5.5 at threshold 0.75 against 62 % / 5.3 at 0.625."""
    box_choice: bool = False
    """Also fit `fit_box_scorer`'s box scorer (SVM models only): the recogniser then reads each
    track at the one of `BOX_CANDIDATES` about its box that the scorer rates as the most like an
    annotated hand box. Costs a second pass over the clips and up to seven LBP descriptions per
    track and frame; the cross-validation does not see it (it replays the tracker's windows).
    Measured (issue 5: `train-gestures` on 40 clips, five held-out sets, 245 segments; detection
    / false alarms per minute): at the threshold cross-validation picks, 0.5, no gain (65.3 % /
    9.7 against 66.5 % / 8.4 without); at stricter ones fewer false alarms, about as many detected —
    0.875: 54.7 % / 1.5 (without 54.5 % / 2.4), 1.0: 44.8 % / 0.81 (without 46.9 % / 1.1), 1.25:
    28.5 % / 0.18 (without 30.4 % / 0.63). An earlier run of the same scorer from a script (other
    random boxes) gave 66.6 % / 7.7 at 0.5 and 45.4 % / 0.54 at 1.0. For a study that runs strict
    (`evaluate-gestures --threshold`); not the default."""
    localiser: bool = False
    """Fit a `BoxLocaliser` first (`fit_localiser`; needs PyTorch) and cut every track's window
    at the box it moves the track's to, as the recogniser then reads it. Measured on the 40
    clips with the SVMs (issue 5, five held-out sets): no gain (67.9 % detected with 9.5 false
    alarms per minute against 66.5 % with 8.4; fewer at strict thresholds; one step), at 60 % of
    the speed; added to the 200-clip CNN (`localiser`'s docstring), 5-8 points more at equal
    false alarms."""
    localiser_epochs: int = 8
    """The localiser's training epochs."""
    localiser_steps: int = 2
    """`BoxLocaliser.steps` of the localiser fitted."""
    localiser_view: str = "masked"
    """`BoxLocaliser.view` of the localiser fitted: "masked" (the context square's moving
    pixels) or "grey" (all its grey levels and the moving mask)."""
    localiser_channels: tuple = LOCALISER_CHANNELS
    """`BoxLocaliser.channels` of the localiser fitted: the filters of its three convolutions
    (`localiser.CHANNELS`: (8, 16, 32) detected as (16, 32, 64) did, in half the time)."""
    seed: int = 0
    """Seeds the random "none" boxes, the jittered boxes and the SVM solvers."""
    classifier: str = "svm"
    """"svm": LBP histograms and five linear SVMs (the paper's); "cnn": `WindowCNN` over the
    windows' pixels (needs PyTorch to train; `C_grid` and `lbp` unused, `cnn_threshold_grid`
    in place of `threshold_grid`)."""
    cnn: dict = field(default_factory=dict)
    """Keyword parameters of `WindowCNN` (channels, hidden, epochs, ...)."""
    cnn_threshold_grid: tuple = (0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 10.0, 12.0)
    """Candidate "none" thresholds of a CNN: its gesture's logit minus the none logit (2.2: the
    gesture nine times as likely as no gesture)."""

    def __post_init__(self):
        for name in ("n_splits", "frame_step", "random_none_per_clip", "jitter", "localiser_epochs",
                     "localiser_steps"):
            v = getattr(self, name)
            low = 2 if name == "n_splits" else (1 if name in ("frame_step", "localiser_epochs", "localiser_steps") else 0)
            if isinstance(v, bool) or not isinstance(v, int) or (v < low and not (name == "n_splits" and v == 0)):
                also = " (or 0: no cross-validation)" if name == "n_splits" else ""
                raise ValueError(f"The '{name}' field of TrainConfig must be an int >= {low}{also}. Got {v!r} instead.")
        for name in ("jitter_shift", "jitter_scale"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 <= v <= 1:
                raise ValueError(f"The '{name}' field of TrainConfig must be a number in [0, 1]. Got {v!r} instead.")
        if not self.C_grid or any(not (isinstance(c, (int, float)) and c > 0) for c in self.C_grid):
            raise ValueError(f"The 'C_grid' field of TrainConfig must be numbers > 0. Got {self.C_grid!r} instead.")
        if self.select not in ("events", "frames"):
            raise ValueError(f"The 'select' field of TrainConfig must be 'events' or 'frames'. Got {self.select!r} instead.")
        if not self.threshold_grid:
            raise ValueError("The 'threshold_grid' field of TrainConfig must hold at least one threshold.")
        if self.classifier not in ("svm", "cnn"):
            raise ValueError(f"The 'classifier' field of TrainConfig must be 'svm' or 'cnn'. Got {self.classifier!r} instead.")
        ch = self.localiser_channels
        if not valid_channels(ch):
            raise ValueError(f"The 'localiser_channels' field of TrainConfig must be three ints > 0. Got {ch!r} instead.")
        object.__setattr__(self, "localiser_channels", tuple(ch))  # a list from JSON reads as the tuple
        if self.localiser_view not in VIEWS:
            raise ValueError(f"The 'localiser_view' field of TrainConfig must be one of {VIEWS}. "
                             f"Got {self.localiser_view!r} instead.")
        if not isinstance(self.localiser, bool):
            raise ValueError(f"The 'localiser' field of TrainConfig must be True or False. Got {self.localiser!r} instead.")
        if not isinstance(self.box_choice, bool):
            raise ValueError(f"The 'box_choice' field of TrainConfig must be True or False. Got {self.box_choice!r} instead.")
        if self.box_choice and self.classifier != "svm":
            raise ValueError("The 'box_choice' field of TrainConfig needs the 'svm' classifier (its scorer "
                             "rates the LBP histograms of the windows).")
        if self.classifier == "cnn" and not self.cnn_threshold_grid:
            raise ValueError("The 'cnn_threshold_grid' field of TrainConfig must hold at least one threshold.")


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
    c = _collect(clips, config if config is not None else TrainConfig(), progress)
    fit = c["labels"] != ""
    return c["windows"][fit], c["labels"][fit], c["groups"][fit]


def _collect(clips, config, progress=None, cache=None, workers=1, localiser=None):
    """`collect_windows` plus, for replaying the recogniser in cross-validation, every
    track's window on every sampled frame: ``labels`` "" marks a window that is not a training
    example (a track near a segment's edge, or only partly on the hand); ``frames`` is the
    frame index and ``tracks`` the track id (-1: not a track's window).

    Each clip is cut on its own (its random boxes seeded by ``config.seed``, the clip's file
    name and annotation, so a clip gives the same windows whatever clips it is trained with): ``cache`` (a
    `WindowCache`) keeps and reuses each clip's windows, ``workers`` cut that many clips at
    once (the same windows as one). With a ``localiser`` (`BoxLocaliser`) every track's
    window is cut at the box it moves the track's to, as the recogniser cuts it."""
    paths = [cache.path(clip, config, localiser) for clip in clips] if cache is not None else None
    parts = cut_each(clips, partial(_collect_clip, config=config, localiser=localiser), progress, cache, paths, workers)
    out = {k: [] for k in ("windows", "labels", "groups", "frames", "tracks")}
    for ci, part in enumerate(parts):
        if len(part["labels"]):
            for k in ("windows", "labels", "frames", "tracks"):
                out[k].append(part[k])
            out["groups"].append(np.full(len(part["labels"]), ci))
    if not out["labels"]:
        return {"windows": np.zeros((0, 1, 1), np.uint8), "labels": np.zeros(0, "<U10"),
                "groups": np.zeros(0, int), "frames": np.zeros(0, int), "tracks": np.zeros(0, int)}
    return {k: np.concatenate(v) for k, v in out.items()}


def cut_each(clips, cut, progress=None, cache=None, paths=None, workers=1) -> list:
    """``cut(clip, progress=...)`` of every clip (a dict of arrays each), in the clips' order.

    ``cache`` (a `WindowCache`) gives the clips whose entries at ``paths`` (one per clip) exist
    and keeps each new one as soon as it is cut, so a run stopped part way goes on from there;
    ``workers`` cut that many clips at once (``cut`` must then pickle: a module-level function
    or a `functools.partial` of one), with the same arrays as one. ``progress`` (a tqdm bar or
    None) counts the clips' frames."""
    parts = [None] * len(clips)
    todo = []
    for ci, clip in enumerate(clips):
        parts[ci] = cache.get(clip, None, paths[ci]) if cache is not None else None
        if parts[ci] is None:
            todo.append(ci)
        elif progress is not None:
            progress.update(clip.n_frames)
    if cache is not None and len(todo) < len(clips):
        cache.log(f"{cache.folder}: the windows of {len(clips) - len(todo)} of {len(clips)} clips were "
                  f"cut before; cutting {len(todo)}")

    def done(ci, part):
        parts[ci] = part
        if cache is not None:
            cache.put(clips[ci], None, part, paths[ci])

    if workers > 1 and len(todo) > 1:
        from joblib import Parallel, delayed

        jobs = Parallel(n_jobs=min(workers, len(todo)), return_as="generator")(
            delayed(cut)(clips[ci], progress=None) for ci in todo)
        for ci, part in zip(todo, jobs):
            done(ci, part)
            if progress is not None:
                progress.update(clips[ci].n_frames)
    else:
        for ci in todo:
            done(ci, cut(clips[ci], progress=progress))
    return parts


def _clip_seed(clip, seed):
    """The random boxes' seed of one clip: ``seed`` and a checksum of its file name and
    annotation (render sets all name their clips clip-000, ...)."""
    from handcoach.datasets.clips import _annotation_path

    ann = _annotation_path(Path(clip.path))
    text = Path(clip.path).name.encode("utf-8") + (ann.read_bytes() if ann.is_file() else b"")
    return [int(seed), zlib.crc32(text)]


def _collect_clip(clip, config, progress=None, localiser=None):
    """The windows of one clip (`_collect`'s arrays but ``groups``)."""
    rng = np.random.default_rng(_clip_seed(clip, config.seed))
    wins, labels, frames, tracks = [], [], [], []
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

    def add(win, label, tid=-1):
        if win is not None:
            wins.append(win.copy())
            labels.append(label)
            frames.append(i)
            tracks.append(tid)

    for i, t, frame in clip.frames():
        obs = finder(frame, t)
        if localiser is not None:
            obs.tracks = localiser.refine(finder, obs.tracks)
        if progress is not None:
            progress.update(1)
        gesture = ann.gesture_at(i) if ann is not None else None
        box = boxes.get(i) if gesture is not None else None
        if gesture is not None:
            # the recogniser teaches its skin colour model the tracks that read a gesture;
            # here, the tracks on the hand (as the recogniser would, were it right)
            for _, tbox, _ in obs.tracks:
                if (box is None and len(obs.tracks) == 1) or box_iou(tbox, box) >= config.min_overlap:
                    finder.learn_skin(tbox)
        if i % config.frame_step:
            continue
        if gesture is not None:
            if box is not None:
                add(finder.window(box, restrict=False), gesture)
                for jbox in boxes_about(box, config.jitter, rng, config.jitter_shift, config.jitter_scale):
                    add(finder.window(jbox), gesture)
            for tid, tbox, win in obs.tracks:
                iou = 1.0 if box is None and len(obs.tracks) == 1 else box_iou(tbox, box)
                # another mover, away from the hand, is "none"; a box partly on it is neither
                add(win, gesture if iou >= config.min_overlap else NONE if iou == 0.0 else "", tid)
        else:
            near = _near_segment_edge(i, segments, margin)
            for tid, _, win in obs.tracks:
                add(win, "" if near else NONE, tid)
        if i in random_frames:
            side = float(rng.uniform(0.15, 0.5) * min(w, h))
            x, y = rng.uniform(0, w - side), rng.uniform(0, h - side)
            add(finder.window((x, y, side, side), restrict=False), NONE)
    side = config.recognizer.window_side
    return {"windows": np.stack(wins) if wins else np.zeros((0, side, side), np.uint8),
            "labels": np.asarray(labels) if labels else np.zeros(0, "<U1"),
            "frames": np.asarray(frames, dtype=np.int64), "tracks": np.asarray(tracks, dtype=np.int64)}


class WindowCache:
    """Each clip's cut windows in a folder, one ``.npz`` of plain arrays per clip, so that
    training again on the same clips (another threshold, another classifier, a run stopped part
    way) does not cut them again.

    An entry is found by a digest of the clip's files (the video's or frame files' size and
    modification time, the annotation's bytes), of the settings that shape the cut
    (`TrainConfig`'s recogniser, frame step, margins, jitter, seed) and of the source of the
    code that cuts (`HandFinder`'s stages): a changed clip, setting or stage is cut again.
    Entries are written atomically; one that cannot be read is cut again (said on ``log``)."""

    ARRAYS = ("windows", "labels", "frames", "tracks")
    """The arrays of an entry (`_collect_clip`'s)."""

    def __init__(self, folder, log=print):
        self.folder = Path(folder)
        self.log = log
        self._code = None

    def _code_digest(self):
        if self._code is None:
            import inspect

            from handcoach.datasets import clips as clips_module
            from handcoach.gestures import decoder, pipeline, roi, tracking

            h = hashlib.blake2b(digest_size=16)
            for module in (pipeline, roi, tracking, decoder, clips_module, sys.modules[__name__]):
                h.update(Path(inspect.getfile(module)).read_bytes())
            self._code = h.hexdigest()
        return self._code

    def key(self, clip, config, localiser=None) -> str:
        """The digest that names ``clip``'s entry under ``config`` (and a `BoxLocaliser`'s weights)."""
        from handcoach.datasets.clips import _annotation_path

        h = hashlib.blake2b(digest_size=16)
        files = clip._frame_files if clip._frame_files else [clip.path]
        for f in files:
            st = Path(f).stat()
            h.update(f"{Path(f).resolve()}:{st.st_size}:{st.st_mtime_ns};".encode())
        ann = _annotation_path(clip.path)
        if ann.exists():
            h.update(ann.read_bytes())
        cut = {k: v for k, v in asdict(config).items() if k in _CUT_FIELDS}
        cut["recognizer"].pop("mirror_reads", None)  # how windows are read, not how they are cut
        h.update(json.dumps(cut, sort_keys=True, default=str).encode())  # with path and annotation: its seed
        h.update(self._code_digest().encode())
        if localiser is not None:
            import inspect

            from handcoach.gestures import cnn, localiser as localiser_module

            for module in (cnn, localiser_module):
                h.update(Path(inspect.getfile(module)).read_bytes())
            h.update(json.dumps([localiser.grow, localiser.window_side, localiser.steps, localiser.view]).encode())
            for name in sorted(localiser.weights):
                h.update(name.encode() + np.ascontiguousarray(localiser.weights[name]).tobytes())
        return h.hexdigest()

    def path(self, clip, config, localiser=None) -> Path:
        """Where ``clip``'s entry under ``config`` (and ``localiser``) is (or goes)."""
        stem = Path(clip.path).stem or Path(clip.path).name
        return self.folder / f"{stem}-{self.key(clip, config, localiser)[:20]}.npz"

    def get(self, clip, config, path=None):
        """The clip's arrays, or None if they were not cut under ``config`` (``path``: its
        `path`, if known)."""
        path = self.path(clip, config) if path is None else path
        if not path.exists():
            return None
        try:
            with np.load(path, allow_pickle=False) as z:
                return {k: z[k] for k in self.ARRAYS}
        except Exception as exc:  # noqa: BLE001 - a damaged entry is cut again, and said so
            self.log(f"{path}: unreadable cached windows ({type(exc).__name__}: {exc}); cutting {clip.path} again")
            return None

    def put(self, clip, config, part, path=None) -> None:
        """Keep ``part`` (the `ARRAYS` of one clip) as ``clip``'s entry under ``config``."""
        path = self.path(clip, config) if path is None else path
        self.folder.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".tmp.npz")
        np.savez(tmp, **part)
        os.replace(tmp, path)



class ContextCache(WindowCache):
    """`WindowCache` for the examples a localiser learns on (`localiser.collect_contexts`: each
    clip's context windows, their boxes and the annotated hand boxes): an entry is found by
    the clip, the cut's settings and stages as a `WindowCache` entry is, and the localiser's
    code and the context it cuts (its view, window side and growth)."""

    ARRAYS = ("windows", "boxes", "hands")

    def key(self, clip, config, localiser=None) -> str:
        """The digest that names ``clip``'s entry under ``config`` for the `BoxLocaliser`
        ``localiser`` being fitted (its weights play no part)."""
        import inspect

        from handcoach.gestures import localiser as localiser_module

        h = hashlib.blake2b(digest_size=16)
        h.update(super().key(clip, config).encode())
        h.update(Path(inspect.getfile(localiser_module)).read_bytes())
        h.update(json.dumps([localiser.grow, localiser.window_side, localiser.view]).encode())
        return h.hexdigest()

_CUT_FIELDS = ("recognizer", "frame_step", "edge_margin_s", "min_overlap", "random_none_per_clip", "jitter", "jitter_shift",
               "jitter_scale", "seed")


def replay_events(clips, decisions, gestures, threshold, collected, config):
    """Replay the recogniser's decoder on cross-validated scores of the tracks' windows.

    ``decisions`` ``(n, len(gestures))`` are scores of every collected window (from SVMs that
    did not see its clip); each clip's sampled frames are fed to `TrackHolds` (``k`` and
    ``release`` divided by ``frame_step``; with the decoder's ``steady``, the best-named
    gestures and ``threshold`` as its threshold) and the events matched to the segments by the
    evaluation's rules. Returns ``(hits, segments, false_alarms, minutes)``.
    """
    from handcoach.gestures.decoder import TrackHolds
    from handcoach.gestures.evaluate import match_segments

    step = config.frame_step
    dec = config.recognizer.decoder
    k = max(1, -(-int(dec.get("k", 8)) // step))
    release = max(1, -(-int(dec.get("release", 3)) // step))
    steady = bool(dec.get("steady", False))
    names = np.asarray(gestures)
    best = decisions.argmax(axis=1)
    top = decisions.max(axis=1)
    label = names[best] if steady else np.where(top >= threshold, names[best], NONE)
    hits = n_segments = n_false = 0
    minutes = 0.0
    groups, frames, tracks = collected["groups"], collected["frames"], collected["tracks"]
    for ci, clip in enumerate(clips):
        segments = clip.annotation.segments if clip.annotation is not None else ()
        idx = np.flatnonzero((groups == ci) & (tracks >= 0))
        by_frame: dict = {}
        for j in idx[np.argsort(frames[idx], kind="stable")]:
            by_frame.setdefault(int(frames[j]), []).append((int(tracks[j]), str(label[j]), float(top[j])))
        holds = TrackHolds(k=k, release=release, steady=steady, threshold=float(threshold))
        events = []
        for i in range(0, clip.n_frames, step):
            ev = holds.update(i / clip.fps, by_frame.get(i, []))
            if ev is not None:
                events.append(ev)
        latencies, false_alarms = match_segments(segments, events, clip.fps)
        hits += sum(lat is not None for lat in latencies)
        n_segments += len(segments)
        n_false += len(false_alarms)
        minutes += clip.n_frames / clip.fps / 60
    return hits, n_segments, n_false, minutes


def train_model(clips, config: TrainConfig | None = None, progress: bool = True, log=print, work=None,
                workers: int = 1, localiser=None, init=None) -> GestureModel:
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
    work : path or None
        A folder for work that outlives a stopped run: each clip's cut windows
        (``work/windows``, a `WindowCache`: a clip cut once is not cut again) and, for a CNN,
        a checkpoint after every epoch of every fit (``work/cnn-*.npz``: a fit stopped part
        way goes on from its last epoch). None: nothing kept.
    workers : int
        Clips cut at once (processes; the same windows as one).
    localiser : BoxLocaliser or None
        A trained localiser to cut the tracks' windows with and keep in the model (in place of
        fitting one when ``config.localiser`` is set).
    init : WindowCNN or None
        Fine-tuning (``config.classifier`` "cnn"): a trained network every fit starts from
        (`WindowCNN`'s ``init``); ``config.cnn``'s channels and hidden units must be its. None:
        random initial weights.

    Raises
    ------
    ValueError
        If the clips hold no gesture, or fewer than two clips (grouped CV needs two; n_splits=0
        skips it).
    """
    from tqdm.auto import tqdm

    config = config if config is not None else TrainConfig()
    clips = list(clips)
    if len(clips) < 2 and config.n_splits != 0:
        raise ValueError(f"train_model needs at least 2 clips for cross-validation grouped by clip "
                         f"(or n_splits=0: none). Got {len(clips)}.")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"train_model's workers must be an int >= 1. Got {workers!r} instead.")
    work = Path(work) if work is not None else None
    cache = WindowCache(work / "windows", log=log) if work is not None else None
    if localiser is None and config.localiser:
        from handcoach.gestures.localiser import fit_localiser

        localiser = fit_localiser(clips, config, progress=progress, epochs=config.localiser_epochs, log=log,
                                  steps=config.localiser_steps, view=config.localiser_view,
                                  channels=config.localiser_channels, workers=workers, work=work)
    total = sum(c.n_frames for c in clips)
    with tqdm(total=total, desc="windows", unit="frame", disable=not progress) as bar:
        collected = _collect(clips, config, progress=bar, cache=cache, workers=workers, localiser=localiser)
    labels, groups_all = collected["labels"], collected["groups"]
    fit = labels != ""
    y, groups = labels[fit], groups_all[fit]
    present = sorted(set(y.tolist()) - {NONE})
    if not present:
        raise ValueError("train_model: the clips hold no gesture window (no segments, or the hand was never found).")
    if NONE not in y:
        raise ValueError("train_model: no 'none' window (frames outside segments or clips without gestures are needed).")
    side = config.recognizer.window_side
    cnn = config.classifier == "cnn"
    if cnn:
        from handcoach.gestures.cnn import PixelWindow, WindowCNN

        start = init.as_init() if init is not None else None
        probe = WindowCNN(**config.cnn, init=start)
        probe._check_params()  # a bad setting fails before any training
        if start is not None:
            probe._check_init((side, side))
        descriptor = PixelWindow(window_shape=(side, side))
        settings = [{}]
        threshold_grid = config.cnn_threshold_grid

        def make(setting, threshold=0.0):
            return WindowCNN(**config.cnn, threshold=threshold, window_shape=(side, side),
                             random_state=config.seed, progress=progress, init=start)
    elif init is not None:
        raise ValueError("train_model's init (a network to start from) needs config.classifier 'cnn'.")
    else:
        descriptor = LBPTransformer(window_shape=(side, side), **config.lbp)
        settings = [{"C": C} for C in config.C_grid]
        threshold_grid = config.threshold_grid

        def make(setting, threshold=0.0):
            return GestureSVMs(C=setting["C"], threshold=threshold, random_state=config.seed)
    def fit_one(clf, X_fit, y_fit, name):
        if cnn and work is not None:  # a CNN's fit is long: a checkpoint after every epoch
            return clf.fit(X_fit, y_fit, checkpoint=work / f"cnn-{name}.npz")
        return clf.fit(X_fit, y_fit)

    windows = collected["windows"]
    X_all = descriptor.fit_transform(windows.reshape(len(windows), -1))
    reads_mirrored = config.recognizer.mirror_reads
    X_mirror = None  # the windows' mirrors, described, where the cross-validation reads them
    if reads_mirrored and config.n_splits != 0:
        X_mirror = descriptor.transform(np.ascontiguousarray(windows[:, :, ::-1]).reshape(len(windows), -1))
    counts = {g: int(np.sum(y == g)) for g in present + [NONE]}
    log(f"training windows: {len(y)} from {len(clips)} clips  " + "  ".join(f"{g}={n}" for g, n in counts.items()))

    n_groups = len(set(groups.tolist()))
    n_splits = min(config.n_splits, n_groups)
    # folds of clips: a held-out clip's every window (training example or not) is scored by
    # SVMs that saw none of it
    cv = list(GroupKFold(n_splits=n_splits).split(X_all, labels, groups_all)) if n_splits >= 2 else []
    has_segments = any(c.annotation is not None and c.annotation.segments for c in clips)
    results = []
    if cv:
        with tqdm(total=len(settings) * len(cv), desc="cross-validation", unit="fit",
                  disable=not progress) as bar:
            for setting in settings:
                decisions = np.full((len(labels), len(present)), np.nan)
                for fold, (train, test) in enumerate(cv):
                    train = train[fit[train]]
                    clf = fit_one(make(setting), X_all[train], labels[train], f"fold{fold + 1}of{len(cv)}")
                    s = clf.scores(X_all[test])
                    if reads_mirrored:  # as the recogniser will read them: with their mirrors
                        s = (s + clf.scores(X_mirror[test])) / 2
                    cols = [present.index(str(g)) for g in clf.gestures_]
                    decisions[np.ix_(test, cols)] = s
                    bar.update(1)
                decisions = np.nan_to_num(decisions, nan=-np.inf)
                for thr in threshold_grid:
                    best = decisions[fit].argmax(axis=1)
                    pred = np.where(decisions[fit].max(axis=1) >= thr, np.asarray(present)[best], NONE)
                    r = {**setting, "threshold": thr, "balanced_accuracy": float(balanced_accuracy_score(y, pred))}
                    if has_segments:
                        hits, n_seg, n_false, minutes = replay_events(clips, decisions, present, thr, collected, config)
                        # F1 of events: recall = detected segments, precision = events that
                        # detected one among all that did or were false alarms
                        recall = hits / max(n_seg, 1)
                        precision = hits / max(hits + n_false, 1)
                        r.update(detection_rate=recall, false_alarms_per_min=n_false / max(minutes, 1e-9),
                                 event_f1=2 * precision * recall / max(precision + recall, 1e-9))
                    results.append(r)
                bar.set_postfix(**setting)
        log(f"cross-validation ({n_splits} folds grouped by clip): balanced accuracy over gestures + none"
            + ("; the decoder replayed on the held-out clips' tracks: detection rate, false alarms per "
               "minute, F1 of events (detected segments vs false alarms)" if has_segments else ""))
        for r in results:
            line = (f"  C={r['C']:<6g}" if "C" in r else " ") + f" threshold={r['threshold']:<6g} {r['balanced_accuracy']:.3f}"
            if "event_f1" in r:
                line += (f"  detection {100 * r['detection_rate']:5.1f} %  false alarms "
                         f"{r['false_alarms_per_min']:5.2f}/min  F1 {r['event_f1']:.3f}")
            log(line)
        # Events decide (what the evaluation counts); ties: the higher threshold, the smaller C.
        key = "event_f1" if has_segments and config.select == "events" else "balanced_accuracy"
        best = max(results, key=lambda r: (round(r[key], 3), r["threshold"], -r.get("C", 0)))
        setting, thr = {k: best[k] for k in settings[0]}, best["threshold"]
        log(f"chosen: {''.join(f'{k}={v:g} ' for k, v in setting.items())}threshold={thr:g} "
            f"(CV {key.replace('_', ' ').replace('event f1', 'F1 of events')} {best[key]:.3f})")
        if len(set(threshold_grid)) > 1 and thr == max(threshold_grid):
            # the optimum is not bracketed: a stricter threshold may score higher still
            log(f"note: {thr:g} is the strictest threshold tried; a stricter one may do better still "
                f"(fewer false alarms, fewer detections): `evaluate-gestures` prints the operating "
                f"points on clips of yours, and `evaluate-gestures ... --threshold T --save-model M` keeps "
                f"the one you choose" + ("" if cnn else " (a stricter model reads fewer of a teacher's "
                f"corrections: on the renders, 0.75 taught COACH through the camera worse than 0.5; docs/gestures.md)"))
    else:
        setting, thr = settings[0], threshold_grid[0]
        why = "asked for none" if config.n_splits == 0 else f"{n_groups} clip(s) with training windows"
        log(f"no cross-validation ({why}): one fit at {''.join(f'{k}={v:g} ' for k, v in setting.items())}"
            f"threshold={thr:g}")
    X = X_all[fit]
    del X_all, X_mirror  # the final fit's windows only: a CNN's training of 400 clips holds gigabytes
    classifier = fit_one(make(setting, thr), X, y, "final")
    if cnn:
        classifier.progress = False  # a loaded model has no bar either
        classifier.init = None  # what it started from is in the weights now
    box_scorer = None
    if config.box_choice:
        box_scorer, box_info = fit_box_scorer(clips, config, descriptor, progress=progress)
        log(f"box scorer: {box_info['samples']} windows, R2 {box_info['r2']:.3f} on them")
    info = {
        "clips": [str(c.path) for c in clips],
        "clip_windows": np.bincount(groups, minlength=len(clips)).tolist() if len(groups) else [0] * len(clips),
        "windows": counts,
        "cv": results,
        "classifier": config.classifier,
        **setting,
        "threshold": thr,
        "train_config": _config_dict(config),
    }
    if box_scorer is not None:
        info["box_scorer"] = box_info
    if localiser is not None:
        info["localiser"] = localiser.info
    recognizer = config.recognizer
    if recognizer.fps is None:  # the rate its decoder's frame counts were chosen at
        recognizer = replace(recognizer, fps=float(np.median([c.fps for c in clips])))
    return GestureModel(recognizer, descriptor, classifier, info, box_scorer=box_scorer, localiser=localiser)


def boxed_frames(clips, finder, progress, desc):
    """``(frame index, finder's observation, annotated hand box or None)`` of every frame of the
    clips whose segments have annotated boxes, ``finder`` (a `HandFinder`) run over them (reset
    at each clip); the box is None outside the segments and on frames without one."""
    from tqdm.auto import tqdm

    boxed = [c for c in clips if c.annotation is not None and c.annotation.segments and c.annotation.boxes]
    with tqdm(total=sum(c.n_frames for c in boxed), desc=desc, unit="frame", disable=not progress) as bar:
        for clip in boxed:
            ann = clip.annotation
            boxes = {b.frame: b.as_xywh() for b in ann.boxes}
            finder.reset()
            for i, t, frame in clip.frames():
                obs = finder(frame, t)
                bar.update(1)
                yield i, obs, (boxes.get(i) if ann.gesture_at(i) is not None else None)


def fit_box_scorer(clips, config: TrainConfig, descriptor, progress: bool = False):
    """Fit the box scorer of ``TrainConfig.box_choice``: a ridge regression from the LBP
    histograms (``descriptor``, fitted) of a window to the IoU of its box with the annotated
    hand box. Its examples are, on every ``frame_step``-th frame of a segment with an annotated
    box, the windows of the tracker's boxes and of 6 boxes about the annotated one (centre moved
    by up to 0.35 of its sides, sides scaled by up to ``exp(+-0.5)``), cut as the pipeline cuts
    them (the hand's colour model is not taught here).

    Returns ``(weights, info)``: the ``(n_features + 1,)`` float64 array of the coefficients
    and, last, the intercept; and ``{"samples": n, "r2": R^2 on the examples}``."""
    from sklearn.linear_model import Ridge

    rng = np.random.default_rng(config.seed + 7)
    X, target = [], []
    finder = HandFinder(config.recognizer)
    for i, obs, gt in boxed_frames(clips, finder, progress, "box scorer"):
        if gt is None or i % config.frame_step:
            continue
        for b in [tb for _, tb, _ in obs.tracks] + boxes_about(gt, 6, rng, 0.35, 0.5):
            win = finder.window(b)
            if win is not None:
                X.append(descriptor.describe(win))
                target.append(box_iou(b, gt))
    if len(target) < 2:
        raise ValueError("train_model: box_choice needs clips with annotated boxes on their segments' frames.")
    X, target = np.asarray(X), np.asarray(target)
    reg = Ridge(alpha=1.0).fit(X, target)
    weights = np.concatenate([reg.coef_, [reg.intercept_]]).astype(np.float64)
    return weights, {"samples": int(len(target)), "r2": float(reg.score(X, target))}


def _config_dict(config):
    d = asdict(config)
    return {k: (list(v) if isinstance(v, tuple) else v) for k, v in d.items()}
