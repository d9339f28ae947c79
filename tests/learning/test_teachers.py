"""The simulated teacher behaves like a person: late, rate-limited, holding, lapsing, erring."""
import dataclasses

import numpy as np
import pytest

from handcoach.learning.feedback import Signal
from handcoach.learning.teachers import MIN_REACTION_S, SimulatedTeacher, Traits, subject_traits

ATTENTIVE = dict(lapse_start=0.0, lapse_end=0.0, mistake_rate=0.0)


def _teacher(traits, seed=0):
    # Stand-in world: the observation *is* the right action a*.
    return SimulatedTeacher(None, traits, np.random.default_rng(seed), controller=lambda obs: obs)


def _run(teacher, a_star, action, dt, kind="correction"):
    """Signals for a* = a_star(t), agent action = action(t), one per control step."""
    out = []
    for k in range(len(a_star)):
        t = k * dt
        out.append(teacher.signal(t, np.array([a_star[k]]), np.array([action[k]]), kind))
    return out


def _holds(signals):
    """(start index, length, value) of every run of equal active signals."""
    holds, start = [], None
    for i, s in enumerate(signals + [Signal()]):
        prev = signals[i - 1] if i else Signal()
        if s != prev:
            if prev.active:
                holds.append((start, i - start, prev.value))
            start = i
    return holds


def test_press_comes_one_reaction_delay_after_the_error_appears():
    dt = 0.02
    lags = []
    for seed in range(40):
        tr = Traits(reaction_mean=0.3, reaction_sd=0.05, **ATTENTIVE)
        teacher = _teacher(tr, seed)
        n = 150  # 3 s; the error appears at step 50 (t = 1.0 s)
        a_star = np.where(np.arange(n) >= 50, 1.0, 0.0)
        signals = _run(teacher, a_star, np.zeros(n), dt)
        first = next(i for i, s in enumerate(signals) if s.active)
        assert signals[first] == Signal("correction", 1)
        lags.append((first - 50) * dt)
    assert min(lags) >= MIN_REACTION_S - 1e-9
    assert np.mean(lags) == pytest.approx(0.3, abs=0.03)


def test_key_is_held_while_the_seen_action_stays_wrong_and_released_once_it_looks_right():
    dt = 0.02
    tr = Traits(reaction_mean=0.3, reaction_sd=0.0, **ATTENTIVE)
    teacher = _teacher(tr)
    n = 300
    a_star = np.ones(n)
    action = np.where(np.arange(n) < 150, 0.0, 1.0)  # the agent gets it right at step 150 (3 s)
    signals = _run(teacher, a_star, action, dt)
    holds = _holds(signals)
    # One long hold: a press 0.3 s after the start, released 0.3 s after the agent is right.
    assert len(holds) == 1
    start, length, value = holds[0]
    assert value == 1 and start == 15
    assert start + length == 150 + 15


def test_presses_are_rate_limited_and_held_at_least_the_minimum():
    dt = 0.02
    tr = Traits(max_press_rate=3.0, min_hold=0.15, reaction_sd=0.05, **ATTENTIVE)
    teacher = _teacher(tr, seed=3)
    n = 1500  # 30 s of an error that flips sign every 0.1 s: a person cannot keep up
    a_star = np.where((np.arange(n) // 5) % 2 == 0, 1.0, -1.0)
    signals = _run(teacher, a_star, np.zeros(n), dt)
    holds = _holds(signals)
    starts = np.array([h[0] for h in holds]) * dt
    assert len(holds) <= 3.0 * 30 + 1
    assert np.min(np.diff(starts)) >= 1 / 3.0 - 1e-9
    assert min(h[1] for h in holds) * dt >= 0.15 - 1e-9


def test_wrong_keys_come_at_the_mistake_rate_and_are_let_go_quickly():
    dt = 0.02
    tr = Traits(mistake_rate=0.2, lapse_start=0.0, lapse_end=0.0, dead_band=0.1)
    values, lengths = [], []
    for seed in range(30):
        teacher = _teacher(tr, seed)
        n = 500
        # The error keeps coming back: wrong for 0.6 s, right for 0.6 s.
        a_star = np.where((np.arange(n) // 30) % 2 == 0, 1.0, 0.0)
        for start, length, value in _holds(_run(teacher, a_star, np.zeros(n), dt)):
            values.append(value)
            lengths.append(length)
    values = np.array(values)
    wrong = np.mean(values == -1)
    assert 0.12 < wrong < 0.28  # 0.2 within a few binomial sd of ~300 presses
    assert np.mean(np.array(lengths)[values == -1]) < np.mean(np.array(lengths)[values == 1])


def test_attention_lapses_grow_over_training():
    dt = 0.2
    tr = Traits(lapse_start=0.02, lapse_end=0.3, lapse_tau=600.0, lapse_duration=1.0,
                mistake_rate=0.0, reaction_sd=0.0)
    n = 15000  # 3000 s of an error that never goes away: silence is inattention
    silent = np.array([
        [not s.active for s in _run(_teacher(tr, seed), np.ones(n), np.zeros(n), dt)]
        for seed in range(4)
    ])
    early, late = silent[:, 5:1500].mean(), silent[:, -3000:].mean()
    assert 0.02 < early < 0.15
    assert 0.2 < late < 0.4


def test_evaluative_teacher_rewards_close_actions_once_per_press():
    dt = 0.02
    tr = Traits(tolerance=0.25, max_press_rate=4.0, min_hold=0.12, **ATTENTIVE)
    teacher = _teacher(tr)
    n = 500
    action = np.where(np.arange(n) < 250, 0.9, 0.0)  # good for 5 s, then bad
    signals = _run(teacher, np.ones(n), action, dt, kind="evaluation")
    holds = _holds(signals)
    assert all(s.kind in (None, "evaluation") for s in signals)
    early = [v for s, _, v in holds if s < 250]
    late = [v for s, _, v in holds if s > 250 + 30]
    assert early and set(early) == {1}
    assert late and set(late) == {-1}
    starts = np.array([h[0] for h in holds]) * dt
    assert np.min(np.diff(starts)) >= 1 / 4.0 - 1e-9
    assert len(holds) <= 4.0 * 10 + 1


def test_no_signal_for_a_learner_that_listens_to_nothing():
    teacher = _teacher(Traits(**ATTENTIVE))
    signals = _run(teacher, np.ones(200), np.zeros(200), 0.02, kind=None)
    assert not any(s.active for s in signals)


def test_same_seed_same_signals_and_reset_forgets_the_episode():
    tr = subject_traits(2)
    a_star = np.sin(np.arange(800) * 0.05)
    runs = [_run(_teacher(tr, seed=7), a_star, np.zeros(800), 0.02) for _ in range(2)]
    assert runs[0] == runs[1]
    teacher = _teacher(tr, seed=7)
    _run(teacher, a_star, np.zeros(800), 0.02)
    teacher.reset(np.random.default_rng(7))
    assert _run(teacher, a_star, np.zeros(800), 0.02) == runs[0]


def test_subjects_are_deterministic_distinct_and_plausible():
    assert subject_traits(0) == subject_traits(0)
    assert subject_traits(0) != subject_traits(1)
    assert subject_traits(0, seed=1) != subject_traits(0)
    for n in range(20):
        tr = subject_traits(n)
        assert tr.reaction_mean >= 0.25 and tr.reaction_mean <= 0.4
        assert tr.max_press_rate <= 4.0
        assert tr.min_hold >= 0.12
        assert tr.mistake_rate > 0 and tr.lapse_start > 0
        assert tr.lapse_end > tr.lapse_start


def test_traits_refuse_superhuman_values_naming_the_field():
    with pytest.raises(ValueError, match="'reaction_mean' trait must be >= 0.2"):
        Traits(reaction_mean=0.05)
    with pytest.raises(ValueError, match="'max_press_rate'"):
        Traits(max_press_rate=50.0)
    with pytest.raises(ValueError, match="unknown teacher traits|Unknown teacher traits"):
        Traits.from_dict({"reaction": 0.3})
    assert Traits.from_dict(dataclasses.asdict(subject_traits(4))) == subject_traits(4)
    with pytest.raises(ValueError, match="subject number"):
        subject_traits(-1)
