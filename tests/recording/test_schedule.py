import pytest

from handcoach.gestures.recording import ScheduleConfig, parse_gestures, phase_at, prompt_schedule

SMALL = ScheduleConfig(gestures=("positive", "negative"), repeats=2, lead_s=2, ready_s=1,
                       hold_s=2, rest_s=1)


def test_prompt_schedule_gives_exact_ready_hold_and_rest_times():
    prompts = prompt_schedule(SMALL)
    assert [(p.gesture, p.ready, p.start, p.end, p.repeat) for p in prompts] == [
        ("positive", 2.0, 3.0, 5.0, 0), ("negative", 6.0, 7.0, 9.0, 0),
        ("positive", 10.0, 11.0, 13.0, 1), ("negative", 14.0, 15.0, 17.0, 1)]
    assert SMALL.duration == 18.0


def test_shuffled_schedule_is_a_seeded_permutation_per_repeat():
    config = ScheduleConfig(repeats=4, shuffle=True, seed=5)
    a = [p.gesture for p in prompt_schedule(config)]
    assert a == [p.gesture for p in prompt_schedule(config)]
    for r in range(4):
        assert sorted(a[5 * r:5 * r + 5]) == sorted(config.gestures)
    assert a != [p.gesture for p in prompt_schedule(ScheduleConfig(repeats=4))]


@pytest.mark.parametrize("t, kind, gesture, text", [
    (0.0, "countdown", None, "recording starts in 2..."),
    (2.5, "ready", "positive", "get ready: show POSITIVE in 1..."),
    (3.0, "hold", "positive", "HOLD POSITIVE still (2 s)"),
    (5.2, "rest", "positive", "rest: lower your hand"),
    (16.5, "hold", "negative", "HOLD NEGATIVE still (1 s)"),
    (17.9, "rest", "negative", "rest: lower your hand"),
    (18.0, "done", None, "done"),
])
def test_phase_at_tells_what_to_do_at_each_instant(t, kind, gesture, text):
    phase = phase_at(prompt_schedule(SMALL), SMALL, t)
    assert (phase.kind, phase.gesture, phase.text) == (kind, gesture, text)


def test_unknown_gesture_names_the_value_and_suggests_the_closest():
    with pytest.raises(ValueError, match="unknown gesture 'postive'.*Did you mean 'positive'"):
        parse_gestures("postive,negative")
    assert parse_gestures(" reward , neutral ") == ("reward", "neutral")


def test_schedule_config_rejects_zero_repeats_and_hold():
    with pytest.raises(ValueError, match="'repeats' field of ScheduleConfig must be an int >= 1"):
        ScheduleConfig(repeats=0)
    with pytest.raises(ValueError, match="'hold_s' field .* > 0. Got 0"):
        ScheduleConfig(hold_s=0)
