"""Renderer speed: the streaming GestureStream vs a direct MuJoCo render per frame, and
render-clips throughput including FFV1 writing.

    python benchmarks/bench_render.py [--frames 900] [--clips 2] [--size 320x240]

Runs on one core (OpenCV and BLAS threads set to 1). Both renderers run in the same process
one after the other, so their ratio stays meaningful on a shared machine.
"""
from __future__ import annotations

import argparse
import os
import tempfile
import time

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=900)
    ap.add_argument("--direct-frames", type=int, default=40)
    ap.add_argument("--clips", type=int, default=2)
    ap.add_argument("--streams", type=int, default=4, help="subjects (streams) to time")
    ap.add_argument("--size", default="320x240")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    w, h = (int(v) for v in args.size.split("x"))

    import cv2
    import numpy as np

    cv2.setNumThreads(1)
    from handcoach.datasets import GESTURES, GestureStream, render_clips
    from handcoach.datasets.hand import POSES, HandModel

    fps = 30.0
    rates, cpu_rates = [], []
    for seed in range(args.seed, args.seed + args.streams):
        stream = GestureStream(seed=seed, size=(w, h), fps=fps)
        t0, k = 0.6, 0
        horizon = args.frames / fps
        while t0 < horizon:
            stream.show(GESTURES[k % 5], t0, 1.2)
            t0 += 1.2 + (0.5 if k % 2 else 1.6)
            k += 1
        t = time.perf_counter()
        for i in range(args.frames):  # first pass renders each sprite once
            stream.frame(i / fps)
        first = time.perf_counter() - t
        t, c = time.perf_counter(), time.process_time()
        for i in range(args.frames):
            stream.frame(i / fps)
        cached = time.perf_counter() - t
        cpu = time.process_time() - c
        rates.append(args.frames / cached)
        cpu_rates.append(args.frames / cpu)
        jpeg = f"JPEG q{stream.camera.jpeg}" if stream.camera.jpeg else "no JPEG"
        print(f"GestureStream {w}x{h} seed {seed} ({jpeg}): {args.frames / cached:.0f} "
              f"frames/s with cached sprites ({1000 * cached / args.frames:.2f} ms/frame; "
              f"{args.frames / cpu:.0f} frames per CPU-second); "
              f"first pass with {len(stream.sprites)} sprite renders: "
              f"{args.frames / first:.0f} frames/s")
    stream_fps = float(np.median(rates))
    print(f"GestureStream {w}x{h}: median {stream_fps:.0f} frames/s wall-clock over "
          f"{len(rates)} subjects (min {min(rates):.0f}); median "
          f"{float(np.median(cpu_rates)):.0f} frames per CPU-second (min "
          f"{min(cpu_rates):.0f}), the one-core figure on a shared machine")

    hand = HandModel(size=max(w, h))
    hand.set_appearance((0.8, 0.6, 0.48), (0.86, 0.66, 0.55), (0.9, 0.75, 0.72), None)
    names = list(POSES)
    t, c = time.perf_counter(), time.process_time()
    for i in range(args.direct_frames):
        hand.render(POSES[names[i % len(names)]], 90 + (i % 7) * 5, (i % 5) * 5)
    direct = time.perf_counter() - t
    direct_cpu = time.process_time() - c
    print(f"direct MuJoCo render per frame ({max(w, h)}x{max(w, h)}, colour + mask, no "
          f"compositing): {args.direct_frames / direct:.1f} frames/s "
          f"({1000 * direct / args.direct_frames:.1f} ms/frame; "
          f"{args.direct_frames / direct_cpu:.1f} per CPU-second); the stream is "
          f"{stream_fps / (args.direct_frames / direct):.0f}x faster")

    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        clips = render_clips(tmp, args.clips, seed=args.seed, size=(w, h), fps=fps,
                             progress=False)
        spent = time.perf_counter() - t
        n = sum(c.n_frames for c in clips)
        size = sum(os.path.getsize(c.path) for c in clips)
    print(f"render-clips {w}x{h}: {args.clips} clips, {n} frames ({n / fps:.0f} s of video) "
          f"in {spent:.1f} s = {n / spent:.0f} frames/s, {spent / args.clips:.1f} s/clip, "
          f"written as FFV1 .mkv ({size / n / 1024:.0f} KiB/frame)")


if __name__ == "__main__":
    main()
