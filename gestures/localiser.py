"""A learnt box localiser: a small CNN that moves each tracked box onto the hand before its
window is read (``train-gestures --localiser``).

The tracker follows the moving blob, and its box is seldom the hand's: on held-out renders the
IoU of the tracked box with the annotated hand box has quartiles 0.40 / 0.56 / 0.75, and both
classifiers read far more gestures at the annotated boxes than at their own (issue 5,
`evaluate-gestures`' line "at the annotated boxes"). The localiser looks at a context window
about the tracked box — the box grown by `BoxLocaliser.grow` about its centre, cut as every
window is (`HandFinder.window`, all the square's moving pixels) — and regresses where the hand
box is relative to it (`box_targets`): its centre's offset and the log of its width and height,
in units of the tracked box's longer side. The recogniser then reads the track at the moved box
(`BoxLocaliser.refine`); the Kalman filter follows its own box, or with `BoxLocaliser.feedback`
(``evaluate-gestures --localiser-feedback``) takes the moved box as a second measurement of
the frame, so that the next frame's track starts nearer the hand.

The network is `cnn`'s (three convolutions with max pooling, two dense layers; four outputs in
place of the classes; by default half the classifier's filters, `CHANNELS`), trained with
PyTorch on the tracker's boxes near the hand and boxes about the annotated one, and kept as
plain float32 arrays run by `cnn.forward`: a model with a localiser stays data, and runs
without PyTorch.

Measured (issue 5: five held-out render sets, 245 segments; detection / false alarms per
minute): a localiser fitted on the 200 training clips (103,309 context windows, 8 epochs) added
to the 200-clip CNN (``train-gestures train big -o M --localiser-for model_cnn200``), two
steps, took the tracking IoU from 0.53 to 0.64 and gave 5-8 points more at equal false alarms
between 1.3 and 4.5 per minute (80.6 % / 3.3 against 73.5 % / 3.0; 77.4 % / 1.5 against 68.9 %
/ 1.4), none at the strictest thresholds (63.1 % / 0.72 against 68.1 % / 0.90); one step 3.7-5.6
points (tracking IoU 0.62). The 40-clip SVMs cut and read
through a localiser of the same 40 clips gained nothing (67.9 % / 9.5 against 66.5 % / 8.4 at
0.5; 40.6 % / 1.08 against 46.9 % / 1.08 at 1.0). A localiser attached to the 40-clip SVMs
without cutting their training windows through it doubled their false alarms (a script's
localiser: 68.6 % / 19.9). Two steps cost the CNN's pipeline about 45 % of its speed (107
frames/s at 320x240 against 192, `benchmarks/bench_gestures.py`).

What it sees (`BoxLocaliser.view`, ``train-gestures --localiser-view``): by default the context
square's moving pixels, the rest blanked ("masked"), as the classifier sees a window; with
"grey" all of the square's grey levels beside the moving mask, so that a hand that hardly differs
from its background (a dark hand in a dark room) is still drawn. Fitted on renderer 3's 200
clips with `--dark-threshold 12` and added to the 40-clip SVMs trained with it (issue 5: five
held-out sets, 245 segments), the tracking IoU went from 0.50 without a localiser to 0.56
(masked) and 0.57 (grey): 72.9 % detected with 18.5 false alarms per minute against 74.1 % with
19.1 (68.1 % with 8.6 without a localiser; the SVMs were not cut through it, hence the false
alarms), about the same.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import numpy as np

from handcoach.gestures.cnn import forward, view_inputs, weight_shapes, window_inputs

__all__ = ["BoxLocaliser", "box_targets", "apply_targets", "context_box", "collect_contexts", "fit_localiser",
           "CHANNELS", "VIEWS"]

N_TARGETS = 4

CHANNELS = (8, 16, 32)
"""The filters of a new localiser's three convolutions (`fit_localiser`, ``train-gestures
--localiser-channels``). Measured (issue 5: fitted on renderer 3's 200 clips, a 200-clip CNN cut
through it, five held-out sets, 245 segments; detection / false alarms per minute): 86.0 % / 2.25
at threshold 6 and 83.6 % / 0.54 at k = 10 and threshold 4, tracking IoU 0.64, against (16, 32,
64)'s 86.3 % / 2.97 and 84.4 % / 0.99 (another seed: 85.6 % / 2.25 and 84.9 % / 0.36), IoU 0.65:
within what a training's seed moves. Its forward pass takes half the time (1.2 against 2.5 ms for
5 windows on one core), which makes the CNN's whole pipeline 14 % faster at 320x240 and 6 % at
640x480 on `benchmarks/bench_gestures.py`'s clip (4-5 tracks a frame, two steps each; 9.18
against 10.69 and 10.85 against 11.52 ms of CPU a frame, against a (16, 32, 64) localiser of
random weights in the same run). Models fitted before keep theirs (their file says which)."""

VIEWS = ("masked", "grey")
"""What the localiser sees of its context square: "masked", the square's moving pixels only
(`HandFinder.window`, the background blanked, as the classifier sees a window); "grey", all of
the square's grey levels with the moving mask beside them (`HandFinder.view`)."""


def context_box(box, grow: float):
    """``box`` ``(x, y, w, h)`` grown by ``grow`` about its centre."""
    x, y, w, h = box
    return (x + w / 2 - grow * w / 2, y + h / 2 - grow * h / 2, grow * w, grow * h)


def box_targets(boxes, hands) -> np.ndarray:
    """``(n, 4)`` float32: where each hand box is relative to its box — centre offset (x, y)
    and log width, log height, all in units of the box's longer side."""
    x, y, w, h = np.asarray(boxes, dtype=np.float64).reshape(-1, 4).T
    hx, hy, hw, hh = np.asarray(hands, dtype=np.float64).reshape(-1, 4).T
    s = np.maximum(w, h)
    return np.stack([(hx + hw / 2 - x - w / 2) / s, (hy + hh / 2 - y - h / 2) / s,
                     np.log(hw / s), np.log(hh / s)], axis=1).astype(np.float32)


def apply_targets(boxes, targets) -> np.ndarray:
    """The boxes ``(n, 4)`` that `box_targets` ``targets`` describe relative to ``boxes``."""
    x, y, w, h = np.asarray(boxes, dtype=np.float64).reshape(-1, 4).T
    p = np.asarray(targets, dtype=np.float64).reshape(-1, N_TARGETS)
    s = np.maximum(w, h)
    cx, cy = x + w / 2 + p[:, 0] * s, y + h / 2 + p[:, 1] * s
    # a side at most 4 times the box's: a wild output cannot blow the window up
    bw, bh = s * np.exp(np.minimum(p[:, 2], np.log(4))), s * np.exp(np.minimum(p[:, 3], np.log(4)))
    return np.stack([cx - bw / 2, cy - bh / 2, bw, bh], axis=1)


@dataclass
class BoxLocaliser:
    """A trained localiser: the network's weights (`cnn.forward`'s layout, 4 outputs) and the
    settings it was trained with."""

    weights: dict
    channels: tuple = CHANNELS
    hidden: int = 128
    window_side: int = 48
    grow: float = 1.4
    """The context window's box: the tracked box grown by this about its centre."""
    steps: int = 2
    """Times the box is moved: each step looks again about the box the last one gave (two
    steps: 81.3 % detected with 4.2 false alarms per minute, one: 78.4 % with 4.3; the 200-clip
    CNN, issue 5)."""
    view: str = "masked"
    """What the network sees of the context square (`VIEWS`)."""
    feedback: bool = False
    """Fuse the moved box into the track's Kalman filter as a second measurement, so that the
    track follows the hand the localiser finds rather than the moving blob alone
    (``evaluate-gestures --localiser-feedback``; see the module's docstring)."""
    info: dict = field(default_factory=dict)
    """What training measured (examples, epochs, losses); JSON-ready."""

    def shapes(self) -> dict:
        """The shape every array of `weights` must have."""
        n = self.window_side
        return weight_shapes(tuple(self.channels), int(self.hidden), (n, n), N_TARGETS)

    def predict(self, windows) -> np.ndarray:
        """`box_targets` ``(n, 4)`` of context windows: with view "masked", ``(n, side, side)``
        uint8 (0 = background); with "grey", `HandFinder.view`'s ``(grey, mask)`` pairs."""
        return forward(self.weights, self.inputs(windows))

    def inputs(self, windows) -> np.ndarray:
        """The network's input ``(n, 2, side, side)`` of `predict`'s ``windows``."""
        n = self.window_side
        if self.view == "grey":
            return view_inputs([g for g, _ in windows], [m for _, m in windows])
        return window_inputs(np.asarray(windows).reshape(len(windows), -1), (n, n))

    def context(self, finder, box):
        """What the network sees about ``box`` on ``finder``'s last frame (None: nothing to cut)."""
        ctx = context_box(box, self.grow)
        return finder.view(ctx) if self.view == "grey" else finder.window(ctx, restrict=False)

    def refine(self, finder, tracks) -> list:
        """``[(track_id, box, window)]`` of a `HandFinder`'s last frame with every box moved to
        where the localiser puts the hand, and its window cut there (the track's own where a
        window cannot be cut); with `feedback` each moved box is fused into its track's Kalman
        filter too."""
        boxes = [box for _, box, _ in tracks]
        for _ in range(self.steps):
            ctx = [self.context(finder, box) for box in boxes]
            ok = [k for k, w in enumerate(ctx) if w is not None]
            if not ok:
                break
            for k, b in zip(ok, apply_targets([boxes[k] for k in ok], self.predict([ctx[k] for k in ok]))):
                boxes[k] = tuple(float(v) for v in b)
        out = list(tracks)
        for k, box in enumerate(boxes):
            win = finder.window(box) if box is not tracks[k][1] else None
            if win is not None:
                out[k] = (tracks[k][0], box, win)
                if self.feedback:
                    finder.correct(tracks[k][0], box)
        return out


def _contexts_of_clip(clip, config, localiser, progress=None) -> dict:
    """The examples ``localiser`` (a `BoxLocaliser`, its settings only) learns on in one clip
    (`collect_contexts`): ``{"windows", "boxes", "hands"}``."""
    from handcoach.gestures.pipeline import HandFinder
    from handcoach.gestures.roi import box_iou, boxes_about
    from handcoach.gestures.train import _clip_seed

    rng = np.random.default_rng(_clip_seed(clip, config.seed + 11))
    ann = clip.annotation
    gts = {b.frame: b.as_xywh() for b in ann.boxes}
    finder = HandFinder(config.recognizer)
    wins, boxes, hands = [], [], []
    for i, t, frame in clip.frames():
        obs = finder(frame, t)
        if progress is not None:
            progress.update(1)
        gt = gts.get(i) if ann.gesture_at(i) is not None else None
        if gt is None:
            continue
        near = [tb for _, tb, _ in obs.tracks if box_iou(tb, gt) > 0.15]
        for tb in near:
            if box_iou(tb, gt) >= config.min_overlap:
                finder.learn_skin(tb)
        if i % config.frame_step:
            continue
        for b in near + boxes_about(gt, 4, rng, 0.35, 0.5):
            win = localiser.context(finder, b)
            if win is not None:
                wins.append(np.stack(win) if localiser.view == "grey" else win)
                boxes.append(b)
                hands.append(gt)
    n = localiser.window_side
    shape = (0, 2, n, n) if localiser.view == "grey" else (0, n, n)
    return {"windows": np.stack(wins) if wins else np.zeros(shape, np.uint8),
            "boxes": np.asarray(boxes, np.float64).reshape(-1, 4), "hands": np.asarray(hands, np.float64).reshape(-1, 4)}


def collect_contexts(clips, config, localiser, progress: bool = False, workers: int = 1, cache=None):
    """The examples a localiser with ``localiser``'s settings learns on (``config``: a
    `TrainConfig`): on every ``frame_step``-th frame of a segment with an annotated box, the
    context windows of the tracker's boxes that overlap the hand box by IoU > 0.15 and of 4
    boxes about the hand box (centre moved by up to 0.35 of its sides, sides scaled by up to
    ``exp(+-0.5)``: about the spread of the tracker's boxes). The hand's colour model is taught
    as `train_model`'s cut teaches it.

    Each clip is cut on its own (its random boxes seeded by ``config.seed``, its file name and
    annotation): ``workers`` cut that many clips at once with the same examples as one, and
    ``cache`` (a `train.ContextCache`) keeps each clip's as it is cut and reuses them.

    Returns ``(windows, boxes, hands)``: the context windows (``(n, side, side)`` uint8, 0 =
    background; with view "grey" ``(n, 2, side, side)``, the grey square and its moving mask),
    and ``(n, 4)`` the boxes they are about and the annotated hand boxes."""
    from tqdm.auto import tqdm

    from handcoach.gestures.train import cut_each

    boxed = [c for c in clips if c.annotation is not None and c.annotation.segments and c.annotation.boxes]
    paths = [cache.path(c, config, localiser) for c in boxed] if cache is not None else None
    with tqdm(total=sum(c.n_frames for c in boxed), desc="localiser windows", unit="frame", disable=not progress) as bar:
        parts = cut_each(boxed, partial(_contexts_of_clip, config=config, localiser=localiser), bar, cache, paths,
                         workers)
    n = localiser.window_side
    shape = (0, 2, n, n) if localiser.view == "grey" else (0, n, n)
    windows = np.concatenate([p["windows"] for p in parts]) if parts else np.zeros(shape, np.uint8)
    boxes = np.concatenate([p["boxes"] for p in parts]) if parts else np.zeros((0, 4))
    hands = np.concatenate([p["hands"] for p in parts]) if parts else np.zeros((0, 4))
    return windows, boxes, hands


def fit_localiser(clips, config, progress: bool = False, epochs: int = 8, log=print, steps: int = 2,
                  view: str = "masked", channels=CHANNELS, workers: int = 1, work=None) -> BoxLocaliser:
    """Train a `BoxLocaliser` on the clips with annotated boxes (``config``: a `TrainConfig`),
    on `collect_contexts`' examples, each with `box_targets`. ``steps`` and ``view``: the
    trained localiser's `BoxLocaliser.steps` and `BoxLocaliser.view`; ``channels``, the filters
    of its three convolutions (`BoxLocaliser.channels`); ``workers`` cut that many clips at
    once, and a ``work`` folder keeps each clip's examples (in ``work/contexts``) for a run
    stopped part way or another fit. Needs PyTorch.

    Raises
    ------
    ValueError
        If no clip has annotated boxes on its segments' frames, or ``view`` is not in `VIEWS`.
    """
    if view not in VIEWS:
        raise ValueError(f"fit_localiser: view must be one of {VIEWS}. Got {view!r} instead.")
    from handcoach.gestures.cnn import TORCH_MISSING
    from handcoach.gestures.train import ContextCache

    try:
        import torch
    except ImportError:
        raise ImportError(TORCH_MISSING.replace("--classifier cnn", "--localiser")) from None
    from handcoach.gestures import _cnn_torch

    side = config.recognizer.window_side
    loc = BoxLocaliser(weights={}, channels=tuple(int(c) for c in channels), window_side=side, steps=steps, view=view)
    cache = ContextCache(Path(work) / "contexts", log=log) if work is not None else None
    wins, boxes, hands = collect_contexts(clips, config, loc, progress=progress, workers=workers, cache=cache)
    if not len(wins):
        raise ValueError("fit_localiser: no clip has annotated hand boxes on its segments' frames "
                         "(the localiser learns where the annotated box is).")
    inputs = view_inputs(wins[:, 0], wins[:, 1]) if view == "grey" else loc.inputs(wins)
    del wins
    targets = box_targets(boxes, hands)
    weights, losses = _cnn_torch.train_regression(inputs, targets, tuple(loc.channels), int(loc.hidden),
                                                  epochs=epochs, seed=config.seed, progress=progress,
                                                  torch=torch)
    loc.weights = weights
    loc.info = {"examples": int(len(inputs)), "epochs": int(epochs), "losses": [float(v) for v in losses]}
    log(f"localiser: {len(inputs)} context windows ({view} view), {epochs} epochs, loss {losses[0]:.4f} -> {losses[-1]:.4f}")
    return loc
