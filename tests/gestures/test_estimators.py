"""scikit-learn's contract for the two estimators of the pipeline."""
from sklearn.utils.estimator_checks import parametrize_with_checks

from handcoach.gestures import GestureSVMs, LBPTransformer


@parametrize_with_checks([LBPTransformer(grid=(2, 2)), LBPTransformer(grid=(2, 2), ternary=3), GestureSVMs()])
def test_estimators_follow_the_scikit_learn_contract(estimator, check):
    check(estimator)
