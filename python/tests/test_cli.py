"""The same network from Python and from ``affcore gwr train``, bit for bit,
and networks passed between the two through files."""

import json

import numpy as np
import pytest

import affcore
from conftest import DATA, data

RUNS = [
    # (CLI flags, the estimator with the same settings)
    (
        ["--epochs", "3", "--activation-threshold", "0.95"],
        lambda: affcore.GWR(activation_threshold=0.95, epochs=3),
    ),
    (
        ["--epochs", "2", "--contexts", "2", "--shuffle", "--seed", "11"],
        lambda: affcore.GammaGWR(contexts=2, epochs=2, shuffle=True, random_state=11),
    ),
    (
        ["--preset", "paper", "--epochs", "2", "--random-seeding", "--seed", "5",
         "--precision", "f32", "--max-nodes", "40"],
        lambda: affcore.GWR(
            base="paper", epochs=2, random_seeding=True, random_state=5, precision="f32", max_nodes=40
        ),
    ),
    (
        ["--epochs", "2", "--contexts", "3", "--distance", "squared-rows", "--context-rule",
         "paper-eq3", "--aging", "marsland", "--pruning", "every-step", "--isolated", "never",
         "--bmu-order", "adapt-then-habituate", "--beta", "0.6", "--eps-b", "0.1",
         "--eps-n", "0.01", "--tau-b", "0.5", "--tau-n", "0.2", "--kappa", "1.5",
         "--habituation-threshold", "0.3", "--max-age", "40", "--precision", "f32"],
        lambda: affcore.GammaGWR(
            contexts=3, epochs=2, distance="squared-rows", context_rule="paper-eq3",
            aging="marsland", pruning="every-step", isolated="never",
            bmu_order="adapt-then-habituate", beta=0.6, eps_b=0.1, eps_n=0.01, tau_b=0.5,
            tau_n=0.2, kappa=1.5, habituation_threshold=0.3, max_age=40, precision="f32",
        ),
    ),
]


@pytest.mark.parametrize("flags, make", RUNS, ids=range(len(RUNS)))
def test_python_trains_the_cli_network_bit_for_bit(cli, tmp_path, flags, make):
    saved = tmp_path / "cli.gwr.json"
    figures = json.loads(
        cli("gwr", "train", "--data", DATA / "gwr-blobs.csv", *flags, "--save", saved, "--json")
    )
    model = make().fit(data("gwr-blobs.csv"))
    from_cli = affcore.load(saved)
    assert type(from_cli) is type(model)
    assert from_cli.network_ == model.network_
    mine = tmp_path / "python.gwr.json"
    model.save(mine)
    assert mine.read_bytes() == saved.read_bytes()
    assert figures == {
        "neurons": model.n_neurons_,
        "edges": len(model.edges_),
        "qe_train": model.qe_train_,
        "qe": model.qe_,
    }


def test_the_cli_queries_a_network_trained_in_python(cli, tmp_path):
    X = data("gwr-blobs.csv")
    model = affcore.GWR(activation_threshold=0.95, epochs=3).fit(X)
    model.label(X, X[:, 0] + X[:, 1])
    path = tmp_path / "python.gwr.json"
    model.save(path)
    info = json.loads(cli("gwr", "info", "--model", path))
    assert (info["neurons"], info["edges"], info["dim"], info["label_dim"]) == (
        model.n_neurons_, len(model.edges_), 2, 1
    )
    assert info["params"]["activation-threshold"] == 0.95
    queries = tmp_path / "queries.csv"
    np.savetxt(queries, X[:50], delimiter=",", fmt="%.10f")
    lines = cli("gwr", "nearest", "--model", path, "--data", queries, "--k", "3", "--json")
    rows = [json.loads(line) for line in lines.splitlines()]
    distances, indices = model.kneighbors(np.loadtxt(queries, delimiter=","), n_neighbors=3)
    assert [[n["neuron"] for n in r["nearest"]] for r in rows] == indices.tolist()
    assert np.allclose([[n["distance"] for n in r["nearest"]] for r in rows], distances)
    assert [r["nearest"][0]["label"] for r in rows] == model.labels_[indices[:, 0]].tolist()
