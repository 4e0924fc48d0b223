"""scikit-learn's estimator checks on both estimators, and the estimators
in scikit-learn's machinery (clone, pipelines, grid search)."""

import numpy as np
import pytest

sklearn = pytest.importorskip("sklearn")
from sklearn.base import clone  # noqa: E402
from sklearn.model_selection import GridSearchCV  # noqa: E402
from sklearn.pipeline import make_pipeline  # noqa: E402
from sklearn.preprocessing import StandardScaler  # noqa: E402
from sklearn.utils.estimator_checks import check_estimator  # noqa: E402

import affcore  # noqa: E402
from conftest import data  # noqa: E402

#: The checks that cannot apply to a network that reads its rows as a
#: sequence: a Gamma-GWR's best-matching neuron for a row depends on the
#: rows before it (the global context from the previous row's neuron), so
#: its answers for a subset or a reordering of the rows differ by design.
SEQUENCE = "a Gamma-GWR reads the rows as a sequence: each row's context is the previous row's"
GAMMA_NOT_APPLICABLE = {
    "check_methods_subset_invariance": SEQUENCE,
    "check_methods_sample_order_invariance": SEQUENCE,
}


@pytest.mark.parametrize(
    "estimator, expected_failures",
    [(affcore.GWR(), {}), (affcore.GammaGWR(), GAMMA_NOT_APPLICABLE)],
    ids=["GWR", "GammaGWR"],
)
def test_check_estimator(estimator, expected_failures):
    results = check_estimator(estimator, on_fail=None, expected_failed_checks=expected_failures)
    failed = [r for r in results if r["status"] == "failed"]
    assert not failed, "\n".join(f"{r['check_name']}: {r['exception']!r}" for r in failed)
    xfailed = {r["check_name"] for r in results if r["status"] == "xfail"}
    # An expected failure that starts passing must leave the list.
    assert xfailed == set(expected_failures)
    assert sum(r["status"] == "passed" for r in results) > 40


def test_gamma_gwr_answers_depend_on_the_sequence():
    X = data("gwr-blobs.csv")
    model = affcore.GammaGWR(contexts=3, epochs=2).fit(X)
    whole = model.predict(X[:100])
    assert not np.array_equal(whole[50:], model.predict(X[50:100]))
    # A plain GWR has no context: any subset gives the same answers.
    gwr = affcore.GWR(epochs=2).fit(X)
    np.testing.assert_array_equal(gwr.predict(X[:100])[50:], gwr.predict(X[50:100]))


def test_clone_pipeline_and_grid_search():
    X = data("gwr-blobs.csv")
    model = affcore.GWR(activation_threshold=0.9, epochs=2)
    twin = clone(model)
    assert twin.get_params() == model.get_params() and not hasattr(twin, "network_")
    pipe = make_pipeline(StandardScaler(), affcore.GWR(epochs=2)).fit(X)
    assert pipe.predict(X).shape == (len(X),)
    assert pipe.transform(X).shape == (len(X), 1)
    search = GridSearchCV(
        affcore.GWR(epochs=2), {"activation_threshold": [0.5, 0.95]}, cv=2
    ).fit(X)
    # More neurons sit closer to the rows: the higher threshold wins.
    assert search.best_params_ == {"activation_threshold": 0.95}
    assert model.set_params(max_age=10) is model and model.max_age == 10
    with pytest.raises(ValueError, match="Invalid parameter 'contexts' for estimator"):
        affcore.GWR().set_params(contexts=2)
