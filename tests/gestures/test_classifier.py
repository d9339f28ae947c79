import numpy as np
import pytest

from handcoach.gestures import GestureSVMs


def _blobs(seed=0):
    rng = np.random.default_rng(seed)
    centres = {"positive": (3, 0, 0), "negative": (0, 3, 0), "reward": (0, 0, 3), "none": (0, 0, 0)}
    X, y = [], []
    for label, c in centres.items():
        X.append(rng.normal(c, 0.3, (30, 3)))
        y += [label] * 30
    return np.vstack(X), np.array(y)


def test_one_svm_per_gesture_and_none_has_no_svm():
    clf = GestureSVMs().fit(*_blobs())
    assert clf.gestures_.tolist() == ["negative", "positive", "reward"]
    assert clf.coef_.shape == (3, 3) and clf.intercept_.shape == (3,)


def test_windows_far_from_every_gesture_are_none():
    clf = GestureSVMs().fit(*_blobs())
    assert clf.predict([[3, 0, 0], [0, 3, 0], [0, 0, 3], [0, 0, 0]]).tolist() == [
        "positive", "negative", "reward", "none"]


def test_the_none_column_of_the_decision_is_the_threshold():
    clf = GestureSVMs(threshold=0.7).fit(*_blobs())
    d = clf.decision_function([[1, 1, 1]])
    assert d[0, list(clf.classes_).index("none")] == 0.7


def test_raising_the_threshold_turns_weak_gestures_into_none():
    X, y = _blobs()
    weak = [[1.2, 0, 0]]
    assert GestureSVMs(threshold=-1.0).fit(X, y).predict(weak)[0] == "positive"
    assert GestureSVMs(threshold=2.0).fit(X, y).predict(weak)[0] == "none"


def test_scores_are_one_matrix_product():
    X, y = _blobs()
    clf = GestureSVMs().fit(X, y)
    np.testing.assert_allclose(clf.scores(X[:5]), X[:5] @ clf.coef_.T + clf.intercept_)


def test_same_seed_same_weights():
    X, y = _blobs()
    a, b = GestureSVMs(random_state=3).fit(X, y), GestureSVMs(random_state=3).fit(X, y)
    np.testing.assert_array_equal(a.coef_, b.coef_)


def test_bad_C_is_named():
    with pytest.raises(ValueError, match="'C' parameter of GestureSVMs"):
        GestureSVMs(C=0).fit(*_blobs())
