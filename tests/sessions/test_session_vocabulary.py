import pytest

from handcoach.commands._camera import learner_vocabulary


def test_a_session_reads_the_gestures_of_its_learners_feedback():
    assert learner_vocabulary("coach") == ("positive", "negative", "neutral")
    assert learner_vocabulary("tamer") == ("reward", "punishment", "neutral")
    assert learner_vocabulary("actamer") == ("reward", "punishment", "neutral")
    assert learner_vocabulary("sarsa") is None  # takes no feedback: nothing is restricted


def test_an_unknown_learner_is_named_in_the_error():
    with pytest.raises(ValueError, match="'qlearning'"):
        learner_vocabulary("qlearning")
