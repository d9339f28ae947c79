"""The camera channel's cost, teaching from a long video, and what the camera channel teaches.

Four measurements (each alone with --only):

cost      render + recognise seconds per simulated second of the camera channel (one scripted
          teacher holding corrections on and off, 50 Hz sends, 30 fps frames), against the
          keyboard channel carrying the same signals, and against a whole keyboard-channel
          COACH session step (env + learner) for scale. Process CPU seconds, one thread.
video     a 5-minute 640x480 video (a 30 s render of gestures repeated ten times, mp4v) taught
          from with `handcoach teach --video` in a child process limited to one thread; its CPU
          time against the video's 300 s says how much faster than real time it runs.
delay     from the teacher's intention to the bus, oracle vs recogniser, per subject: onset
          delay, feedback after the release, missed presses, wrong-sign correction events.
learning  COACH on cart-pole, N episodes, simulated subjects through the camera channel and
          through the keyboard channel (same seeds): AP, EC, first 5,000-step episode per
          subject. The paper's hand-gesture COACH AP is 3,383 (keyboard 4,317).

    python benchmarks/bench_camera_channel.py --only cost video
    python benchmarks/bench_camera_channel.py --only learning --subjects 0 1 2 --episodes 40
    python benchmarks/bench_camera_channel.py --only learning --oracle      # timing only
    python benchmarks/bench_camera_channel.py --only learning --oracle --keyboard-credit  # ablation

The gesture model: --model PATH, else ./handcoach-demo/model (from `handcoach demo`), else one
is trained on a small rendered clip set first. The machine is shared: CPU seconds of this
process are reported beside wall seconds, and rows of one run compare with each other.
"""
from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def _model(path: Path | None, work: Path):
    from handcoach.gestures import TrainConfig, load_model, save_model, train_model

    for cand in ([path] if path else []) + [Path("handcoach-demo/model"), work / "model"]:
        if cand is not None and cand.is_file():
            print(f"gesture model: {cand}")
            return load_model(cand), cand
    from handcoach.datasets import list_clips, render_clips

    print("gesture model: training one on 8 rendered clips ...")
    clips = work / "clips"
    render_clips(clips, 8, seed=1000, no_hand=1, progress=True)
    model = train_model(list_clips(clips), TrainConfig(frame_step=3, n_splits=3), progress=True)
    save_model(model, work / "model")
    return model, work / "model"


def _signals(seconds: float, dt: float):
    """A teacher holding "more" and "less" by turns: 0.8 s on, 0.7 s off."""
    from handcoach.learning import Signal

    out = []
    for k in range(int(round(seconds / dt))):
        t = k * dt
        phase = t % 3.0
        if phase < 0.8:
            out.append(Signal("correction", 1))
        elif 1.5 <= phase < 2.3:
            out.append(Signal("correction", -1))
        else:
            out.append(Signal())
    return out


def bench_cost(model, seconds: float) -> None:
    from handcoach.gestures.camera_channel import CameraStudio
    from handcoach.learning import FeedbackBus, KeyboardChannel
    from handcoach.learning.session import Session, SessionConfig

    dt = 0.02
    sigs = _signals(seconds, dt)
    print(f"\n== camera channel cost: {seconds:g} simulated seconds, 320x240 at 30 fps, 50 Hz sends")
    studio = CameraStudio(model, dt=dt, subject=0, seed=0)
    bus = FeedbackBus()
    ch = studio.channel(bus)
    c0, w0 = _cpu(), time.perf_counter()
    for k, s in enumerate(sigs):
        ch.send(k * dt, s)
        bus.take(k * dt + dt)
    c_cam, w_cam = _cpu() - c0, time.perf_counter() - w0
    st = studio.stats()
    bus = FeedbackBus()
    kb = KeyboardChannel(bus)
    c0 = _cpu()
    for k, s in enumerate(sigs):
        kb.send(k * dt, s)
        bus.take(k * dt + dt)
    c_kb = _cpu() - c0
    # a whole COACH session step (env + learner + keyboard teacher), for scale
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        cfg = SessionConfig(env="cartpole", learner="coach", subject=0, episodes=10_000, max_steps=5000)
        c0 = _cpu()
        steps = 0
        session = Session(cfg, Path(d) / "s")
        res = session.run(progress=False, stop_after=40)
        steps = sum(r["steps"] for r in res.rows)
        c_sess = _cpu() - c0
    sim_sess = steps * dt
    print(f"camera channel : {c_cam / seconds:.3f} CPU s per simulated s "
          f"(render {st['render_s_per_s']:.3f} + recognise {st['recognise_s_per_s']:.3f}; "
          f"wall {w_cam / seconds:.3f}); {st['frames']} frames, {1000 * c_cam / st['frames']:.1f} ms/frame")
    print(f"keyboard chan. : {c_kb / seconds:.5f} CPU s per simulated s")
    print(f"COACH session  : {c_sess / sim_sess:.4f} CPU s per simulated s (env + learner + teacher, "
          f"{steps} steps)")
    print(f"-> a camera-channel session costs about {(c_cam + c_sess / sim_sess * seconds) / seconds:.2f} s "
          f"per simulated second: a 40-episode cart-pole session that reaches 5,000-step episodes "
          f"(~2,000 simulated s) takes ~{2000 * (c_cam / seconds + c_sess / sim_sess) / 60:.0f} CPU min")
    print(f"gestures shown {st['shown']}; recognised {st['recognised']}")


def _make_long_video(path: Path, minutes: float, size=(640, 480), fps=30.0, chunk_s: float = 30.0) -> None:
    import cv2

    from handcoach.datasets import GestureStream

    stream = GestureStream(seed=11, size=size, fps=fps)
    t = 0.7
    gestures = ["positive", "neutral", "negative", "positive", "negative", "neutral"]
    k = 0
    while t < chunk_s - 2.5:
        d = 0.6 + 0.4 * (k % 3)
        stream.show(gestures[k % len(gestures)], t, d)
        t += d + 0.4
        k += 1
    n_chunk = int(chunk_s * fps)
    frames = [stream.frame(i / fps) for i in range(n_chunk)]
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, size)
    if not writer.isOpened():
        raise RuntimeError("cannot open an mp4v writer")
    reps = int(round(minutes * 60 / chunk_s))
    for _ in range(reps):
        for f in frames:
            writer.write(f)
    writer.release()


def bench_video(model_path: Path, work: Path, minutes: float) -> None:
    video = work / f"teacher-{minutes:g}min-640x480.mp4"
    print(f"\n== teach --video from a {minutes:g}-minute 640x480 video (one thread)")
    if not video.is_file():
        w0 = time.perf_counter()
        _make_long_video(video, minutes)
        print(f"(made {video} in {time.perf_counter() - w0:.0f} s)")
    out = work / "teach-video"
    if out.exists():
        import shutil

        shutil.rmtree(out)
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1",
               OPENCV_FOR_THREADS_NUM="1")
    code = ("import cv2, sys; cv2.setNumThreads(1); from handcoach.cli import main; "
            "sys.exit(main(sys.argv[1:]))")
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    w0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", code, "teach", "--video", str(video), "--gestures", str(model_path),
                           "--out", str(out), "--quiet"], env=env, capture_output=True, text=True)
    wall = time.perf_counter() - w0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    print(proc.stdout.strip())
    if proc.returncode != 0:
        print(proc.stderr.strip()[-2000:])
    seconds = minutes * 60
    print(f"video {seconds:.0f} s: CPU {cpu:.1f} s ({seconds / cpu:.1f}x faster than real time on one core), "
          f"wall {wall:.1f} s on the shared machine")


class OracleRecognizer:
    """Reads the gesture the stream is holding, through the same hold decoder: the camera
    channel's gesture timing without recognition errors (an ablation, not a recogniser)."""

    def __init__(self, studio, k: int = 3, release: int = 3):
        from handcoach.gestures import HoldDecoder

        self.studio = studio
        self.decoder = HoldDecoder(k=k, release=release)

    @property
    def current_hold(self):
        return self.decoder.current_hold

    def process(self, frame, t):
        ev = self.decoder.update(t, self.studio.stream.gesture_at(t) or "none", 1.0)
        return [] if ev is None else [ev]


def bench_delay(model, subjects) -> None:
    """From the teacher's intention to the bus: 8 presses of 0.4 s (alternating sign, 2 s apart)
    per subject, with the oracle and with the recogniser: onset delay, how long feedback goes on
    after the release, presses missed, correction events of the wrong sign."""
    from handcoach.gestures.camera_channel import CameraStudio
    from handcoach.learning import FeedbackBus, Signal

    presses = [(1.0 + 2 * i, 1.4 + 2 * i, 1 if i % 2 == 0 else -1) for i in range(8)]
    print("\n== channel delay: 8 presses of 0.4 s per subject")
    for n in subjects:
        for oracle in (True, False):
            studio = CameraStudio(model, dt=0.02, subject=n, seed=0)
            if oracle:
                studio.recognizer = OracleRecognizer(studio)
                studio.stream.frame = lambda t: None
            bus = FeedbackBus()
            ch = studio.channel(bus)
            got = []
            for k in range(int(17.5 / 0.02)):
                t = k * 0.02
                sig = next((Signal("correction", v) for a, b, v in presses if a <= t < b), Signal())
                ch.send(t, sig)
                got += [f for f in bus.take(t + 0.02) if f.kind == "correction"]
            on, off, wrong, miss = [], [], 0, 0
            for a, b, v in presses:
                fbs = [f for f in got if a <= f.t < a + 2.0]
                right = [f for f in fbs if f.value == v]
                wrong += len(fbs) - len(right)
                if right:
                    on.append(right[0].t - a)
                    off.append(right[-1].t - b)
                else:
                    miss += 1
            fmt = lambda xs: f"{np.mean(xs):.2f}" if xs else "-"
            print(f"subject {n} {'oracle' if oracle else 'recogniser':>10}: onset {fmt(on)} s, "
                  f"published {fmt(off)} s after release, missed {miss}/8, wrong-sign events "
                  f"{wrong} of {len(got)} (channel_delay_s {studio.channel_delay_s():.2f})", flush=True)


def bench_learning(model_path: Path, work: Path, subjects, episodes: int, oracle: bool = False,
                   after_end_s: float = 0.8, keyboard_credit: bool = False) -> None:
    """COACH through both channels. The teacher's reaction to a fall counts for ``after_end_s``
    (as in the experiments); the camera channel's credit window is the keyboard's moved by the
    channel's delay (`CameraStudio.credit_window`) unless ``keyboard_credit``."""
    import dataclasses
    import shutil

    from handcoach.learning.credit import UniformDelay

    from handcoach.commands._camera import camera_studio, describe_costs
    from handcoach.learning.metrics import first_episode_reaching
    from handcoach.learning.session import Session, SessionConfig

    what = " (oracle recognition: gesture timing only)" if oracle else ""
    print(f"\n== COACH on cart-pole, {episodes} episodes: camera channel{what} vs keyboard channel")
    print(f"after_end_s {after_end_s:g}; camera credit window "
          f"{'the keyboard one' if keyboard_credit else 'moved by the channel delay'}")
    print(f"{'subject':>7} {'channel':>8} {'AP':>8} {'EC':>5} {'first 5000':>10} {'sim s':>7} {'CPU s':>7}")
    for n in subjects:
        for channel in ("keyboard", "camera"):
            cfg = SessionConfig(env="cartpole", learner="coach", subject=n, episodes=episodes,
                                channel=channel, after_end_s=after_end_s,
                                source_params={"gestures": str(model_path)} if channel == "camera" else {})
            out = work / f"learn-{channel}-s{n}"
            shutil.rmtree(out, ignore_errors=True)
            studio = camera_studio(cfg, model_path) if channel == "camera" else None
            if studio is not None and oracle:
                studio.recognizer = OracleRecognizer(studio)
                studio.stream.frame = lambda t: None   # the oracle reads the schedule, not pixels
            if studio is not None and not keyboard_credit:
                low, high = studio.credit_window()
                cfg = dataclasses.replace(cfg, learner_params={"delay": UniformDelay(low, high).to_dict()})
            c0 = _cpu()
            res = Session(cfg, out, channel_factory=None if studio is None else studio.channel).run(progress=True)
            cpu = _cpu() - c0
            steps = [r["steps"] for r in res.rows]
            top = first_episode_reaching(steps, 5000)
            print(f"{n:>7} {channel:>8} {res.ap:>8,.0f} {str(res.ec):>5} {str(top):>10} "
                  f"{sum(steps) * 0.02:>7.0f} {cpu:>7.0f}   {out}", flush=True)
            if studio is not None:
                print("        " + describe_costs(studio))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--only", nargs="+", choices=["cost", "video", "delay", "learning"], default=["cost", "video"])
    p.add_argument("--model", type=Path)
    p.add_argument("--work", type=Path, default=Path("/tmp/handcoach-bench-camera"))
    p.add_argument("--seconds", type=float, default=30.0, help="simulated seconds for the cost run")
    p.add_argument("--minutes", type=float, default=5.0, help="length of the long video")
    p.add_argument("--subjects", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--episodes", type=int, default=40)
    p.add_argument("--oracle", action="store_true",
                   help="learning: read the shown gesture instead of recognising it (timing only; "
                        "no frame is rendered, so the costs printed are not the channel's)")
    p.add_argument("--after-end", type=float, default=0.8,
                   help="learning: seconds the teacher's reaction to a fall counts (default 0.8)")
    p.add_argument("--keyboard-credit", action="store_true",
                   help="learning: the camera channel keeps the keyboard's credit window (ablation)")
    args = p.parse_args()
    args.work.mkdir(parents=True, exist_ok=True)
    import cv2

    cv2.setNumThreads(1)
    model, model_path = _model(args.model, args.work)
    if "cost" in args.only:
        bench_cost(model, args.seconds)
    if "video" in args.only:
        bench_video(model_path, args.work, args.minutes)
    if "delay" in args.only:
        bench_delay(model, args.subjects)
    if "learning" in args.only:
        bench_learning(model_path, args.work, args.subjects, args.episodes, oracle=args.oracle,
                       after_end_s=args.after_end, keyboard_credit=args.keyboard_credit)


if __name__ == "__main__":
    main()
