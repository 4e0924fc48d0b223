"""partial_fit: online learning, sample by sample, the context carried from
row to row and from call to call."""

import numpy as np

import affcore
from conftest import data

X = data("gwr-blobs.csv")[:400]


def test_one_row_at_a_time_equals_one_block():
    block = affcore.GammaGWR(contexts=3).partial_fit(X)
    rows = affcore.GammaGWR(contexts=3)
    for row in X:
        rows.partial_fit(row[None, :])
    assert rows.network_ == block.network_
    halves = affcore.GammaGWR(contexts=3).partial_fit(X[:123]).partial_fit(X[123:])
    assert halves.network_ == block.network_


def test_a_single_first_row_waits_for_the_second():
    model = affcore.GWR().partial_fit(X[:1])
    assert not hasattr(model, "network_")
    model.partial_fit(X[1:3])
    assert model.network_ == affcore.GWR().partial_fit(X[:3]).network_


def test_online_learning_is_the_steps_of_one_epoch_without_its_passes():
    # Seeded with rows 0 and 1, then one step on every row (the seeds
    # included): one epoch of fit, less the end-of-epoch pruning and the
    # end-of-training removal. With no edge older than max_age (600) after
    # 400 rows the two agree exactly; with max_age 20 only fit prunes.
    online = affcore.GWR(activation_threshold=0.95).partial_fit(X)
    batch = affcore.GWR(activation_threshold=0.95, epochs=1).fit(X)
    assert online.network_ == batch.network_
    assert online.history_ == []
    online = affcore.GWR(activation_threshold=0.95, max_age=20).partial_fit(X)
    batch = affcore.GWR(activation_threshold=0.95, max_age=20, epochs=1).fit(X)
    assert online.network_ != batch.network_
    assert online.edges_[:, 2].max() > 20 >= batch.edges_[:, 2].max()


def test_partial_fit_continues_a_fitted_network():
    model = affcore.GammaGWR(contexts=2, epochs=2).fit(X)
    before = model.network_.copy()
    context = model.network_.previous_bmu()
    model.partial_fit(X[:10])
    assert model.network_ != before
    assert not np.array_equal(model.network_.previous_bmu(), context)
    # Queries do not move the context: predict twice, same answer.
    np.testing.assert_array_equal(model.predict(X[:50]), model.predict(X[:50]))
