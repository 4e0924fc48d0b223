"""affcore.synthetic_features: the engine's stand-in for the MCCNN's fused
features."""

import numpy as np
import pytest

import affcore


def test_features_are_seeded_and_labelled():
    X, y = affcore.synthetic_features(500, persons=4, seed=1)
    assert X.shape == (500, 200) and y.shape == (500, 2)
    assert X.dtype == y.dtype == np.float64
    assert np.all(np.abs(y) <= 1.0)
    again, _ = affcore.synthetic_features(500, persons=4, seed=1)
    np.testing.assert_array_equal(X, again)
    for other in (dict(seed=2), dict(first_person=4), dict(space=1)):
        moved, _ = affcore.synthetic_features(500, persons=4, **{"seed": 1, **other})
        assert not np.array_equal(X, moved), other
    # The features carry their affect: a least-squares readout recovers it.
    A = np.column_stack([X, np.ones(len(X))])
    coef, *_ = np.linalg.lstsq(A[:400], y[:400], rcond=None)
    assert np.corrcoef((A[400:] @ coef)[:, 0], y[400:, 0])[0, 1] > 0.9


def test_bad_arguments():
    with pytest.raises(ValueError, match="persons: 0 is not an integer >= 1"):
        affcore.synthetic_features(10, persons=0)
    with pytest.raises(ValueError, match="samples: -1 is not an integer >= 0"):
        affcore.synthetic_features(-1)
