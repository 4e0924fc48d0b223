"""Arrays in: float32 and float64, C- or F-ordered, integers and DataFrames
accepted; NaN, wrong shapes, wrong dtypes and bad parameters refused with a
ValueError (TypeError for what is not an array of numbers) that says what is
wrong, never a crash of the interpreter."""

import numpy as np
import pytest

import affcore
from conftest import data

X = data("gwr-blobs.csv")


@pytest.mark.parametrize("precision", ["f64", "f32"])
def test_orders_and_dtypes_give_the_same_network(precision):
    want = affcore.GWR(epochs=2, precision=precision).fit(X)
    variants = [
        np.asfortranarray(X),
        X.astype(np.float32) if precision == "f32" else X,
        X.tolist(),
        np.repeat(X, 2, axis=1)[:, ::2],  # strided
    ]
    for variant in variants:
        got = affcore.GWR(epochs=2, precision=precision).fit(variant)
        assert got.network_ == want.network_
    out = want.transform(X)
    assert out.dtype == (np.float32 if precision == "f32" else np.float64)
    assert out.shape == (len(X), 1)
    assert want.predict(X).dtype == np.int64


def test_integers_and_dataframes():
    pandas = pytest.importorskip("pandas")
    ints = (X * 100).astype(np.int64)
    model = affcore.GWR(epochs=1).fit(ints)
    assert model.network_ == affcore.GWR(epochs=1).fit(ints.astype(np.float64)).network_
    frame = pandas.DataFrame(X, columns=["arousal", "valence"])
    model = affcore.GWR(epochs=1).fit(frame)
    assert list(model.feature_names_in_) == ["arousal", "valence"]
    np.testing.assert_array_equal(model.predict(frame), affcore.GWR(epochs=1).fit(X).predict(X))
    with pytest.warns(UserWarning, match="X does not have valid feature names"):
        model.predict(X)
    with pytest.raises(ValueError, match="Feature names must be in the same order"):
        model.predict(frame[["valence", "arousal"]])


BAD_FIT = [
    (np.array([[0.0, np.nan], [1.0, 1.0]]), ValueError, r"contains NaN \(row 0, column 1\)"),
    (np.array([[0.0, 1.0], [np.inf, 1.0]]), ValueError, r"contains infinity.*row 1, column 0"),
    (np.array([[1e300, 1.0], [0.0, 1.0]]), ValueError, "too large for float32"),
    (np.zeros(5), ValueError, "Expected a 2D array"),
    (np.zeros((2, 2, 2)), ValueError, "got 3D array"),
    (np.zeros((1, 2)), ValueError, r"1 sample\(s\).*a map is seeded with 2 samples"),
    (np.zeros((0, 2)), ValueError, r"0 sample\(s\)"),
    (np.zeros((4, 0)), ValueError, r"0 feature\(s\)"),
    (np.array([["a", "b"], ["c", "d"]]), ValueError, "dtype <U1 is not numeric"),
    (np.zeros((3, 2), dtype=complex), ValueError, "Complex data not supported"),
    (np.array([[{}, 1], [2, 3]], dtype=object), TypeError, "dtype object is not numeric"),
]


@pytest.mark.parametrize("X_bad, error, message", BAD_FIT, ids=range(len(BAD_FIT)))
def test_bad_arrays_are_refused(X_bad, error, message):
    precision = "f32" if "float32" in message else "f64"
    with pytest.raises(error, match=message):
        affcore.GWR(precision=precision).fit(X_bad)


def test_bad_queries_are_refused():
    model = affcore.GammaGWR(contexts=2).fit(X)
    with pytest.raises(ValueError, match="X has 3 features, but GammaGWR is expecting 2"):
        model.predict(np.zeros((4, 3)))
    with pytest.raises(ValueError, match="contains NaN"):
        model.transform(np.array([[np.nan, 0.0]]))
    with pytest.raises(ValueError, match="Expected a 2D array"):
        model.kneighbors(np.zeros(2))
    with pytest.raises(
        ValueError, match=r"Expected n_neighbors <= n_neurons_, but n_neighbors = 100000, n_neurons_ = \d+"
    ):
        model.kneighbors(X, n_neighbors=100000)
    with pytest.raises(ValueError, match="n_neighbors: 0 is not an integer >= 1"):
        model.kneighbors(X, n_neighbors=0)
    with pytest.raises(ValueError, match="X has 3 features"):
        model.partial_fit(np.zeros((4, 3)))
    with pytest.raises(affcore.NotFittedError, match="not fitted yet"):
        affcore.GWR().predict(X)
    assert not hasattr(affcore.GWR(), "weights_")


BAD_PARAMS = [
    (dict(tau_b=2.0), r"parameter `tau_b` = 2: must lie in \[0, 1/kappa\]"),
    (dict(activation_threshold=1.5), "parameter `activation_threshold` = 1.5"),
    (dict(activation_threshold="high"), "activation_threshold: 'high' is not a number"),
    (dict(max_age=-1), "max_age: -1 is not an integer >= 0"),
    (dict(max_nodes=1), "max_nodes: 1 is not an integer >= 2"),
    (dict(distance="manhattan"), "distance: 'manhattan' is not one of weighted-sum-norm"),
    (dict(base="patient"), r"base: 'patient' is not one of reference, paper"),
    (dict(precision="f16"), "precision: 'f16' is not one of 'f64', 'f32'"),
    (dict(epochs=0), "epochs: 0 is not an integer >= 1"),
    (dict(n_jobs=0), "n_jobs: 0 is not a nonzero integer"),
    (dict(n_jobs=1.5), "n_jobs: 1.5 is not a nonzero integer"),
    # A pool this large could not start (the engine's spawn aborted).
    (dict(n_jobs=100000), "n_jobs: 100000 is past 1024"),
    (dict(random_state=-1), "random_state: -1 is not an integer from 0"),
    (dict(random_state="0"), "random_state: '0' is not an integer"),
    (dict(verbose=-1), "verbose: -1 is not an integer >= 0"),
]


@pytest.mark.parametrize("params, message", BAD_PARAMS, ids=range(len(BAD_PARAMS)))
def test_bad_parameters_name_the_parameter(params, message):
    model = affcore.GWR(**params)  # never refused before fit (scikit-learn's rule)
    with pytest.raises(ValueError, match=message):
        model.fit(X)


def test_gamma_gwr_needs_contexts():
    with pytest.raises(ValueError, match="contexts: 0 .* needs at least 1 context descriptor"):
        affcore.GammaGWR(contexts=None).fit(X)
    assert affcore.GammaGWR(base="mood", contexts=None).fit(X[:200]).params_["contexts"] == 10
    # Option values may use underscores.
    model = affcore.GammaGWR(distance="sum_of_norms").fit(X[:200])
    assert model.params_["distance"] == "sum-of-norms"


def test_the_native_layer_checks_on_its_own():
    params = affcore._native.resolve_params("reference", "{}")
    with pytest.raises(TypeError, match="expected a 2-D NumPy array of float32 or float64"):
        affcore._native.train(params, [[0.0, 1.0]], "f64", 1, False, 0, False)
    with pytest.raises(ValueError, match="row 1, column 0 is NaN"):
        affcore._native.train(params, np.array([[0.0, 1.0], [np.nan, 0.0]]), "f64", 1, False, 0, False)
    with pytest.raises(ValueError, match="at least 2 are needed"):
        affcore._native.online(params, np.zeros((1, 2)), "f64")
    with pytest.raises(ValueError, match="unknown field"):
        affcore._native.resolve_params("reference", '{"tau": 1}')
