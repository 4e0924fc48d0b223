"""Networks through files and pickles: save / load round trips, the right
class back, and clear errors for files that are not networks."""

import copy
import json
import pickle

import numpy as np
import pytest

import affcore
from conftest import data

X = data("gwr-blobs.csv")


def fitted():
    return [
        affcore.GWR(activation_threshold=0.95, epochs=2).fit(X),
        affcore.GammaGWR(contexts=3, epochs=2, precision="f32").fit(X),
    ]


@pytest.mark.parametrize("model", fitted(), ids=["GWR", "GammaGWR f32"])
def test_save_load_round_trip(tmp_path, model):
    path = tmp_path / "net.gwr.json"
    model.save(path)
    back = type(model).load(path)
    assert back.network_ == model.network_
    assert affcore.load(path).network_ == model.network_
    assert back.get_params() == {**model.get_params(), **back.get_params()}
    assert back.precision == model.precision
    assert back.n_features_in_ == 2
    np.testing.assert_array_equal(back.predict(X), model.predict(X))
    np.testing.assert_array_equal(back.weights_, model.weights_)
    np.testing.assert_array_equal(back.contexts_, model.contexts_)
    np.testing.assert_array_equal(back.edges_, model.edges_)
    # A loaded network's parameters refit the same network.
    refit = back.fit(X, epochs=2)
    assert refit.network_ == model.network_


@pytest.mark.parametrize("model", fitted(), ids=["GWR", "GammaGWR f32"])
def test_pickle_and_copies(model):
    for back in (pickle.loads(pickle.dumps(model)), copy.deepcopy(model)):
        assert back.network_ == model.network_
        np.testing.assert_array_equal(back.transform(X), model.transform(X))
    network = pickle.loads(pickle.dumps(model.network_))
    assert network == model.network_
    assert network.copy() == network
    assert repr(network) == (
        f"Network(neurons={model.n_neurons_}, dim=2, contexts={model.network_.contexts}, "
        f"label_dim=0, precision={model.precision!r})"
    )


def test_loading_picks_the_class(tmp_path):
    gwr, gamma = fitted()
    gamma.save(tmp_path / "gamma.gwr.json")
    with pytest.raises(ValueError, match="3 context descriptors: load it with affcore.GammaGWR"):
        affcore.GWR.load(tmp_path / "gamma.gwr.json")
    gwr.save(tmp_path / "gwr.gwr.json")
    with pytest.raises(ValueError, match="load it with affcore.GWR"):
        affcore.GammaGWR.load(tmp_path / "gwr.gwr.json")
    assert isinstance(affcore.load(tmp_path / "gamma.gwr.json"), affcore.GammaGWR)


def test_bad_files_name_the_file_and_field(tmp_path):
    with pytest.raises(FileNotFoundError, match="missing.gwr.json"):
        affcore.load(tmp_path / "missing.gwr.json")
    path = tmp_path / "net.gwr.json"
    fitted()[0].save(path)
    record = json.loads(path.read_text())
    record["version"] = 99
    path.write_text(json.dumps(record))
    with pytest.raises(ValueError, match=r"net.gwr.json: field `version` is 99"):
        affcore.load(path)
    path.write_text("{ not json")
    with pytest.raises(ValueError, match="not an affcore network file"):
        affcore.load(path)
    with pytest.raises(ValueError, match="not an affcore network file"):
        affcore.Network.from_json("[]", "pickled")


def test_save_is_complete_or_absent(tmp_path):
    model = fitted()[0]
    taken = tmp_path / "taken.gwr.json"
    taken.mkdir()
    with pytest.raises(OSError, match="taken.gwr.json"):
        model.save(taken)
    # Nothing half-written is left beside it.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["taken.gwr.json"]
    model.save(tmp_path / "new" / "net.gwr.json")
    assert affcore.load(tmp_path / "new" / "net.gwr.json").network_ == model.network_


def test_labels_round_trip(tmp_path):
    model = fitted()[0]
    y = np.column_stack([X[:, 0], X[:, 1] * 2])
    model.label(X, y)
    assert model.labels_.shape == (model.n_neurons_, 2)
    # Every reached neuron carries the mean label of its rows.
    bmu = model.predict(X)
    for neuron in np.unique(bmu)[:10]:
        np.testing.assert_allclose(model.labels_[neuron], y[bmu == neuron].mean(0))
    model.save(tmp_path / "labelled.gwr.json")
    np.testing.assert_array_equal(affcore.load(tmp_path / "labelled.gwr.json").labels_, model.labels_)
    with pytest.raises(ValueError, match="labels: has 3 rows, the network has"):
        model.set_labels(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="labels contains NaN"):
        model.set_labels(np.full((model.n_neurons_, 1), np.nan))
