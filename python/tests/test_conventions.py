"""scikit-learn's names and habits (random_state, n_jobs, verbose,
n_neighbors, feature names and set_output) and what SOM and GNG users reach
for (topographic and quantization errors, the win map, the U-matrix, a
networkx graph, a plot of the map)."""

import numpy as np
import pytest

import affcore
from conftest import data

X = data("gwr-blobs.csv")


@pytest.fixture(scope="module")
def fitted():
    return affcore.GWR(epochs=2).fit(X)


@pytest.mark.parametrize("cls", [affcore.GWR, affcore.GammaGWR])
@pytest.mark.parametrize("old, new", [("seed", "random_state"), ("threads", "n_jobs")])
def test_the_old_names_are_refused_naming_scikit_learns(cls, old, new):
    with pytest.raises(TypeError, match=f"`{old}` is now `{new}`.*pass {new}=3"):
        cls(**{old: 3})
    with pytest.raises(TypeError, match=f"set_params: `{old}` is now `{new}`"):
        cls().set_params(**{old: 3})
    with pytest.raises(TypeError, match="unexpected keyword argument 'colour'"):
        cls(colour=3)
    assert {"random_state", "n_jobs", "verbose"} <= set(cls().get_params())
    assert not {"seed", "threads"} & set(cls().get_params())


def test_fit_and_kneighbors_refuse_the_old_keywords(fitted):
    with pytest.raises(TypeError, match="fit: `seed` is now `random_state`"):
        affcore.GWR().fit(X, seed=1)
    with pytest.raises(TypeError, match="kneighbors: `k` is now `n_neighbors`"):
        fitted.kneighbors(X, k=2)
    distances, indices = fitted.kneighbors(X[:5], n_neighbors=3)
    assert distances.shape == indices.shape == (5, 3)
    assert (np.diff(distances, axis=1) >= 0).all()
    np.testing.assert_array_equal(fitted.kneighbors(X[:5], 3, return_distance=False), indices)


def test_random_state_takes_ints_generators_and_none():
    def weights(random_state):
        model = affcore.GWR(epochs=2, shuffle=True, random_state=random_state).fit(X)
        return model.weights_

    np.testing.assert_array_equal(weights(4), weights(4))
    assert not np.array_equal(weights(4), weights(5))
    # A RandomState or a Generator draws the engine's seed: the same
    # generator state gives the same network.
    np.testing.assert_array_equal(
        weights(np.random.RandomState(9)), weights(np.random.RandomState(9))
    )
    np.testing.assert_array_equal(
        weights(np.random.default_rng(9)), weights(np.random.default_rng(9))
    )
    np.random.seed(3)
    first = weights(None)
    np.random.seed(3)
    np.testing.assert_array_equal(first, weights(None))
    # fit's keyword replaces the parameter for one call.
    model = affcore.GWR(epochs=2, shuffle=True, random_state=5)
    np.testing.assert_array_equal(model.fit(X, random_state=4).weights_, weights(4))


def test_n_jobs_follows_joblibs_rule_and_does_not_change_results():
    one = affcore.GWR(epochs=2, n_jobs=1).fit(X)
    every = affcore.GWR(epochs=2, n_jobs=-1).fit(X)
    all_but_one = affcore.GWR(epochs=2, n_jobs=-2).fit(X)
    assert one.network_ == every.network_ == all_but_one.network_
    # Far below -cores still leaves one thread.
    assert affcore.GWR(epochs=1, n_jobs=-100000).fit(X).network_ is not None


def test_verbose_prints_progress_and_each_epoch(capsys):
    affcore.GWR(epochs=3, verbose=2).fit(X)
    out = capsys.readouterr().out.splitlines()
    progress = [line for line in out if "samples/s" in line]
    assert progress and progress[-1].startswith(f"[GWR] {3 * len(X):,}/{3 * len(X):,} samples (100%)")
    epochs = [line for line in out if " epoch " in line]
    assert [line.split(":")[0] for line in epochs] == [f"[GWR] epoch {i}/3" for i in (1, 2, 3)]
    assert out[-1].startswith("[GWR] qe ")
    affcore.GWR(epochs=1).fit(X)
    assert capsys.readouterr().out == ""


def test_an_exception_from_the_progress_stops_the_fit(monkeypatch):
    from affcore import _progress

    def stop(self, done, total):
        raise RuntimeError(f"stopped at {done}")

    monkeypatch.setattr(_progress.Lines, "__call__", stop)
    model = affcore.GWR(epochs=2, verbose=1)
    with pytest.raises(RuntimeError, match="stopped at"):
        model.fit(X)
    assert not hasattr(model, "network_")


def test_feature_names_out_and_set_output_pandas(fitted):
    pd = pytest.importorskip("pandas")
    assert list(fitted.get_feature_names_out()) == ["gwr0"]
    assert list(affcore.GammaGWR().fit(X).get_feature_names_out()) == ["gammagwr0"]
    with pytest.raises(affcore.NotFittedError):
        affcore.GWR().get_feature_names_out()
    frame = pd.DataFrame(X, columns=["a", "b"], index=np.arange(len(X)) + 100)
    model = affcore.GWR(epochs=2).set_output(transform="pandas").fit(frame)
    out = model.transform(frame)
    assert isinstance(out, pd.DataFrame)
    assert list(out.columns) == ["gwr0"]
    assert (out.index == frame.index).all()
    np.testing.assert_array_equal(out.to_numpy(), fitted.transform(X))
    with pytest.raises(ValueError, match="input_features"):
        model.get_feature_names_out(["x", "y"])
    assert list(model.get_feature_names_out(["a", "b"])) == ["gwr0"]


def test_set_output_in_a_pipeline():
    pd = pytest.importorskip("pandas")
    pytest.importorskip("sklearn")
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    frame = pd.DataFrame(X, columns=["arousal", "valence"])
    pipe = make_pipeline(StandardScaler(), affcore.GWR(epochs=2)).set_output(transform="pandas")
    out = pipe.fit_transform(frame)
    assert isinstance(out, pd.DataFrame) and list(out.columns) == ["gwr0"]
    assert list(pipe.get_feature_names_out()) == ["gwr0"]


def brute_nearest_two(model, rows):
    d = ((rows[:, None, :] - model.weights_[None, :, :]) ** 2).sum(axis=2)
    return np.argsort(d, axis=1, kind="stable")[:, :2]


def test_topographic_error_counts_rows_whose_two_nearest_are_not_joined(fitted):
    two = brute_nearest_two(fitted, X)
    edges = {(a, b) for a, b, _ in fitted.edges_.tolist()}
    joined = [(min(a, b), max(a, b)) in edges for a, b in two.tolist()]
    expected = 1.0 - np.mean(joined)
    assert fitted.topographic_error(X) == pytest.approx(expected)
    assert 0.0 <= expected < 1.0
    assert fitted.quantization_error(X) == pytest.approx(-fitted.score(X))


def test_win_map_and_activation_response_partition_the_rows(fitted):
    won = fitted.win_map(X)
    indices = fitted.win_map(X, return_indices=True)
    bmu = fitted.predict(X)
    assert sorted(i for rows in indices.values() for i in rows) == list(range(len(X)))
    for neuron, rows in indices.items():
        assert (bmu[rows] == neuron).all()
        np.testing.assert_array_equal(np.vstack(won[neuron]), X[rows])
    counts = fitted.activation_response(X)
    assert counts.sum() == len(X) and counts.shape == (fitted.n_neurons_,)
    assert {n: len(r) for n, r in indices.items()} == {
        n: c for n, c in enumerate(counts.tolist()) if c
    }


def test_distance_map_is_the_graphs_u_matrix(fitted):
    u = fitted.distance_map()
    w = fitted.weights_
    total = np.zeros(fitted.n_neurons_)
    degree = np.zeros(fitted.n_neurons_)
    for a, b, _ in fitted.edges_.tolist():
        length = np.linalg.norm(w[a] - w[b])
        total[[a, b]] += length
        degree[[a, b]] += 1
    np.testing.assert_allclose(u, total / total.max())
    mean = np.divide(total, degree, out=np.zeros_like(total), where=degree > 0)
    np.testing.assert_allclose(fitted.distance_map("mean"), mean / mean.max())
    assert u.max() == 1.0
    with pytest.raises(ValueError, match="scaling: 'max'"):
        fitted.distance_map("max")


def test_to_networkx_holds_every_neuron_and_edge(fitted):
    nx = pytest.importorskip("networkx")
    graph = fitted.to_networkx()
    assert isinstance(graph, nx.Graph)
    assert graph.number_of_nodes() == fitted.n_neurons_
    assert graph.number_of_edges() == len(fitted.edges_)
    for a, b, age in fitted.edges_.tolist():
        assert graph.edges[a, b]["age"] == age
        assert graph.edges[a, b]["length"] == pytest.approx(
            np.linalg.norm(fitted.weights_[a] - fitted.weights_[b])
        )
    np.testing.assert_array_equal(graph.nodes[0]["weight"], fitted.weights_[0])
    assert graph.graph == {"estimator": "GWR", "contexts": 0}
    labelled = affcore.GWR(epochs=2).fit(X).label(X, X[:, 0])
    assert labelled.to_networkx().nodes[1]["label"].shape == (1,)


def test_to_networkx_without_networkx_says_how_to_get_it(fitted, monkeypatch):
    import builtins

    real = builtins.__import__

    def without(name, *args, **kwargs):
        if name.startswith("networkx") or name.startswith("matplotlib"):
            raise ImportError(name)
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", without)
    with pytest.raises(ImportError, match="pip install networkx"):
        fitted.to_networkx()
    with pytest.raises(ImportError, match="pip install matplotlib"):
        fitted.plot()


def test_plot_draws_the_neurons_edges_and_rows(fitted):
    matplotlib = pytest.importorskip("matplotlib")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ax = fitted.plot(X)
    rows, neurons = ax.collections[0], ax.collections[-1]
    assert rows.get_offsets().shape == (len(X), 2)
    np.testing.assert_allclose(neurons.get_offsets(), fitted.weights_[:, :2])
    lines = [c for c in ax.collections if isinstance(c, matplotlib.collections.LineCollection)]
    assert len(lines) == 1 and len(lines[0].get_segments()) == len(fitted.edges_)
    assert ax.get_xlabel() == "feature 0"
    assert f"{fitted.n_neurons_} neurons" in ax.get_title()
    plt.close(ax.figure)
    with pytest.raises(ValueError, match=r"dims: \(0, 5\) is not two feature indices from 0 to 1"):
        fitted.plot(dims=(0, 5))


WITHOUT_SKLEARN = """
import sys
sys.modules["sklearn"] = None  # as if it were not installed
import numpy as np, pandas as pd, affcore
from affcore import _base
assert issubclass(affcore.GWR, _base.ClassNamePrefixFeaturesOutMixin)
assert issubclass(affcore.GWR, _base.BaseEstimator)
X = np.loadtxt(sys.argv[1], delimiter=",")
frame = pd.DataFrame(X, columns=["a", "b"])
model = affcore.GWR(epochs=2).set_output(transform="pandas")
out = model.fit_transform(frame)
assert list(out.columns) == ["gwr0"] and isinstance(out, pd.DataFrame), out
assert list(model.get_feature_names_out()) == ["gwr0"]
assert isinstance(model.set_output(transform="default").transform(frame), np.ndarray)
try:
    affcore.GWR(seed=1)
except TypeError as e:
    assert "random_state" in str(e), e
print("ok")
"""


def test_without_scikit_learn_the_same_conventions_hold():
    import subprocess
    import sys

    from conftest import DATA

    pytest.importorskip("pandas")
    done = subprocess.run(
        [sys.executable, "-c", WITHOUT_SKLEARN, str(DATA / "gwr-blobs.csv")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.stdout.strip() == "ok", done.stderr
