"""Peak memory of turning a CNN training's windows into the network's input, against the
one-pass version of the same arithmetic in the same run.

`WindowCNN.fit` standardises every training window into a ``(n, 2, 48, 48)`` float32 array;
done in one pass (the baseline: numpy's whole-array temporaries of the mask, the products and
the stacked result) a training of 400 rendered clips (330,071 windows) peaked at 20 GB. Ours
(`cnn.window_inputs`) fills one preallocated array `cnn.INPUT_CHUNK` windows at a time. The
two give the same array, bit for bit (checked here too). The same for a grey-view localiser's
context windows (`cnn.view_inputs`: the grey squares and their moving masks), whose one-pass
version took a localiser fit on 800 clips (411,183 windows) to 22.4 GB at the peak.

`--fit` measures a whole `WindowCNN.fit` instead (one epoch; needs PyTorch): the peak resident
memory of a process that fits the network on the windows as `train_model` now hands them over
(uint8, each batch standardised as it is drawn), against one that holds what the last version
held through its fit (the windows as float32 rows and every window's standardised input, made
up front). Each runs in a fresh process of its own.

Run:
    python benchmarks/bench_cnn_memory.py              # 100,000 windows of 48 x 48
    python benchmarks/bench_cnn_memory.py --windows 20000
    python benchmarks/bench_cnn_memory.py --fit --windows 100000
"""
from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
import tracemalloc

import numpy as np

from handcoach.gestures.cnn import view_inputs, window_inputs


def one_pass(X, window_shape):
    """The baseline: the same standardisation over the whole array at once."""
    h, w = window_shape
    x = np.asarray(X, dtype=np.float32).reshape(-1, h, w)
    m = (x > 0).astype(np.float32)
    n = m.sum(axis=(1, 2), keepdims=True) + 1e-3
    mu = (x * m).sum(axis=(1, 2), keepdims=True) / n
    sd = np.sqrt((((x - mu) ** 2) * m).sum(axis=(1, 2), keepdims=True) / n) + 5.0
    return np.stack([(x - mu) / sd * m, m], axis=1)


def one_pass_view(greys, masks):
    """The baseline of `cnn.view_inputs`: its arithmetic over the whole array at once."""
    x = np.asarray(greys, dtype=np.float32)
    mu = x.mean(axis=(1, 2), keepdims=True)
    sd = x.std(axis=(1, 2), keepdims=True) + 5.0
    return np.stack([(x - mu) / sd, (np.asarray(masks) >= 128).astype(np.float32)], axis=1)


def measure(fn, *args):
    """``(result, peak bytes allocated beyond the input, seconds)``."""
    tracemalloc.start()
    tracemalloc.reset_peak()
    t = time.perf_counter()
    out = fn(*args)
    seconds = time.perf_counter() - t
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return out, peak, seconds


def _windows(n):
    """``n`` random windows of 48 x 48, flattened uint8 rows, the blanked background 0, and labels."""
    rng = np.random.default_rng(0)
    X = rng.integers(1, 256, (n, 48 * 48), dtype=np.uint8) * (rng.random((n, 48 * 48), dtype=np.float32) < 0.5)
    return X.astype(np.uint8), np.array(["positive", "negative", "none"])[rng.integers(0, 3, n)]


def fit_child(n, how):
    """In a process of its own: one epoch of `WindowCNN.fit` on ``n`` windows (``how``: "ours",
    uint8 windows; "baseline", what the last version held); prints its peak RSS and time."""
    from handcoach.gestures.cnn import WindowCNN

    X, y = _windows(n)
    held = None
    if how == "baseline":
        X = X.astype(np.float32)             # train_model's rows were float32
        held = window_inputs(X, (48, 48))    # and every window's input was made before the fit
    t = time.perf_counter()
    WindowCNN(epochs=1, window_shape=(48, 48)).fit(X, y)
    seconds = time.perf_counter() - t
    del held
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # kB on Linux
    print(json.dumps({"peak": peak, "seconds": seconds}))


def fit_main(n):
    try:
        import torch  # noqa: F401
    except ImportError:
        raise SystemExit("--fit needs PyTorch: .venv/bin/pip install torch --index-url "
                         "https://download.pytorch.org/whl/cpu") from None
    print(f"WindowCNN.fit, one epoch on {n} windows of 48 x 48 (uint8 {n * 48 * 48 / 1e9:.2f} GB, "
          f"as network inputs {n * 2 * 48 * 48 * 4 / 1e9:.2f} GB), each in a fresh process")
    res = {}
    for how in ("baseline", "ours"):
        out = subprocess.run([sys.executable, __file__, "--fit-child", how, "--windows", str(n)],
                             capture_output=True, text=True, check=True)
        res[how] = json.loads(out.stdout.strip().splitlines()[-1])
    b, o = res["baseline"], res["ours"]
    print(f"the last version (float32 rows, inputs made up front): peak RSS {b['peak'] / 1e9:.2f} GB, "
          f"{b['seconds']:.0f} s")
    print(f"ours (uint8 windows, each batch's inputs as drawn):    peak RSS {o['peak'] / 1e9:.2f} GB, "
          f"{o['seconds']:.0f} s ({b['peak'] / o['peak']:.1f}x less)")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--windows", type=int, default=100_000)
    ap.add_argument("--fit", action="store_true", help="measure a whole fit's peak memory (needs PyTorch)")
    ap.add_argument("--fit-child", choices=("ours", "baseline"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.fit_child:
        return fit_child(args.windows, args.fit_child)
    if args.fit:
        return fit_main(args.windows)
    # windows as train_model hands them over to the standardisation, the blanked background 0
    X = _windows(args.windows)[0].astype(np.float32)
    output_gb = args.windows * 2 * 48 * 48 * 4 / 1e9
    print(f"{args.windows} windows of 48 x 48 (input {X.nbytes / 1e9:.2f} GB, output {output_gb:.2f} GB)")
    base, base_peak, base_s = measure(one_pass, X, (48, 48))
    ours, ours_peak, ours_s = measure(window_inputs, X, (48, 48))
    if not np.array_equal(base, ours):
        raise SystemExit("window_inputs differs from the one-pass baseline")
    print(f"one pass (baseline): peak {base_peak / 1e9:.2f} GB beyond the input, {base_s:.2f} s")
    print(f"window_inputs:       peak {ours_peak / 1e9:.2f} GB beyond the input, {ours_s:.2f} s "
          f"({base_peak / ours_peak:.1f}x less)")
    del X, base, ours
    # a grey-view localiser's context windows: grey squares and their moving masks, uint8
    rng = np.random.default_rng(1)
    W = rng.integers(0, 256, (args.windows, 2, 48, 48), dtype=np.uint8)
    print(f"{args.windows} grey-view context windows (input {W.nbytes / 1e9:.2f} GB, output {output_gb:.2f} GB)")
    base, base_peak, base_s = measure(one_pass_view, W[:, 0], W[:, 1])
    ours, ours_peak, ours_s = measure(view_inputs, W[:, 0], W[:, 1])
    if not np.array_equal(base, ours):
        raise SystemExit("view_inputs differs from the one-pass baseline")
    print(f"one pass (baseline): peak {base_peak / 1e9:.2f} GB beyond the input, {base_s:.2f} s")
    print(f"view_inputs:         peak {ours_peak / 1e9:.2f} GB beyond the input, {ours_s:.2f} s "
          f"({base_peak / ours_peak:.1f}x less)")


if __name__ == "__main__":
    main()
