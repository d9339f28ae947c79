"""A rendered person who follows a prompt schedule: the "camera" of the recording tests."""
from __future__ import annotations

import numpy as np

from handcoach.datasets import Annotation, GestureStream, Segment, write_clip
from handcoach.gestures.recording import ScheduleConfig, prompt_schedule


FPS = 15.0
SIZE = (160, 120)
SCHEDULE = ScheduleConfig(gestures=("positive", "negative", "reward"), repeats=1, lead_s=1.0,
                          ready_s=1.0, hold_s=1.5, rest_s=1.0)


def render_person(path, schedule=SCHEDULE, seed=0, size=SIZE, fps=FPS, scene=False,
                  duration=None):
    """Render a person who follows ``schedule``'s prompts, a little late, as a .mkv clip.

    The person starts each hold 0.1-0.4 s after the prompt and ends it 0.2 s early to 0.3 s
    late (drawn from ``seed``). Returns the clip written with the rendered truth annotation.
    """
    stream = GestureStream(seed=seed, size=size, fps=fps, scene=scene)
    rng = np.random.default_rng(seed)
    for p in prompt_schedule(schedule):
        a = p.start + rng.uniform(0.1, 0.4)
        b = p.end + rng.uniform(-0.2, 0.3)
        stream.show(p.gesture, a, b - a)
    n = int(round((duration if duration is not None else schedule.duration) * fps))
    labels = []

    def frames():
        for i in range(n):
            f = stream.render(i / fps)
            labels.append(f.gesture)
            yield f.image

    # write_clip needs the annotation up front; the truth is only known after rendering, so
    # render into memory first (small clips).
    images = list(frames())
    segments, start = [], None
    for i, g in enumerate(labels + [None]):
        if start is not None and g != labels[start]:
            segments.append(Segment(start, i, labels[start]))
            start = None
        if start is None and g is not None:
            start = i
    ann = Annotation(1, fps, size, tuple(segments), meta={"rendered": True, "seed": seed})
    return write_clip(path, images, ann)


