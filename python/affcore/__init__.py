"""affcore from Python: the engine's growing-when-required networks as
scikit-learn estimators, and its scenario runs.

    >>> import numpy as np, affcore
    >>> X = np.random.default_rng(0).normal(size=(500, 3))
    >>> gwr = affcore.GWR(epochs=3).fit(X)
    >>> gwr.predict(X[:4]).shape
    (4,)

``GWR`` and ``GammaGWR`` train exactly as ``affcore gwr train`` does (the
same network, bit for bit, from the same rows and parameters) and save
networks in the engine's file format; ``run`` runs a scenario as ``affcore
run`` does and ``read_run`` reads a run's outputs back (its tables as pandas
DataFrames when pandas is installed), and ``read_recording`` a run's MCAP
recording, one DataFrame per topic.
"""

from ._data import synthetic_features
from ._gwr import BASES, CHOICES, GWR, GammaGWR, NotFittedError, load
from ._native import Network, __version__
from ._recording import Recording, read_recording
from ._runs import Run, read_run, run

__all__ = [
    "BASES",
    "CHOICES",
    "GWR",
    "GammaGWR",
    "Network",
    "NotFittedError",
    "Recording",
    "Run",
    "__version__",
    "load",
    "read_recording",
    "read_run",
    "run",
    "synthetic_features",
]
