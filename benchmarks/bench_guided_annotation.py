"""How close record-clips' guided annotation comes to the truth, against the untightened prompts.

A rendered person (`handcoach.datasets.stream.GestureStream`) follows record-clips' prompt
schedule the way people do: each hold starts 0.1-0.4 s after its prompt and ends 0.2 s early to
0.3 s late. The rendered video is fed to `record_clip` as the camera; the annotation it writes
is compared with the rendered truth, frame by frame at segment starts and ends. The baseline is
the prompt schedule itself (what the annotation would be without tightening).

Run:
    python benchmarks/bench_guided_annotation.py                     # 4 subjects x 2 scenes, 160x120
    python benchmarks/bench_guided_annotation.py --size 320x240       # as in the report
Writes guided_annotation.png (error histograms) into --out (default: a temporary folder).
"""
from __future__ import annotations

import argparse
import io
import tempfile
from pathlib import Path

import numpy as np

from handcoach.datasets import Annotation, GestureStream, Segment, write_clip
from handcoach.gestures.prompters import TerminalPrompter
from handcoach.gestures.recording import ScheduleConfig, open_camera, prompt_schedule, record_clip


def render_person(path, schedule, seed, size, fps, scene):
    """The person's video and the rendered truth segments."""
    stream = GestureStream(seed=seed, size=size, fps=fps, scene=scene)
    rng = np.random.default_rng(seed)
    for p in prompt_schedule(schedule):
        a = p.start + rng.uniform(0.1, 0.4)
        b = p.end + rng.uniform(-0.2, 0.3)
        stream.show(p.gesture, a, b - a)
    n = int(round(schedule.duration * fps))
    images, labels = [], []
    for i in range(n):
        f = stream.render(i / fps)
        images.append(f.image)
        labels.append(f.gesture)
    segments, start = [], None
    for i, g in enumerate(labels + [None]):
        if start is not None and g != labels[start]:
            segments.append(Segment(start, i, labels[start]))
            start = None
        if start is None and g is not None:
            start = i
    write_clip(path, images, Annotation(1, fps, size, tuple(segments)))
    return segments


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=4, help="subjects per scene")
    parser.add_argument("--first-seed", type=int, default=100,
                        help="seed of the first subject (the tuning used seeds 0-3)")
    parser.add_argument("--size", default="160x120")
    parser.add_argument("--fps", type=float, default=15.0)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    size = tuple(int(v) for v in args.size.split("x"))
    schedule = ScheduleConfig(repeats=args.repeats)
    prompts = prompt_schedule(schedule)
    out = args.out or Path(tempfile.mkdtemp(prefix="guided-"))
    out.mkdir(parents=True, exist_ok=True)
    from tqdm import tqdm

    rows = {}
    runs = [(scene, seed) for scene in (False, True)
            for seed in range(args.first_seed, args.first_seed + args.seeds)]
    for scene, seed in tqdm(runs, desc="subjects", unit="clip"):
        name = f"{'room' if scene else 'wall'}-{seed}"
        truth = render_person(out / "camera" / f"{name}.mkv", schedule, seed, size, args.fps, scene)
        result = record_clip(open_camera(str(out / "camera" / f"{name}.mkv")),
                             out / "recorded" / f"{name}.mkv", schedule,
                             TerminalPrompter(io.StringIO()), log=lambda s: None)
        got = result.segments
        assert [s.gesture for s in got] == [s.gesture for s in truth], name
        ours = [(g.start - t.start, g.end - t.end) for g, t in zip(got, truth)]
        fps = args.fps
        base = [(int(round(p.start * fps)) - t.start, int(round(p.end * fps)) - t.end)
                for p, t in zip(prompts, truth)]
        rows.setdefault("room" if scene else "wall", []).append(
            (np.array(ours), np.array(base), [s.source for s in got]))

    print(f"\n{len(prompts)} prompts per clip ({schedule.repeats} x 5 gestures), {size[0]}x{size[1]} "
          f"at {args.fps:g} fps, {args.seeds} subjects per scene")
    print(f"{'scene':6} {'method':10} {'start mean|err|':>15} {'start max':>9} {'end mean|err|':>13} "
          f"{'end max':>7} {'within 3':>8} {'held':>5}")
    hist = {}
    for scene, items in rows.items():
        ours = np.concatenate([o for o, _, _ in items])
        base = np.concatenate([b for _, b, _ in items])
        held = np.mean([s == "held" for _, _, src in items for s in src])
        for label, e in (("guided", ours), ("prompts", base)):
            within = np.mean(np.all(np.abs(e) <= 3, axis=1))
            print(f"{scene:6} {label:10} {np.abs(e[:, 0]).mean():15.2f} {np.abs(e[:, 0]).max():9d} "
                  f"{np.abs(e[:, 1]).mean():13.2f} {np.abs(e[:, 1]).max():7d} {within:8.0%} "
                  f"{held if label == 'guided' else float('nan'):5.0%}")
            hist[(scene, label)] = e
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.5), sharey=True)
    for ax, (scene, items) in zip(axes, rows.items()):
        for label in ("prompts", "guided"):
            e = hist[(scene, label)]
            ax.hist(np.concatenate([e[:, 0], e[:, 1]]), bins=np.arange(-20.5, 21.5), alpha=0.6,
                    label=label)
        ax.set_title(f"{scene}: segment start and end error")
        ax.set_xlabel("frames (annotation - truth)")
        ax.legend()
    axes[0].set_ylabel("segment edges")
    fig.tight_layout()
    fig.savefig(out / "guided_annotation.png", dpi=100)
    print(f"wrote {out / 'guided_annotation.png'}")


if __name__ == "__main__":
    main()
