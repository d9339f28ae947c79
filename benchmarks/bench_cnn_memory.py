"""Peak memory of turning a CNN training's windows into the network's input, against the
one-pass version of the same arithmetic in the same run.

`WindowCNN.fit` standardises every training window into a ``(n, 2, 48, 48)`` float32 array;
done in one pass (the baseline: numpy's whole-array temporaries of the mask, the products and
the stacked result) a training of 400 rendered clips (330,071 windows) peaked at 20 GB. Ours
(`cnn.window_inputs`) fills one preallocated array `cnn.INPUT_CHUNK` windows at a time. The
two give the same array, bit for bit (checked here too).

Run:
    python benchmarks/bench_cnn_memory.py              # 100,000 windows of 48 x 48
    python benchmarks/bench_cnn_memory.py --windows 20000
"""
from __future__ import annotations

import argparse
import time
import tracemalloc

import numpy as np

from handcoach.gestures.cnn import window_inputs


def one_pass(X, window_shape):
    """The baseline: the same standardisation over the whole array at once."""
    h, w = window_shape
    x = np.asarray(X, dtype=np.float32).reshape(-1, h, w)
    m = (x > 0).astype(np.float32)
    n = m.sum(axis=(1, 2), keepdims=True) + 1e-3
    mu = (x * m).sum(axis=(1, 2), keepdims=True) / n
    sd = np.sqrt((((x - mu) ** 2) * m).sum(axis=(1, 2), keepdims=True) / n) + 5.0
    return np.stack([(x - mu) / sd * m, m], axis=1)


def measure(fn, X):
    """``(result, peak bytes allocated beyond the input, seconds)``."""
    tracemalloc.start()
    tracemalloc.reset_peak()
    t = time.perf_counter()
    out = fn(X, (48, 48))
    seconds = time.perf_counter() - t
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return out, peak, seconds


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--windows", type=int, default=100_000)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    # windows as train_model hands them over: float32 rows, the blanked background 0
    X = (rng.integers(1, 256, (args.windows, 48 * 48), dtype=np.uint8)
         * (rng.random((args.windows, 48 * 48), dtype=np.float32) < 0.5)).astype(np.float32)
    output_gb = args.windows * 2 * 48 * 48 * 4 / 1e9
    print(f"{args.windows} windows of 48 x 48 (input {X.nbytes / 1e9:.2f} GB, output {output_gb:.2f} GB)")
    base, base_peak, base_s = measure(one_pass, X)
    ours, ours_peak, ours_s = measure(window_inputs, X)
    if not np.array_equal(base, ours):
        raise SystemExit("window_inputs differs from the one-pass baseline")
    print(f"one pass (baseline): peak {base_peak / 1e9:.2f} GB beyond the input, {base_s:.2f} s")
    print(f"window_inputs:       peak {ours_peak / 1e9:.2f} GB beyond the input, {ours_s:.2f} s "
          f"({base_peak / ours_peak:.1f}x less)")


if __name__ == "__main__":
    main()
