"""The engine's synthetic data, for experiments without the MCCNN."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from . import _native
from ._gwr import _check_integer


def synthetic_features(
    samples: int, persons: int = 24, *, first_person: int = 0, space: int = 0, seed: int = 0
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """The engine's stand-in for the MCCNN's fused features: `samples`
    expressions of arousal-valence drawn uniformly from [-1, 1]^2, by the
    people ``first_person .. first_person + persons`` of feature space
    `space` in turn, with noise stream `seed`. Returns ``(X, y)``: features
    of shape (samples, 200) and their labels (samples, 2), arousal then
    valence, both float64. A scenario's ``features`` data source draws the
    same features (its space and seed derived from the run's seed)."""
    samples = _check_integer("samples", samples, 0)
    persons = _check_integer("persons", persons, 1)
    first_person = _check_integer("first_person", first_person, 0)
    space = _check_integer("space", space, 0)
    seed = _check_integer("seed", seed, 0)
    return _native.features(samples, persons, first_person, space, seed)
