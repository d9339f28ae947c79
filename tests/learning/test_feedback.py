import math
import threading

import numpy as np
import pytest

from handcoach.learning.feedback import (
    Feedback,
    FeedbackBus,
    FeedbackChannel,
    KeyboardChannel,
    Signal,
)


def test_bus_survives_many_publisher_threads_without_loss_duplication_or_disorder():
    bus = FeedbackBus()
    n_threads, per_thread = 8, 1500
    rng = np.random.default_rng(0)
    times = rng.uniform(0.0, 100.0, size=(n_threads, per_thread))
    taken: list[Feedback] = []
    start = threading.Barrier(n_threads + 1)

    def publisher(i):
        start.wait()
        for j, t in enumerate(times[i]):
            bus.publish(Feedback(float(t), "correction", 1 if j % 2 else -1, f"p{i}:{j}"))

    threads = [threading.Thread(target=publisher, args=(i,)) for i in range(n_threads)]
    for th in threads:
        th.start()
    start.wait()
    # The consumer takes concurrently with the publishers, in growing windows.
    for until in np.linspace(0.0, 100.0, 50):
        batch = bus.take(until)
        assert all(fb.t <= until for fb in batch)
        assert [fb.t for fb in batch] == sorted(fb.t for fb in batch)
        taken.extend(batch)
    for th in threads:
        th.join()
    taken.extend(bus.take(math.inf))

    sources = [fb.source for fb in taken]
    assert len(sources) == n_threads * per_thread
    assert len(set(sources)) == n_threads * per_thread
    assert bus.pending() == 0


def test_take_returns_time_sorted_and_leaves_later_events():
    bus = FeedbackBus()
    for t in (0.5, 0.1, 0.3, 0.9):
        bus.publish(Feedback(t, "evaluation", 1, "teacher"))
    assert [fb.t for fb in bus.take(0.5)] == [0.1, 0.3, 0.5]
    assert bus.pending() == 1
    assert bus.take(0.5) == []
    assert [fb.t for fb in bus.take(1.0)] == [0.9]


def test_late_event_is_delivered_by_the_next_take():
    bus = FeedbackBus()
    bus.take(1.0)
    bus.publish(Feedback(0.4, "correction", -1, "gestures"))
    assert [fb.t for fb in bus.take(1.2)] == [0.4]


def test_equal_times_keep_publication_order():
    bus = FeedbackBus()
    bus.publish(Feedback(1.0, "correction", 1, "a"))
    bus.publish(Feedback(1.0, "correction", -1, "b"))
    assert [fb.source for fb in bus.take(1.0)] == ["a", "b"]


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(t=0.0, kind="advice", value=1), "kind"),
        (dict(t=0.0, kind="correction", value=0), "value"),
        (dict(t=0.0, kind="correction", value=2), "value"),
        (dict(t=0.0, kind="correction", value=True), "value"),
        (dict(t=float("nan"), kind="correction", value=1), "'t'"),
        (dict(t=float("inf"), kind="correction", value=1), "'t'"),
        (dict(t="soon", kind="correction", value=1), "'t'"),
        (dict(t=0.0, kind="correction", value=1, dim=-1), "'dim'"),
    ],
)
def test_feedback_rejects_bad_fields_naming_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        Feedback(**kwargs)


def test_feedback_round_trips_through_dict_and_accepts_numpy_ints():
    fb = Feedback(np.float64(1.5), "evaluation", np.int64(-1), "replay")
    assert type(fb.value) is int and type(fb.t) is float
    assert Feedback.from_dict(fb.to_dict()) == fb
    fb2 = Feedback(2.0, "correction", 1, "teacher", dim=np.int64(1))
    assert fb2.to_dict()["dim"] == 1 and Feedback.from_dict(fb2.to_dict()) == fb2


def test_signal_requires_zero_value_exactly_when_no_kind():
    assert not Signal().active
    assert Signal("correction", -1).active
    with pytest.raises(ValueError):
        Signal(None, 1)
    with pytest.raises(ValueError):
        Signal("evaluation", 0)


def test_keyboard_channel_publishes_held_corrections_every_step_and_evaluations_once():
    bus = FeedbackBus()
    ch = KeyboardChannel(bus)
    assert isinstance(ch, FeedbackChannel)
    sequence = [
        Signal("correction", 1), Signal("correction", 1), Signal("correction", -1), Signal(),
        Signal("evaluation", 1), Signal("evaluation", 1), Signal("evaluation", -1),
        Signal(), Signal("evaluation", -1),
    ]
    for k, s in enumerate(sequence):
        ch.send(0.02 * k, s)
    ch.close()
    got = [(round(fb.t, 2), fb.kind, fb.value, fb.source) for fb in bus.take(10.0)]
    assert got == [
        (0.0, "correction", 1, "keyboard"),
        (0.02, "correction", 1, "keyboard"),
        (0.04, "correction", -1, "keyboard"),
        (0.08, "evaluation", 1, "keyboard"),
        (0.12, "evaluation", -1, "keyboard"),
        (0.16, "evaluation", -1, "keyboard"),
    ]
    with pytest.raises(RuntimeError):
        ch.send(1.0, Signal())
