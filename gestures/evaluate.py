"""Evaluating the recogniser on annotated clips (``handcoach evaluate-gestures``).

The metrics are DESIGN.md's "Detection rate" section, exactly:

- a segment of gesture g is detected when the recogniser emits g inside its window — from
  0.2 s before the annotated start (only g counts in that margin) to 0.3 s after the end —
  before it emits any other gesture there; each emission serves at most one segment, and
  repeats of g inside the window are not false alarms;
- per-gesture detection rate = detected / segments; the headline is their mean over gestures;
- false alarms = events that match no segment of the same gesture, per minute of video (clips
  without segments count);
- false alarms by where they fall (`false_alarm_kind`): while another gesture is held
  (a confusion), within a second before or after a segment of their own gesture (early, late),
  between segments, or on clips without gestures;
- missed segments by where the hand was lost (`miss_kind`, on clips with annotated boxes): the
  first stage that lost it on most of the segment's frames — no ROI candidate on it, no Kalman
  track on it (the skin stage's cut of the candidates included), the box read moved off it
  (the skin stage, the localiser) — else the classifier
  (its window never read as the gesture for k frames in a row), else the decoder;
- latency = emission time - segment start, median and 90th percentile;
- frame-level confusion over the five gestures and none (the classifier's label on each frame,
  "none" where nothing is tracked); ROI and tracking IoU on frames with annotated boxes;
  frames per second of the whole pipeline.

Beside them, the operating points: the detection rate and false alarms had the "none"
threshold been another (``OPERATING_THRESHOLDS``), the model's hold decoder replayed on every
frame's track scores as the run recorded them (`FrameResult.tracks`). At the model's own
threshold the replay is the run itself; at the others the tracks stay those of the run (the
hand's colour model learns from the tracks read as gestures, so a real run at another threshold
tracks a little differently). They show what a stricter or looser threshold trades
(``report.md``'s table, ``operating.png``).

The same replay at other hold lengths (the decoder's ``k``, `HOLD_FRAMES`; the model's
``release``): ``hold_points``, a curve each in ``operating.png``. The labels of the frames do not
depend on ``k``, so these replays are exactly what a run with that ``k`` gives
(``evaluate-gestures --k``). On the held-out renders of issue 5 (five sets, 245 segments) a
longer hold was the better way to be strict: the 40-clip SVMs at k = 8 and threshold 0.75
detected 49.3 % with 0.63 false alarms per minute, at k = 4 and 1.25 30.4 % with as many; the
200-clip CNN with its localiser 73.8 % with 0.45 at k = 8 and 9 against 63.1 % with 0.72 at k =
4 and 14 — for 2 frames more latency per 2 of ``k`` (median 0.10, 0.16, 0.23 s at k = 4, 6, 8).
Holds of 10 and 12 frames are replayed too, and each hold length's median latency is printed
and in ``report.md``: the 200-clip CNN trained on renderer 3's clips, at k = 10 and threshold 4
(the point a sixth set chose: the most detections with at most 0.5 false alarms per minute and
a median latency of at most 0.3 s), detected 85.3 % with 0.63 false alarms per minute in a run
(the replay: 84.4 % with 0.45), median latency 0.30 s.

On clips with annotated boxes, the figures at the annotated boxes as well (`annotated_boxes`):
the classifier reads the window at each frame's annotated box and a decoder of the model's
settings decodes those labels alone. Against the pipeline on the same clips it splits what is
missed between the boxes (ROI and tracking) and the classifier: on the held-out renders of
issue 5 (five sets, the 40 clips with boxes, 245 segments) the 40-clip SVMs detected 66.5 % with
9.0 false alarms per minute with their own boxes, 77.8 % with 5.5 at the annotated ones; the
200-clip CNN 73.5 % with 3.3, and 91.1 % with 3.0.
"""
from __future__ import annotations

import csv
import json
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from handcoach.gestures.decoder import ScoreSmoother
from handcoach.gestures.pipeline import GestureRecognizer, make_decoder, retimed, with_hold
from handcoach.gestures.roi import box_intersection, box_iou

__all__ = ["PRE_MARGIN_S", "POST_MARGIN_S", "OPERATING_THRESHOLDS", "CNN_OPERATING_THRESHOLDS", "match_segments", "evaluate",
           "annotated_boxes", "summarise", "by_groups", "operating_points", "HOLD_FRAMES",
           "FALSE_ALARM_KINDS", "false_alarm_kind", "MISS_KINDS", "miss_kind"]

PRE_MARGIN_S = 0.2
POST_MARGIN_S = 0.3
LABELS = ("positive", "negative", "reward", "punishment", "neutral", "none")
OPERATING_THRESHOLDS = (-0.25, 0.0, 0.25, 0.375, 0.5, 0.625, 0.75, 0.875, 1.0, 1.25, 1.5)
"""The "none" thresholds of the operating points (the model's own is added)."""
CNN_OPERATING_THRESHOLDS = (0.0, 2.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 12.0, 14.0)
"""Those of a CNN model (`WindowCNN`: a gesture's logit minus the none logit)."""
HOLD_FRAMES = (3, 4, 6, 8, 10, 12)
"""The hold lengths (the decoder's ``k``, frames) of the operating points' other curves (the
model's own is added)."""


def match_segments(segments, events, fps):
    """Match events to segments by DESIGN.md's rules.

    Parameters
    ----------
    segments : sequence of Segment-like (``start``, ``end`` frames, end exclusive; ``gesture``)
    events : sequence of ``(t, gesture)`` pairs (or objects with ``.t`` and ``.gesture``)
    fps : float

    Returns
    -------
    latencies : list of float or None
        Per segment (in the given order): emission time - start time, None if missed.
    false_alarms : list of int
        Indices (into ``events``) of events that match no segment of their gesture.

    Examples
    --------
    >>> from types import SimpleNamespace as S
    >>> segs = [S(start=30, end=60, gesture="reward")]
    >>> lats, fas = match_segments(segs, [(0.9, "reward"), (1.5, "reward"), (3.0, "neutral")], fps=30)
    >>> [round(v, 3) for v in lats], fas
    ([-0.1], [2])
    """
    evs = [(e.t, e.gesture) if hasattr(e, "gesture") else (float(e[0]), str(e[1])) for e in events]
    order = sorted(range(len(evs)), key=lambda j: evs[j][0])
    windows = [(s.start / fps - PRE_MARGIN_S, s.end / fps + POST_MARGIN_S) for s in segments]
    used = [False] * len(evs)
    latencies = []
    for s in sorted(range(len(segments)), key=lambda k: segments[k].start):
        seg = segments[s]
        t0 = seg.start / fps
        lo, hi = windows[s]
        found = None
        for j in order:
            t, g = evs[j]
            if t < lo:
                continue
            if t > hi:
                break
            if g == seg.gesture:
                if not used[j]:
                    found = j
                    break
                continue  # already serves an earlier segment
            if t < t0:
                continue  # only g counts in the margin before the start
            break  # another gesture came first
        if found is not None:
            used[found] = True
        latencies.append((s, None if found is None else evs[found][0] - t0))
    latencies = [lat for _, lat in sorted(latencies)]
    false_alarms = [
        j for j, (t, g) in enumerate(evs)
        if not any(seg.gesture == g and lo <= t <= hi for seg, (lo, hi) in zip(segments, windows))
    ]
    return latencies, false_alarms


FALSE_ALARM_KINDS = ("confusion", "early", "late", "between", "no_hand")
"""Where a false alarm falls (`false_alarm_kind`)."""
NEAR_S = 1.0
"""How near (seconds) a segment of the event's gesture must be for an "early" or "late" alarm."""


def false_alarm_kind(t, gesture, segments, fps) -> str:
    """Where a false alarm at time ``t`` (seconds) falls, one of `FALSE_ALARM_KINDS`:
    ``"no_hand"`` on a clip without segments; ``"confusion"`` while another gesture's segment
    is held; ``"early"`` / ``"late"`` within `NEAR_S` before the start / after the end of a
    segment of its own gesture (outside the -0.2 / +0.3 s margins); else ``"between"`` (the
    hand between poses, or away).

    >>> from types import SimpleNamespace as S
    >>> segs = [S(start=30, end=60, gesture="reward"), S(start=75, end=120, gesture="neutral")]
    >>> [false_alarm_kind(t, g, segs, 30) for t, g in
    ...  [(1.5, "positive"), (0.5, "reward"), (2.4, "reward"), (2.2, "punishment"), (5.0, "reward")]]
    ['confusion', 'early', 'late', 'between', 'between']
    """
    if not segments:
        return "no_hand"
    if any(seg.start / fps <= t < seg.end / fps for seg in segments):
        return "confusion"
    own = [seg for seg in segments if seg.gesture == gesture]
    if any(0.0 < seg.start / fps - t <= NEAR_S for seg in own):
        return "early"
    if any(0.0 <= t - seg.end / fps <= NEAR_S for seg in own):
        return "late"
    return "between"


def _clip_run(recognizer, clip):
    """Run the recogniser over one clip; per-clip raw results.

    On a clip with annotated boxes the classifier also reads the window at the annotated box
    of every frame (cut from the same frame and moving mask as the pipeline's, after it), and a
    hold decoder of the model's settings decodes those labels on their own ("none" where the
    frame has no box): ``boxed_events`` and ``boxed_pred`` — what the recogniser would do were
    its boxes the annotated ones (`evaluate`'s ``annotated_boxes``)."""
    ann = clip.annotation
    boxes = {b.frame: b.as_xywh() for b in (ann.boxes if ann is not None else ())}
    recognizer.reset()
    events, truth, pred, times, tracks = [], [], [], [], []
    roi_iou, track_iou = [], []
    boxed_events, boxed_pred, boxed_frames = [], [], []
    stages = []  # `_stage_row` of every boxed frame inside a segment
    none = recognizer.model.classifier.none_label
    threshold = float(recognizer.model.classifier.threshold)
    steady = bool(recognizer.model.config.decoder.get("steady", False))
    at_rate = retimed(recognizer.model.config, clip.fps)  # the decoder the recogniser runs on this clip
    boxed = make_decoder(at_rate, recognizer.model.classifier.threshold) if boxes else None
    smoother = ScoreSmoother(at_rate.smooth)
    frames0, secs0 = recognizer.frames, recognizer.seconds
    try:
        for i, t, frame in clip.frames():
            for ev in recognizer.process(frame, t):
                events.append((i, ev))
            last = recognizer.last
            times.append(t)
            tracks.append(last.tracks)
            g = ann.gesture_at(i) if ann is not None else None
            truth.append(g if g is not None else "none")
            pred.append(last.label)
            if i in boxes:
                roi_iou.append(box_iou(last.roi_box, boxes[i]))
                track_iou.append(box_iou(last.box, boxes[i]))
                if g is not None:
                    stages.append(_stage_row(i, last, boxes[i], threshold, none))
            if boxed is not None:
                label, score, named = none, 0.0, none
                win = recognizer.finder.window(boxes[i]) if i in boxes else None
                if win is not None:
                    _, _, s = recognizer.classify(win)
                    # as the pipeline smooths a track's scores
                    label, score, named = recognizer.decide(smoother.update({0: s})[0])
                    boxed_pred.append(label)
                    boxed_frames.append(i)
                else:
                    smoother.update({})
                ev = _decode(boxed, at_rate, t, [(0, named if steady else label, score)], none)
                if ev is not None:
                    boxed_events.append((i, ev))
    except ValueError as exc:
        msg = str(exc)
        raise ValueError(msg if str(clip.path) in msg else f"{clip.path}: {msg}") from None
    return {
        "events": events, "truth": truth, "pred": pred, "roi_iou": roi_iou, "track_iou": track_iou,
        "frames": recognizer.frames - frames0, "seconds": recognizer.seconds - secs0,
        "times": times, "tracks": tracks,
        "boxed_events": boxed_events if boxed is not None else None,
        "boxed_pred": boxed_pred, "boxed_frames": boxed_frames,
        "stages": stages, "k": int(recognizer.decoder.k),
    }


def _stage_row(i, last, box, threshold, none):
    """How far the annotated hand ``box`` got through the recogniser on frame ``i`` (``last``: the
    `FrameResult`): how much of it the best ROI candidate covers (a blob of hand and forearm
    holds the hand), the best IoU with it of the Kalman states and of the boxes the tracks were
    read at, and the label of the track read nearest the hand (None: no read box within
    `MISS_IOU`)."""
    obs = last.observation
    cand = max((_coverage(b, box) for b in obs.candidates), default=0.0) if obs is not None else 0.0
    state = max((box_iou(b, box) for b in obs.states), default=0.0) if obs is not None else 0.0
    read = {tid: b for tid, b in last.boxes}
    best, hand = 0.0, None
    for tid, gesture, score in last.tracks:
        iou = box_iou(read.get(tid), box)
        if iou > best:
            best, hand = iou, (gesture if score >= threshold else none)
    return (i, cand, state, best, hand if best >= MISS_IOU else None)


def _coverage(a, box) -> float:
    """The fraction of ``box``'s area inside ``a`` (both ``(x, y, w, h)``)."""
    area = box[2] * box[3]
    return box_intersection(a, box) / float(area) if area > 0 else 0.0


MISS_IOU = 0.3
"""A stage found the hand on a frame when one of its boxes overlaps the annotated one this much
(IoU; the ROI's candidates: `MISS_COVER`)."""
MISS_COVER = 0.5
"""The ROI found the hand on a frame when one of its candidates covers this much of the annotated box."""
MISS_KINDS = ("roi", "tracking", "box", "classifier", "decoder", "unboxed")
"""Where a missed segment was lost (`miss_kind`)."""


def miss_kind(segment, rows, k) -> str:
    """Where the recogniser lost a missed ``segment``, one of `MISS_KINDS`, from its frames'
    stage rows (`_clip_run`'s ``stages``: frame, the share of the annotated box the best ROI
    candidate covers, the Kalman states' and read boxes' best IoU with it, the label read
    nearest the hand): the first stage that found the hand on
    fewer than half of the segment's boxed frames — ``"roi"`` (no ROI candidate on it: a motion
    blob or skin region), ``"tracking"`` (no Kalman track on it: the skin stage cut the candidate
    off the hand, or no track took it), ``"box"`` (the box read was moved off it: the skin stage
    or the localiser) — else ``"classifier"`` when the hand's window was never read as the gesture on
    ``k`` frames in a row (read as none or as another gesture), else ``"decoder"`` (read, but no
    event of it matched the segment: another gesture's event came first, or its hold began
    before the window); ``"unboxed"`` without annotated boxes.

    >>> from types import SimpleNamespace as S
    >>> seg = S(start=10, end=14, gesture="reward")
    >>> ok = [(i, 0.8, 0.8, 0.7, "reward") for i in range(10, 14)]
    >>> miss_kind(seg, ok, k=4), miss_kind(seg, ok, k=5), miss_kind(seg, [], k=4)
    ('decoder', 'classifier', 'unboxed')
    >>> miss_kind(seg, [(i, 0.8, 0.6, 0.1, None) for i in range(10, 14)], k=4)
    'box'
    """
    rows = [r for r in rows if segment.start <= r[0] < segment.end]
    if not rows:
        return "unboxed"
    for kind, col, least in (("roi", 1, MISS_COVER), ("tracking", 2, MISS_IOU), ("box", 3, MISS_IOU)):
        if sum(r[col] >= least for r in rows) < 0.5 * len(rows):
            return kind
    run, prev = 0, None
    for i, _, _, _, label in rows:
        if label == segment.gesture:
            run = run + 1 if prev == i - 1 else 1
        else:
            run = 0
        prev = i
        if run >= k:
            return "decoder"
    return "classifier"


def annotated_boxes(clips, runs) -> dict | None:
    """The recogniser with the annotated boxes for its own (`_clip_run`'s ``boxed_events``),
    over the clips that have boxes, beside the pipeline on the same clips and frames: how much
    of what is missed the boxes lose and how much the classifier. None without boxed clips."""
    idx = [k for k, r in enumerate(runs) if r.get("boxed_events") is not None]
    if not idx:
        return None
    cl = [clips[k] for k in idx]
    pipe = summarise(cl, [runs[k] for k in idx])
    box = summarise(cl, [{"events": runs[k]["boxed_events"]} for k in idx])
    n = right_box = right_pipe = 0
    for k in idx:
        r = runs[k]
        for i, label in zip(r["boxed_frames"], r["boxed_pred"]):
            n += 1
            right_box += label == r["truth"][i]
            right_pipe += r["pred"][i] == r["truth"][i]
    keys = ("mean_detection_rate", "detection_rate", "false_alarms", "false_alarms_per_minute", "latency_median_s")
    return {
        "clips": len(cl), "segments": box["segments"], "minutes": box["minutes"], "boxed_frames": n,
        "annotated": {**{k: box[k] for k in keys}, "frame_accuracy": right_box / n if n else None},
        "pipeline": {**{k: pipe[k] for k in keys}, "frame_accuracy": right_pipe / n if n else None},
    }


def operating_points(model, clips, runs, thresholds=None, k=None) -> list:
    """Detection and false alarms at other "none" thresholds: ``model``'s hold decoder replayed
    on the track scores ``runs`` recorded (see the module's docstring). One dict per threshold
    (ascending; the model's own included and marked ``"model": True``); ``thresholds`` None:
    `OPERATING_THRESHOLDS`, or `CNN_OPERATING_THRESHOLDS` for a CNN model. ``k``: replay a
    decoder that holds after ``k`` frames (its other settings the model's, ``other_track_k``
    scaled with it; None: the model's ``k``); every dict carries its ``"k"``, and ``"model"``
    only at the model's ``k``."""
    if thresholds is None:
        thresholds = CNN_OPERATING_THRESHOLDS if hasattr(model.classifier, "weights_") else OPERATING_THRESHOLDS

    from dataclasses import replace

    config = model.config
    own_k = config.decoder.get("k", 3)
    k = own_k if k is None else int(k)
    if k != own_k:
        config = with_hold(config, k)
    own = float(model.classifier.threshold)
    none = model.classifier.none_label
    steady = bool(config.decoder.get("steady", False))
    out = []
    for thr in sorted({float(t) for t in thresholds} | {own}):
        replayed = []
        for clip, run in zip(clips, runs):
            decoder = make_decoder(retimed(config, clip.fps), thr)  # k is counted at the model's rate
            events = []
            for i, (t, tracks) in enumerate(zip(run["times"], run["tracks"])):
                # a steady decoder thresholds the runs itself; the other takes decided labels
                seen = tracks if steady else [(tid, g if s >= thr else none, s) for tid, g, s in tracks]
                ev = _decode(decoder, config, t, seen, none)
                if ev is not None:
                    events.append((i, ev))
            replayed.append({"events": events})
        r = summarise(clips, replayed)
        out.append({"threshold": thr, "k": k, "model": thr == own and k == own_k,
                    **{k: r[k] for k in ("mean_detection_rate", "false_alarms_per_minute", "latency_median_s")}})
    return out


def _decode(decoder, config, t, seen, none):
    """Feed one frame's ``(track_id, label, score)`` list to a `make_decoder` decoder: all of it
    to per-track holds, else the best-scoring track's label, as the recogniser decodes it."""
    if config.per_track_holds:
        return decoder.update(t, seen)
    _, label, score = max(seen, key=lambda o: o[2]) if seen else (None, none, 0.0)
    return decoder.update(t, label, score)


def _meta_groups(clips):
    """Condition -> value -> clip indices, for meta fields that split the clips."""
    out = {}
    metas = [_flatten((c.annotation.meta or {}) if c.annotation else {}) for c in clips]
    keys = sorted({k for m in metas for k in m})
    n = len(clips)
    for k in keys:
        vals = [m.get(k) for m in metas]
        if any(isinstance(v, (dict, list)) for v in vals):
            continue
        distinct = sorted({repr(v) for v in vals})
        numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals)
        if len(distinct) < 2:
            continue
        if len(distinct) == n and not all(isinstance(v, float) for v in vals):
            continue  # an identifier (seed, subject): one clip per value says nothing
        if len(distinct) <= (4 if numeric else max(2, min(8, n - 1))):
            groups = {}
            for i, v in enumerate(vals):
                groups.setdefault(str(v), []).append(i)
            out[k] = groups
        elif numeric and n >= 3:
            edges = np.quantile(vals, [1 / 3, 2 / 3])
            groups = {}
            for i, v in enumerate(vals):
                b = int(np.searchsorted(edges, v, side="right"))
                name = ["low", "mid", "high"][b]
                groups.setdefault(name, []).append(i)
            out[f"{k} (terciles at {edges[0]:.3g}, {edges[1]:.3g})"] = groups
    return out


def _flatten(meta, prefix=""):
    """``{"appearance": {"skin_tone": 3}}`` -> ``{"appearance.skin_tone": 3}`` (one level deep)."""
    out = {}
    for k, v in meta.items():
        if isinstance(v, dict) and not prefix:
            out.update(_flatten(v, f"{k}."))
        else:
            out[prefix + str(k)] = v
    return out


def summarise(clips, runs, names=None):
    """Metrics over a set of clips (all, or one condition's)."""
    from handcoach.datasets import GESTURES

    per_gesture = {g: [0, 0] for g in GESTURES}
    latencies = []
    n_false = 0
    kinds = dict.fromkeys(FALSE_ALARM_KINDS, 0)
    missed = dict.fromkeys(MISS_KINDS, 0)
    minutes = 0.0
    for clip, run in zip(clips, runs):
        segs = clip.annotation.segments if clip.annotation else ()
        evs = [ev for _, ev in run["events"]]
        lats, fas = match_segments(segs, evs, clip.fps)
        for j in fas:
            kinds[false_alarm_kind(evs[j].t, evs[j].gesture, segs, clip.fps)] += 1
        for seg, lat in zip(segs, lats):
            per_gesture.setdefault(seg.gesture, [0, 0])
            per_gesture[seg.gesture][1] += 1
            if lat is not None:
                per_gesture[seg.gesture][0] += 1
                latencies.append(lat)
            elif "stages" in run:  # a run of the recogniser (not a replay of its events)
                missed[miss_kind(seg, run["stages"], run["k"])] += 1
        n_false += len(fas)
        minutes += clip.n_frames / clip.fps / 60.0
    rates = {g: (d / n if n else None) for g, (d, n) in per_gesture.items()}
    present = [r for r in rates.values() if r is not None]
    n_seg = sum(n for _, n in per_gesture.values())
    return {
        "clips": len(clips),
        "segments": n_seg,
        "minutes": minutes,
        "mean_detection_rate": float(np.mean(present)) if present else None,
        "detection_rate": rates,
        "segments_per_gesture": {g: n for g, (_, n) in per_gesture.items()},
        "false_alarms": n_false,
        "false_alarms_per_minute": n_false / minutes if minutes > 0 else None,
        "false_alarm_kinds": kinds,
        "miss_kinds": missed,
        "latency_median_s": float(np.median(latencies)) if latencies else None,
        "latency_p90_s": float(np.percentile(latencies, 90)) if latencies else None,
    }


def _meta_value(clip, path):
    value = clip.annotation.meta if clip.annotation is not None else {}
    for key in path:
        if not isinstance(value, dict) or key not in value:
            return None
        value = value[key]
    return value


def by_groups(clips, field: str) -> dict:
    """Value -> clip indices for one meta field (``"meta.subject"``, ``"subject"`` or a dotted
    path into nested meta, ``"meta.camera.kind"``); clips without it group under "(none)".

    Raises
    ------
    ValueError
        When no clip has the field (naming the fields that exist).
    """
    path = [p for p in (field[5:] if field.startswith("meta.") else field).split(".") if p]
    if not path:
        raise ValueError(f"--by {field!r}: name a meta field, e.g. meta.subject.")
    values = [_meta_value(c, path) for c in clips]
    if all(v is None for v in values):
        known = sorted({k for c in clips for k in ((c.annotation.meta or {}) if c.annotation else {})})
        raise ValueError(f"--by {field}: no clip has this meta field; fields present: "
                         f"{', '.join('meta.' + k for k in known) or 'none'}.")
    groups = {}
    for i, v in enumerate(values):
        name = "(none)" if v is None else (json.dumps(v, sort_keys=True) if isinstance(v, (dict, list)) else str(v))
        groups.setdefault(name, []).append(i)
    return groups


def evaluate(model, clips, report_dir, progress: bool = True, log=print, by=()) -> dict:
    """Run the whole pipeline on every clip and write the report.

    Writes ``events.csv`` (clip,frame,t,gesture,score), ``misses.csv``
    (clip,start,end,gesture,kind,box_iou,at_annotated: every missed segment, `miss_kind`'s stage,
    the mean over its boxed frames of the best IoU of a box read with the annotated one, and
    whether the classifier at the annotated boxes found it: "found" or "missed"; both empty
    without boxes), ``report.json``, ``report.md`` and
    ``confusion.png`` into ``report_dir`` (created). Files are written to a temporary folder
    first and moved in only when all are complete. Returns the report dict.

    ``by``: meta fields (``"meta.subject"``) to break the figures down by, every value (the
    automatic breakdown keeps fields with a few values only); printed after the headline.
    """
    from tqdm.auto import tqdm

    clips = list(clips)
    if not clips:
        raise ValueError("evaluate: no clips given.")
    by_split = {("meta." + f if not f.startswith("meta.") else f): by_groups(clips, f) for f in by}
    folders = {}
    for i, c in enumerate(clips):
        folders.setdefault(str(c.path.parent), []).append(i)
    if len(folders) > 1:  # several folders pooled: each one's figures too
        by_split["folder"] = folders
    recognizer = GestureRecognizer(model)
    runs = []
    total = sum(c.n_frames for c in clips)
    with tqdm(total=total, desc="evaluating", unit="frame", disable=not progress) as bar:
        for clip in clips:
            runs.append(_clip_run(recognizer, clip))
            bar.update(clip.n_frames)
    report = summarise(clips, runs)
    labels = list(LABELS)
    conf = np.zeros((len(labels), len(labels)), int)
    for run in runs:
        for t, p in zip(run["truth"], run["pred"]):
            if t in labels and p in labels:
                conf[labels.index(t), labels.index(p)] += 1
    roi = [v for r in runs for v in r["roi_iou"]]
    trk = [v for r in runs for v in r["track_iou"]]
    frames = sum(r["frames"] for r in runs)
    secs = sum(r["seconds"] for r in runs)
    report.update({
        "confusion_labels": labels,
        "confusion": conf.tolist(),
        "frame_accuracy": float(np.trace(conf) / conf.sum()) if conf.sum() else None,
        "roi_iou_mean": float(np.mean(roi)) if roi else None,
        "track_iou_mean": float(np.mean(trk)) if trk else None,
        "iou_frames": len(trk),
        "fps": frames / secs if secs > 0 else None,
        "frames": frames,
        "model": {"classifier": model.info.get("classifier", "svm"), "C": model.info.get("C"),
                  "threshold": float(model.classifier.threshold), "decoder": dict(model.config.decoder),
                  "smooth": float(model.config.smooth), "other_track_k": model.config.other_track_k,
                  "fps": model.config.fps},
        "operating_points": operating_points(model, clips, runs),
        "hold_points": [p for k in HOLD_FRAMES if k != model.config.decoder.get("k", 3)
                        for p in operating_points(model, clips, runs, k=k)],
        "annotated_boxes": annotated_boxes(clips, runs),
    })
    conditions = {}
    for key, groups in _meta_groups(clips).items():
        conditions[key] = {
            val: summarise([clips[i] for i in idx], [runs[i] for i in idx]) for val, idx in groups.items()
        }
    for key, groups in by_split.items():
        conditions[key] = {
            val: summarise([clips[i] for i in idx], [runs[i] for i in idx]) for val, idx in groups.items()
        }
    report["conditions"] = conditions
    report["per_clip"] = [
        {"clip": name, **{k: v for k, v in summarise([c], [r]).items()
                          if k in ("segments", "mean_detection_rate", "false_alarms", "latency_median_s")}}
        for name, c, r in zip(clip_names(clips), clips, runs)
    ]
    _write_report(Path(report_dir), clips, runs, report)
    log(headline(report))
    log("at other 'none' thresholds (the decoder replayed on the same tracks; report.md, "
        "operating.png): " + ", ".join(_point(p) for p in report["operating_points"]))
    if report["hold_points"]:
        thr = report["model"]["threshold"]
        log(f"at other hold lengths k (at the model's threshold {thr:g}; replayed, "
            f"report.md has every threshold): "
            + ", ".join(f"k = {p['k']}: {_point(p).split(' ', 1)[1]}{_latency(p)}" for p in report["hold_points"]
                        if p["threshold"] == thr))
    for key in by_split:
        for val, r in conditions[key].items():
            rate = r["mean_detection_rate"]
            fa = r["false_alarms_per_minute"]
            lat = r["latency_median_s"]
            log(f"  {key}={val}: {r['clips']} clips, {r['segments']} segments, mean detection "
                f"{'-' if rate is None else f'{rate:.1%}'}, false alarms/min "
                f"{'-' if fa is None else f'{fa:.2f}'}, latency median "
                f"{'-' if lat is None else f'{lat:.2f} s'}")
    return report


def clip_names(clips) -> list[str]:
    """What the report calls each clip: its name, or ``folder/name`` where clips of several
    folders share names (a render set's clips are all named clip000, clip001, ...)."""
    names = [c.name for c in clips]
    if len(set(names)) == len(names):
        return names
    names = [f"{c.path.parent.name}/{c.name}" for c in clips]
    return names if len(set(names)) == len(names) else [str(c.path) for c in clips]


def _point(p) -> str:
    """One operating point as ``evaluate`` prints it: threshold (* the model's) detection / FA."""
    det, fa = p["mean_detection_rate"], p["false_alarms_per_minute"]
    return (f"{p['threshold']:g}{'*' if p['model'] else ''} {'-' if det is None else f'{100 * det:.0f} %'}"
            f" / {'-' if fa is None else f'{fa:.1f}'}")


def _latency(p) -> str:
    lat = p["latency_median_s"]
    return "" if lat is None else f" ({lat:.2f} s)"


def headline(report) -> str:
    """The figures ``evaluate-gestures`` prints."""
    def pct(v):
        return "n/a" if v is None else f"{100 * v:.1f} %"

    def num(v, fmt="{:.2f}"):
        return "n/a" if v is None else fmt.format(v)

    per = "  ".join(f"{g} {pct(r)}" for g, r in report["detection_rate"].items() if r is not None)
    return (
        f"mean detection rate {pct(report['mean_detection_rate'])} over {report['segments']} segments "
        f"in {report['clips']} clips ({per})\n"
        + _misses_short(report.get("miss_kinds")) +
        f"false alarms {num(report['false_alarms_per_minute'])}/min ({report['false_alarms']} in "
        f"{report['minutes']:.1f} min{_kinds_short(report.get('false_alarm_kinds'))})   "
        f"latency median {num(report['latency_median_s'])} s, "
        f"p90 {num(report['latency_p90_s'])} s\n"
        f"frame accuracy {pct(report['frame_accuracy'])}   ROI IoU {num(report['roi_iou_mean'])}   "
        f"tracking IoU {num(report['track_iou_mean'])}   {num(report['fps'], '{:.0f}')} frames/s"
    ) + _boxed_line(report.get("annotated_boxes"), pct, num)


def _boxed_line(b, pct, num) -> str:
    if not b:
        return ""
    a, p = b["annotated"], b["pipeline"]
    return (f"\nat the annotated boxes ({b['clips']} clips with boxes; the pipeline's own boxes in brackets): "
            f"detection {pct(a['mean_detection_rate'])} ({pct(p['mean_detection_rate'])}), false alarms "
            f"{num(a['false_alarms_per_minute'])}/min ({num(p['false_alarms_per_minute'])}), accuracy on the "
            f"{b['boxed_frames']} boxed frames {pct(a['frame_accuracy'])} ({pct(p['frame_accuracy'])})")


def _write_report(report_dir: Path, clips, runs, report):
    report_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{report_dir.name}.", dir=report_dir.parent))
    try:
        with open(tmp / "events.csv", "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["clip", "frame", "t", "gesture", "score"])
            for name, run in zip(clip_names(clips), runs):
                for i, ev in run["events"]:
                    w.writerow([name, i, f"{ev.t:.4f}", ev.gesture, f"{ev.score:.4f}"])
        with open(tmp / "misses.csv", "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["clip", "start", "end", "gesture", "kind", "box_iou", "at_annotated"])
            for name, clip, run in zip(clip_names(clips), clips, runs):
                segs = clip.annotation.segments if clip.annotation else ()
                lats, _ = match_segments(segs, [ev for _, ev in run["events"]], clip.fps)
                boxed = run.get("boxed_events")
                found = (match_segments(segs, [ev for _, ev in boxed], clip.fps)[0] if boxed is not None
                         else [None] * len(segs))
                for seg, lat, at_box in zip(segs, lats, found):
                    if lat is None:
                        iou = [r[3] for r in run["stages"] if seg.start <= r[0] < seg.end]
                        w.writerow([name, seg.start, seg.end, seg.gesture, miss_kind(seg, run["stages"], run["k"]),
                                    f"{np.mean(iou):.2f}" if iou else "",
                                    "" if boxed is None else ("found" if at_box is not None else "missed")])
        with open(tmp / "report.json", "w") as fh:
            json.dump(report, fh, indent=2)
        (tmp / "report.md").write_text(_markdown(report))
        _confusion_png(tmp / "confusion.png", report)
        _operating_png(tmp / "operating.png", report)
        report_dir.mkdir(parents=True, exist_ok=True)
        for name in ("events.csv", "misses.csv", "report.json", "report.md", "confusion.png", "operating.png"):
            os.replace(tmp / name, report_dir / name)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _markdown(r) -> str:
    def pct(v):
        return "n/a" if v is None else f"{100 * v:.1f} %"

    def num(v, fmt="{:.3f}"):
        return "n/a" if v is None else fmt.format(v)

    lines = ["# Gesture recogniser evaluation", "", "```", headline(r), "```", "",
             "## Detection (DESIGN.md: window -0.2 s / +0.3 s, first emission decides)", "",
             "| gesture | segments | detection rate |", "|---|---|---|"]
    for g, rate in r["detection_rate"].items():
        lines.append(f"| {g} | {r['segments_per_gesture'].get(g, 0)} | {pct(rate)} |")
    lines += [f"| **mean** | {r['segments']} | **{pct(r['mean_detection_rate'])}** |", "",
              f"- false alarms: {r['false_alarms']} in {r['minutes']:.2f} min = "
              f"{num(r['false_alarms_per_minute'], '{:.2f}')} per minute"
              + _kinds_text(r.get("false_alarm_kinds")),
              *_misses_text(r.get("miss_kinds")),
              f"- latency from segment start: median {num(r['latency_median_s'])} s, "
              f"90th percentile {num(r['latency_p90_s'])} s",
              f"- frame-level accuracy {pct(r['frame_accuracy'])}; ROI IoU {num(r['roi_iou_mean'])}, "
              f"tracking IoU {num(r['track_iou_mean'])} over {r['iou_frames']} boxed frames",
              f"- {num(r['fps'], '{:.0f}')} frames/s (whole pipeline, {r['frames']} frames)",
              *_settings_text(r.get("model")), "",
              "## Frame-level confusion (rows: truth, columns: recognised)", "",
              "| | " + " | ".join(r["confusion_labels"]) + " |",
              "|---" * (len(r["confusion_labels"]) + 1) + "|"]
    for lab, row in zip(r["confusion_labels"], r["confusion"]):
        lines.append(f"| {lab} | " + " | ".join(str(v) for v in row) + " |")
    b = r.get("annotated_boxes")
    if b:
        lines += ["", "## At the annotated boxes (the boxes' share of the misses)", "",
                  f"The classifier on the window at each frame's annotated box, decoded alone (\"none\" "
                  f"where a frame has no box), against the whole pipeline on the same {b['clips']} clips "
                  f"({b['segments']} segments, {b['minutes']:.2f} min, {b['boxed_frames']} boxed frames).", "",
                  "| boxes | mean detection | false alarms/min | accuracy on boxed frames | "
                  + " | ".join(b["annotated"]["detection_rate"]) + " |",
                  "|---" * (4 + len(b["annotated"]["detection_rate"])) + "|"]
        for name, key in (("annotated", "annotated"), ("the pipeline's", "pipeline")):
            v = b[key]
            lines.append(f"| {name} | {pct(v['mean_detection_rate'])} | {num(v['false_alarms_per_minute'], '{:.2f}')} "
                         f"| {pct(v['frame_accuracy'])} | " + " | ".join(pct(x) for x in v["detection_rate"].values()) + " |")
    if r["conditions"]:
        lines += ["", "## By condition (clip meta fields)", "",
                  "| field | value | clips | segments | mean detection | false alarms/min | latency median | "
                  "missed: " + " / ".join(MISS_KINDS) + " |",
                  "|---|---|---|---|---|---|---|---|"]
        for key, vals in r["conditions"].items():
            for val, s in vals.items():
                mk = s.get("miss_kinds") or {}
                lines.append(f"| {key} | {val} | {s['clips']} | {s['segments']} | {pct(s['mean_detection_rate'])} "
                             f"| {num(s['false_alarms_per_minute'], '{:.2f}')} | {num(s['latency_median_s'])} | "
                             + " / ".join(str(mk.get(k, 0)) for k in MISS_KINDS) + " |")
    if r.get("operating_points"):
        lines += ["", "## Operating points (the decoder replayed at other \"none\" thresholds, same tracks)", "",
                  "| threshold | mean detection | false alarms/min | latency median |", "|---|---|---|---|"]
        for p in r["operating_points"]:
            mark = " (the model's)" if p["model"] else ""
            lines.append(f"| {p['threshold']:g}{mark} | {pct(p['mean_detection_rate'])} "
                         f"| {num(p['false_alarms_per_minute'], '{:.2f}')} | {num(p['latency_median_s'])} |")
        holds = r.get("hold_points") or []
        if holds:
            own_k = r["operating_points"][0]["k"]
            ks = sorted({own_k} | {p["k"] for p in holds})
            at = {(p["k"], p["threshold"]): p for p in r["operating_points"] + holds}
            lines += ["", "Mean detection / false alarms per minute at other hold lengths (the decoder's k: "
                      "frames above the threshold before a hold starts; the same replay, exactly what a run "
                      "with that k gives):", "",
                      "| threshold | " + " | ".join(f"k = {k}" + (" (the model's)" if k == own_k else "")
                                                   for k in ks) + " |",
                      "|---|" + "---|" * len(ks)]
            for thr in sorted({t for _, t in at}):
                cells = []
                for k in ks:
                    p = at.get((k, thr))
                    cells.append("" if p is None else f"{pct(p['mean_detection_rate'])} / "
                                 f"{num(p['false_alarms_per_minute'], '{:.2f}')}")
                lines.append(f"| {thr:g} | " + " | ".join(cells) + " |")
            thr = r["model"]["threshold"]
            lat = [f"k = {k}: {num(at[(k, thr)]['latency_median_s'], '{:.2f}')} s" for k in ks if (k, thr) in at]
            lines += ["", f"Median latency at the model's threshold ({thr:g}): " + ", ".join(lat) + "."]
        lines += ["", "![operating points](operating.png)"]
    lines += ["", "![confusion](confusion.png)", ""]
    return "\n".join(lines)


_MISS_WORDS = {"roi": "no ROI candidate on the hand", "tracking": "no Kalman track on it (the skin cut included)",
               "box": "the box read moved off it (skin stage, localiser)",
               "classifier": "the hand's window not read as the gesture for k frames in a row",
               "decoder": "read, but no event of it matched (another gesture's came first, or its hold began before)",
               "unboxed": "no annotated boxes to tell"}


def _settings_text(m) -> list:
    """report.md's line of the decoder settings the run used (none for a report without them)."""
    if not m or "decoder" not in m:
        return []
    d = m["decoder"]
    parts = [f"'none' threshold {m['threshold']:g}", f"holds after k = {d.get('k', 3)} frames",
             f"released after {d.get('release', 3)}"]
    if d.get("steady"):
        parts.append("steady")
    if m.get("smooth"):
        parts.append(f"scores smoothed by {m['smooth']:g}")
    if m.get("other_track_k") is not None:
        parts.append(f"other tracks after {m['other_track_k']} frames while the last event's is tracked")
    rate = f" (frame counts at {m['fps']:g} frames/s)" if m.get("fps") else ""
    return [f"- decoder: {', '.join(parts)}{rate}"]


def _misses_short(kinds) -> str:
    """The headline's line for `summarise`'s ``miss_kinds`` (empty when nothing was missed)."""
    if not kinds or not sum(kinds.values()):
        return ""
    return (f"missed {sum(kinds.values())} (where they were lost: "
            + ", ".join(f"{n} {k}" for k, n in kinds.items() if n) + ")\n")


def _misses_text(kinds) -> list:
    """``report.md``'s bullet for `summarise`'s ``miss_kinds``."""
    if not kinds or not sum(kinds.values()):
        return []
    return [f"- missed {sum(kinds.values())} segments, by the first stage that lost the hand on most of a "
            f"segment's boxed frames (no candidate covering {MISS_COVER:g} of the hand's box; no box with "
            f"an IoU of {MISS_IOU:g} with it): "
            + "; ".join(f"{n} {k} ({_MISS_WORDS[k]})" for k, n in kinds.items() if n)]


def _kinds_short(kinds) -> str:
    """The headline's words for `summarise`'s ``false_alarm_kinds``."""
    if not kinds or not sum(kinds.values()):
        return ""
    return ": " + ", ".join(f"{n} {k.replace('_', ' ')}" for k, n in kinds.items() if n)


def _kinds_text(kinds) -> str:
    """``report.md``'s words for `summarise`'s ``false_alarm_kinds``."""
    if not kinds or not sum(kinds.values()):
        return ""
    words = {"confusion": "while another gesture was held", "early": "before their own gesture's segment",
             "late": "after it", "between": "between segments", "no_hand": "on clips without gestures"}
    return " (" + ", ".join(f"{n} {words[k]}" for k, n in kinds.items() if n) + f"; {NEAR_S:g} s counts as before or after)"


def _confusion_png(path, r):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    conf = np.asarray(r["confusion"], float)
    norm = conf / np.maximum(conf.sum(axis=1, keepdims=True), 1)
    fig, ax = plt.subplots(figsize=(6, 5))
    im = ax.imshow(norm, cmap="Blues", vmin=0, vmax=1)
    labels = r["confusion_labels"]
    ax.set_xticks(range(len(labels)), labels, rotation=40, ha="right")
    ax.set_yticks(range(len(labels)), labels)
    for i in range(len(labels)):
        for j in range(len(labels)):
            ax.text(j, i, f"{int(conf[i, j])}", ha="center", va="center",
                    color="white" if norm[i, j] > 0.5 else "black", fontsize=8)
    ax.set_xlabel("recognised")
    ax.set_ylabel("annotated")
    ax.set_title(f"frame-level confusion (accuracy {100 * (r['frame_accuracy'] or 0):.1f} %)")
    fig.colorbar(im, ax=ax, fraction=0.046)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _operating_png(path, r):
    """Detection rate against false alarms per minute, one point per threshold."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    def usable(points):
        return [p for p in points
                if p["mean_detection_rate"] is not None and p["false_alarms_per_minute"] is not None]

    pts = usable(r["operating_points"])
    fig, ax = plt.subplots(figsize=(6, 4.5))
    holds = r.get("hold_points") or []
    for i, k in enumerate(sorted({p["k"] for p in holds})):
        other = usable([p for p in holds if p["k"] == k])
        ax.plot([p["false_alarms_per_minute"] for p in other], [100 * p["mean_detection_rate"] for p in other],
                ".--", color=plt.cm.Greys(0.35 + 0.15 * i), lw=0.9, label=f"k = {k}")
    if pts:
        fa = [p["false_alarms_per_minute"] for p in pts]
        det = [100 * p["mean_detection_rate"] for p in pts]
        ax.plot(fa, det, "o-", color="tab:blue", ms=4, label=f"k = {pts[0]['k']} (the model's)" if holds else None)
        for p, x, y in zip(pts, fa, det):
            ax.annotate(f"{p['threshold']:g}", (x, y), textcoords="offset points", xytext=(4, -10), fontsize=7)
            if p["model"]:
                ax.plot([x], [y], "o", ms=9, mfc="none", mec="tab:red", label="the model's threshold")
    ax.axhline(95, color="grey", ls="--", lw=0.8)
    ax.axvline(0.5, color="grey", ls="--", lw=0.8)
    ax.set_xscale("symlog", linthresh=1.0)
    ax.set_xlabel("false alarms per minute")
    ax.set_ylabel("mean detection rate (%)")
    ax.set_ylim(0, 100)
    ax.set_title("operating points (decoder replayed, same tracks)")
    if any(p["model"] for p in pts) or holds:
        ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
