from types import SimpleNamespace

import numpy as np
import pytest
import synth

from handcoach.gestures.holds import StillnessConfig, StillnessMeter, still_runs, tighten
from handcoach.gestures.recording import Prompt


def test_still_runs_lists_runs_of_true_with_exclusive_ends():
    still = np.array([1, 1, 0, 0, 1, 1, 1, 0, 1], bool)
    assert still_runs(still) == [(0, 2), (4, 7), (8, 9)]
    assert still_runs(still, 1, 6) == [(1, 2), (4, 6)]


def _meter(motion, area, windows, fps=10.0, lag=1, **config):
    n = len(motion)
    return SimpleNamespace(times=[i / fps for i in range(n)], motion=list(motion),
                           area=list(area), windows=windows, lag=lag,
                           config=StillnessConfig(**config))


def test_tighten_finds_the_calm_run_between_entry_and_exit_bursts():
    # hand rises (motion) at frames 11-13, held still 14..25, leaves at 26-28
    motion = [0.0] * 40
    for i in (11, 12, 13, 26, 27, 28):
        motion[i] = 0.2
    area = [0.0] * 11 + [0.3] * 18 + [0.0] * 11
    prompts = [Prompt("reward", 1.0, 1.5, 2.5, 0)]
    motion[19] = 0.1  # a drift inside the hold, below the burst threshold, does not split it
    segs = tighten(prompts, _meter(motion, area, [(0, 10, 36)], min_hold_s=0.3))
    assert [(s.start, s.end, s.gesture, s.source) for s in segs] == [(13, 26, "reward", "held")]


def test_tighten_keeps_the_prompt_when_no_hand_came_in_and_drops_unrecorded_prompts():
    motion, area = [0.0] * 30, [0.0] * 30
    prompts = [Prompt("neutral", 0.5, 1.0, 2.0, 0), Prompt("positive", 2.5, 3.0, 4.0, 0)]
    segs = tighten(prompts, _meter(motion, area, [(0, 5, 25), (1, 25, 30)]))
    # the first prompt was recorded to its end; the second stopped mid-hold (30 frames = 2.9 s)
    assert [(s.start, s.end, s.gesture, s.source) for s in segs] == [(10, 20, "neutral", "prompt")]


def test_tightened_segments_never_overlap_even_when_holds_run_into_each_other():
    motion = [0.0] * 60
    for i in (8, 9, 50, 51):
        motion[i] = 0.3
    area = [0.3] * 60
    prompts = [Prompt("positive", 0.5, 1.0, 2.0, 0), Prompt("negative", 2.0, 2.5, 3.5, 0)]
    meter = _meter(motion, area, [(0, 5, 30), (1, 20, 55)], late_s=1.0)
    segs = tighten(prompts, meter)
    # the first hold runs into the second prompt's time; the second gets what is left
    assert [(s.start, s.end, s.gesture, s.source) for s in segs] == [
        (9, 30, "positive", "held"), (30, 35, "negative", "prompt")]


def test_stillness_meter_sees_a_drawn_hand_held_between_entering_and_leaving():
    frames, _, (hold_start, hold_end) = synth.stream("neutral", size=(160, 120), n_before=12,
                                                     n_enter=6, n_hold=20, n_leave=6)
    fps = 10.0
    prompts = [Prompt("neutral", 0.9, hold_start / fps, hold_end / fps, 0)]
    meter = StillnessMeter(prompts, fps, StillnessConfig(lag_s=0.1))
    for i, f in enumerate(frames):
        meter.update(f, i / fps)
    assert meter.boxes[0] is None and meter.boxes[hold_start + 5] is not None
    (seg,) = tighten(prompts, meter)
    assert seg.source == "held"
    assert abs(seg.start - hold_start) <= 1 and abs(seg.end - hold_end) <= 1


def test_stillness_config_rejects_negative_thresholds():
    with pytest.raises(ValueError, match="'still_fraction' field of StillnessConfig"):
        StillnessConfig(still_fraction=-1)
