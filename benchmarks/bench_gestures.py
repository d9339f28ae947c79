"""Speed of the whole gesture pipeline, against a straightforward implementation of the same
stages in the same run (so the ratio holds on a loaded machine).

Ours: ROI at a working resolution (160 px wide) with a running-average background, moving
colour edges there too, filterpy Kalman, LBP on a 48x48 window with one bincount for all cells,
the five SVMs as one matrix product, no classification while nothing is tracked.
Straightforward: the same stages at full resolution with OpenCV's MOG2 for both branches,
LBP on a 64x64 window with a histogram per cell, scikit-learn's validated ``decision_function``
(with a CNN model, ``train-gestures --classifier cnn``: its layers by one cv2.filter2D per channel
pair, against our im2col matrix products).

Run (one core):
    python benchmarks/bench_gestures.py                 # 320x240 and 640x480, 300 rendered frames
    python benchmarks/bench_gestures.py --model model   # with a trained model (else a quick one)
    python benchmarks/bench_gestures.py --source drawn  # drawn blobs (one mover), no MuJoCo
"""
from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

cv2.setNumThreads(1)

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "gestures"))


def _frames(size, n, seed=0, source="render"):
    """Frames to time (their making is not timed): a rendered clip (the room, a person, other
    movers, camera noise — the hard case: several candidates tracked) or drawn blobs."""
    if source == "render":
        import tempfile

        from handcoach.datasets import open_clip, render_clip

        with tempfile.TemporaryDirectory(prefix="bench-gestures-") as tmp:  # gone once read
            path = Path(tmp) / "clip.mkv"
            render_clip(path, seed, size=size, fps=30.0)
            frames = [f for _, _, f in open_clip(path).frames()]
        while len(frames) < n:
            frames += frames[: n - len(frames)]
        return frames[:n]
    import synth

    frames = []
    g = synth.GESTURES
    k = 0
    while len(frames) < n:
        f, _, _ = synth.stream(g[k % 5], size=size, seed=seed, n_hold=30)
        frames += f
        k += 1
    return frames[:n]


def _quick_model():
    """A model trained on drawn clips (its weights do not change the timing)."""
    import tempfile

    import synth
    from handcoach.datasets import list_clips
    from handcoach.gestures import TrainConfig, train_model

    with tempfile.TemporaryDirectory(prefix="bench-gestures-") as tmp:
        folder = Path(tmp)
        for i in range(3):
            synth.write_clip(folder / f"c{i}.mkv", synth.GESTURES, seed=i)
        return train_model(list_clips(folder), TrainConfig(C_grid=(0.3,), threshold_grid=(0.0,), n_splits=2),
                           progress=False, log=lambda *a: None)


class Straightforward:
    """The same stages, written the obvious way."""

    def __init__(self, model):
        from filterpy.kalman import KalmanFilter

        self.mog = cv2.createBackgroundSubtractorMOG2(detectShadows=False)
        self.mog_edges = cv2.createBackgroundSubtractorMOG2(detectShadows=False)
        self.kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (9, 9))
        self.kf = KalmanFilter(dim_x=8, dim_z=4)
        self.kf.F = np.eye(8) + np.eye(8, k=4)
        self.kf.H = np.eye(4, 8)
        self.kf.R *= 4.0
        self.kf.Q *= 10.0
        self.clf = model.classifier
        self.mirror_reads = bool(getattr(model.config, "mirror_reads", False))
        self.side = model.descriptor.window_shape_[0]
        self.cnn = hasattr(model.classifier, "weights_")
        if self.cnn:
            return
        self.grid = model.descriptor.grid
        self.P, self.R, self.method = model.descriptor.P, model.descriptor.R, model.descriptor.method
        self.hog_cell = int(getattr(model.descriptor, "hog_cell", 0))
        self.ternary = float(getattr(model.descriptor, "ternary", 0.0))
        if self.ternary:
            from handcoach.gestures._lbp import code_table

            self.table = code_table(self.P, self.method)

    def _ternary_codes(self, win):
        """Upper and lower local ternary codes, each neighbour sampled with cv2.remap."""
        img = win.astype(np.float32)
        yy, xx = np.mgrid[0:self.side, 0:self.side].astype(np.float32)
        up = np.zeros(img.shape, np.int64)
        lo = np.zeros(img.shape, np.int64)
        for i in range(self.P):
            a = 2 * np.pi * i / self.P
            nb = cv2.remap(img, xx + np.float32(self.R * np.cos(a)), yy - np.float32(self.R * np.sin(a)),
                           cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
            up |= (nb - img >= self.ternary).astype(np.int64) << i
            lo |= (img - nb >= self.ternary).astype(np.int64) << i
        return [self.table[up], self.table[lo]]

    def _cnn(self, win):
        """The CNN's layers the obvious way: one cv2.filter2D per input/output channel pair."""
        from handcoach.gestures.cnn import window_inputs

        x = window_inputs(win.reshape(1, -1), win.shape)[0]  # 2, h, w
        wts = self.clf.weights_
        for name in ("conv1", "conv2", "conv3"):
            w, b = wts[f"{name}.w"], wts[f"{name}.b"]
            c_in = x.shape[0]
            k = int(round((w.shape[1] / c_in) ** 0.5))
            kern = w.reshape(-1, c_in, k, k)  # (out, in, ky, kx)
            y = np.empty((kern.shape[0],) + x.shape[1:], np.float32)
            for o in range(kern.shape[0]):
                acc = np.full(x.shape[1:], b[o], np.float32)
                for c in range(c_in):
                    acc += cv2.filter2D(x[c], -1, kern[o, c], borderType=cv2.BORDER_CONSTANT)
                y[o] = acc
            y = np.maximum(y, 0)
            x = y.reshape(y.shape[0], y.shape[1] // 2, 2, y.shape[2] // 2, 2).max(axis=(2, 4))
        h = np.maximum(x.reshape(-1) @ wts["dense.w"] + wts["dense.b"], 0)
        return h @ wts["out.w"] + wts["out.b"]

    def __call__(self, frame):
        fg = self.mog.apply(frame)
        fg = cv2.morphologyEx(fg, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
        fg = cv2.morphologyEx(fg, cv2.MORPH_CLOSE, self.kernel)
        n, labels, stats, _ = cv2.connectedComponentsWithStats(fg)
        edges = np.zeros(frame.shape[:2], np.uint8)
        for c in range(3):
            edges |= cv2.Canny(frame[:, :, c], 40, 110)
        colour_edges = frame * (edges[:, :, None] > 0)
        moving_edges = self.mog_edges.apply(colour_edges) & edges
        self.kf.predict()
        if n > 1:
            i = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
            x, y, w, h = stats[i, :4]
            self.kf.update(np.array([[x + w / 2], [y + h / 2], [w], [h]], float))
            cx, cy, w, h = self.kf.x[:4, 0]
            H, W = frame.shape[:2]
            x0, y0 = int(min(max(cx - w / 2, 0), W - 2)), int(min(max(cy - h / 2, 0), H - 2))
            x1, y1 = int(min(max(cx + w / 2, x0 + 2), W)), int(min(max(cy + h / 2, y0 + 2), H))
            grey = cv2.cvtColor(frame[y0:y1, x0:x1], cv2.COLOR_BGR2GRAY)
            mask = (fg[y0:y1, x0:x1] | moving_edges[y0:y1, x0:x1])
            win = cv2.resize(grey, (self.side, self.side))
            m = cv2.resize(mask, (self.side, self.side))
            win[m == 0] = 0
            if self.mirror_reads:  # the model reads each window mirrored too: so does this
                return (self._read(win) + self._read(np.ascontiguousarray(win[:, ::-1]))) / 2
            return self._read(win)
        return None

    def _read(self, win):
        """The classifier's scores of one window."""
        from skimage.feature import local_binary_pattern

        if self.cnn:
            return self._cnn(win)
        if self.ternary:
            all_codes = self._ternary_codes(win)
        else:
            all_codes = [local_binary_pattern(win, self.P, self.R, self.method)]
        feats = []
        rows, cols = self.grid
        nb = 2 ** self.P if self.method == "default" else (
            self.P + 2 if self.method == "uniform" else self.P * (self.P - 1) + 3)
        for codes in all_codes:
            for r in range(rows):
                for c in range(cols):
                    ys = slice(r * self.side // rows, (r + 1) * self.side // rows)
                    xs = slice(c * self.side // cols, (c + 1) * self.side // cols)
                    h_, _ = np.histogram(codes[ys, xs], bins=nb, range=(0, nb))
                    feats.append(np.sqrt(h_ / h_.size))
        if self.hog_cell:
            from skimage.feature import hog

            c = self.hog_cell
            feats.append(hog(win, orientations=9, pixels_per_cell=(c, c), cells_per_block=(2, 2),
                             block_norm="L2-Hys", feature_vector=True))
        return self.clf.decision_function(np.concatenate(feats)[None, :])


def bench(frames, model, repeats=3):
    """Frames per second of ours and of the straightforward stages, from the CPU time this
    process used (time.process_time: on a shared machine wall time measures the neighbours
    too) and from wall time; best of ``repeats``."""
    from handcoach.gestures import GestureRecognizer

    n = len(frames)
    best = {"ours_cpu": np.inf, "ours_wall": np.inf, "base_cpu": np.inf, "base_wall": np.inf}
    for _ in range(repeats):
        rec = GestureRecognizer(model)
        c0, w0 = time.process_time(), time.perf_counter()
        for i, f in enumerate(frames):
            rec.process(f, i / 30)
        best["ours_cpu"] = min(best["ours_cpu"], time.process_time() - c0)
        best["ours_wall"] = min(best["ours_wall"], time.perf_counter() - w0)
        base = Straightforward(model)
        c0, w0 = time.process_time(), time.perf_counter()
        for f in frames:
            base(f)
        best["base_cpu"] = min(best["base_cpu"], time.process_time() - c0)
        best["base_wall"] = min(best["base_wall"], time.perf_counter() - w0)
    return {k: n / v for k, v in best.items()}


class _Stages:
    """Exclusive wall time per stage of a running `GestureRecognizer`: each stage's callable is
    wrapped in place, and a stage called inside another (a window cut inside the classifier's
    reading) is counted in its own row only — unless the outer stage is ``whole`` (the
    localiser's cut of its context squares, which cuts them by `HandFinder.window`)."""

    def __init__(self):
        self.acc = {}
        self._stack = []  # [inner time, whole] of the stages running

    def wrap(self, name, fn, whole=False):
        self.acc.setdefault(name, 0.0)

        def timed(*args, **kwargs):
            if self._stack and self._stack[-1][1]:
                return fn(*args, **kwargs)  # part of a whole stage
            t0 = time.perf_counter()
            self._stack.append([0.0, whole])
            try:
                return fn(*args, **kwargs)
            finally:
                dt = time.perf_counter() - t0
                inner, _ = self._stack.pop()
                self.acc[name] += dt - inner
                if self._stack:
                    self._stack[-1][0] += dt
        return timed


class _Called:
    """A stage object called as ``obj(...)`` (`MotionROI`, `ColourEdgeROI`), timed; its other
    attributes are the object's."""

    def __init__(self, obj, timed_call):
        self._obj, self._call = obj, timed_call

    def __call__(self, *args, **kwargs):
        return self._call(*args, **kwargs)

    def __getattr__(self, name):
        return getattr(self._obj, name)


def profile(frames, model):
    """Per-stage time of our pipeline (ms per frame) as `GestureRecognizer.process` runs it:
    "other" is the rest of the frame (resizing, the decoders, bookkeeping)."""
    from handcoach.gestures import GestureRecognizer

    n = len(frames)
    rec = GestureRecognizer(model)
    f = rec.finder
    st = _Stages()
    f.motion = _Called(f.motion, st.wrap("motion", f.motion.__call__))
    f.edges = _Called(f.edges, st.wrap("edges", f.edges.__call__))
    if f.skin is not None:
        f.skin.prepare = st.wrap("skin", f.skin.prepare)
        f.skin.cut = st.wrap("skin", f.skin.cut)
    f._associate = st.wrap("track", f._associate)
    f.window = st.wrap("window", f.window)
    loc = rec._localiser
    if loc is not None:
        loc.context = st.wrap("localiser cut", loc.context, whole=True)
        loc.predict = st.wrap("localiser net", loc.predict)
    rec.classify_many = st.wrap("classify", rec.classify_many)
    total, ntracks = 0.0, 0
    for i, fr in enumerate(frames):
        t0 = time.perf_counter()
        rec.process(fr, i / 30)
        total += time.perf_counter() - t0
        ntracks += len(rec.last.boxes)
    print(f"   tracks per frame {ntracks / n:.2f}")
    out = {k: 1000 * v / n for k, v in st.acc.items()}
    out["other"] = 1000 * total / n - sum(out.values())
    return out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--model", type=Path, help="trained model (default: a quick one on drawn clips)")
    p.add_argument("--frames", type=int, default=300)
    p.add_argument("--profile", action="store_true", help="also print per-stage times")
    p.add_argument("--source", choices=("render", "drawn"), default="render",
                   help="rendered clip (default; needs MuJoCo) or drawn blobs")
    args = p.parse_args(argv)
    from handcoach.gestures import load_model

    model = load_model(args.model) if args.model else _quick_model()
    print(f"one core (cv2 threads {cv2.getNumThreads()}), {args.frames} frames, best of 3")
    print(f"{'size':>9} {'ours fps (cpu/wall)':>20} {'straightforward (cpu/wall)':>27} {'speed-up (cpu)':>15}")
    for size in ((320, 240), (640, 480)):
        frames = _frames(size, args.frames, source=args.source)
        r = bench(frames, model)
        print(f"{size[0]:>4}x{size[1]:<4} {r['ours_cpu']:10.0f} /{r['ours_wall']:6.0f}    "
              f"{r['base_cpu']:14.0f} /{r['base_wall']:6.0f}    {r['ours_cpu'] / r['base_cpu']:12.1f}x")
        if args.profile:
            prof = profile(frames, model)
            print("   ms/frame (wall): " + "  ".join(f"{k} {v:.3f}" for k, v in prof.items()))


if __name__ == "__main__":
    main()
