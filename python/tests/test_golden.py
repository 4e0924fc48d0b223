"""The golden cases of the GWR specification (spec/gwr.md, from an
independent float64 implementation), from Python: neuron and edge counts
exactly, errors to 1e-6."""

import numpy as np
import pytest

import affcore
from conftest import data

CASES = [
    (
        "reference GWR",
        lambda: affcore.GWR(activation_threshold=0.95, epochs=10),
        "gwr-blobs.csv",
        (95, 165, 0.017139, 0.017057),
    ),
    (
        "reference Gamma-GWR, K 5",
        lambda: affcore.GammaGWR(contexts=5, activation_threshold=0.95, epochs=10),
        "gwr-blobs.csv",
        (66, 114, 0.016689, 0.021999),
    ),
    (
        "paper preset",
        lambda: affcore.GWR(
            base="paper",
            activation_threshold=0.95,
            habituation_threshold=0.2,
            max_age=50,
            epochs=10,
        ),
        "gwr-blobs.csv",
        (91, 178, 0.017850, 0.017712),
    ),
    (
        "paper time-perception core",
        lambda: affcore.GammaGWR(base="time-perception", contexts=None, epochs=10),
        "decay-patient.csv",
        (2, 1, 0.039279, 0.060027),
    ),
]


@pytest.mark.parametrize("what, make, file, want", CASES, ids=[c[0] for c in CASES])
def test_golden_case(what, make, file, want):
    model = make().fit(data(file))
    neurons, edges, qe_train, qe = want
    assert (model.n_neurons_, len(model.edges_)) == (neurons, edges), what
    assert model.qe_train_ == pytest.approx(qe_train, abs=1e-6)
    assert model.qe_ == pytest.approx(qe, abs=1e-6)
    assert len(model.history_) == 10
    assert model.history_[-1]["neurons"] == neurons


def test_qe_is_the_mean_distance_to_the_nearest_weight():
    X = data("gwr-blobs.csv")
    model = affcore.GWR(activation_threshold=0.95, epochs=10).fit(X)
    nearest = np.sqrt(((X[:, None, :] - model.weights_[None]) ** 2).sum(-1)).min(1)
    assert nearest.mean() == pytest.approx(model.qe_, abs=1e-12)
    # Under the reference distance a GWR's BMU distance is the Euclidean one.
    assert np.allclose(model.transform(X)[:, 0], nearest, atol=1e-12)
    assert model.score(X) == pytest.approx(-model.qe_, abs=1e-12)
