"""scikit-learn's own estimator checks on dexmanip.forest.RandomForestRegressor.

Every check runs; the ones listed in EXPECTED_FAILED are known departures, each with its reason
(also in docs/python.md). A check listed there that starts to pass fails this suite, so the list
stays true."""

from sklearn.utils.estimator_checks import parametrize_with_checks

from dexmanip.forest import RandomForestRegressor

EXPECTED_FAILED = {}


@parametrize_with_checks(
    [RandomForestRegressor(n_estimators=10, random_state=0)],
    expected_failed_checks=lambda est: EXPECTED_FAILED,
)
def test_sklearn_compatible_estimator(estimator, check):
    check(estimator)
