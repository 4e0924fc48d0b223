"""The GWR and Gamma-GWR estimators: the engine's networks with
scikit-learn's conventions (parameters in ``__init__``, ``get_params`` /
``set_params``, fitted attributes with a trailing underscore)."""

from __future__ import annotations

import inspect
import json
import numbers
import os
from collections import defaultdict
from typing import TYPE_CHECKING, Any, Callable, Iterable, Mapping, TypeVar

import numpy as np
import numpy.typing as npt

from . import _native
from ._progress import Lines
from ._types import FloatArray, IndexArray, RandomState, StrPath
from ._validation import check_rows

if TYPE_CHECKING:
    # The types are the fallback's, which has scikit-learn's API (and
    # scikit-learn ships no annotations).
    from matplotlib.axes import Axes
    from networkx import Graph

    from ._base import (
        BaseEstimator,
        ClassNamePrefixFeaturesOutMixin,
        TransformerMixin,
    )
    from ._base import NotFittedError as NotFittedError
else:
    try:  # scikit-learn is optional: with it the estimators are its own kind.
        from sklearn.base import BaseEstimator, ClassNamePrefixFeaturesOutMixin, TransformerMixin
        from sklearn.exceptions import NotFittedError
    except ImportError:  # pragma: no cover - exercised without scikit-learn
        from ._base import (
            BaseEstimator,
            ClassNamePrefixFeaturesOutMixin,
            NotFittedError,
            TransformerMixin,
        )

_N = TypeVar("_N", bound="_Network")
_T = TypeVar("_T")

#: Where a network's parameters start before the given ones replace them:
#: the presets of ``affcore gwr train --preset`` and the paper's models.
BASES = (
    "reference",
    "paper",
    "perception-gwr",
    "affective-memory",
    "time-perception",
    "social-conditioning",
    "mood",
)

#: The options on which the paper and the reference code disagree, and their
#: values (docs/gwr.md and spec/gwr.md explain each).
CHOICES = {
    "distance": ("weighted-sum-norm", "squared-rows", "sum-of-norms"),
    "context_rule": ("previous-rows", "paper-eq3"),
    "aging": ("every-edge", "marsland"),
    "pruning": ("end-of-epoch", "every-step"),
    "isolated": ("end-of-training", "every-step", "never"),
    "bmu_order": ("habituate-then-adapt", "adapt-then-habituate"),
}

_REALS = (
    "activation_threshold",
    "habituation_threshold",
    "tau_b",
    "tau_n",
    "kappa",
    "eps_b",
    "eps_n",
    "beta",
    "new_node_factor",
)
#: The integer parameters and their smallest values.
_INTEGERS = {"contexts": 0, "max_age": 0, "max_nodes": 2}
_PRECISIONS: dict[str, type[np.floating[Any]]] = {"f64": np.float64, "f32": np.float32}


def _check_choice(name: str, value: object, choices: Iterable[str]) -> str:
    if not isinstance(value, str) or value.replace("_", "-") not in choices:
        raise ValueError(f"{name}: {value!r} is not one of {', '.join(choices)}")
    return value.replace("_", "-")


def _check_integer(name: str, value: object, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum:
        raise ValueError(f"{name}: {value!r} is not an integer >= {minimum}")
    return int(value)


def _check_real(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name}: {value!r} is not a number")
    return float(value)


#: Parameters that took scikit-learn's names, by old name (and
#: ``kneighbors``'s keyword).
_RENAMED = {"seed": "random_state", "threads": "n_jobs"}
_RENAMED_KNEIGHBORS = {"k": "n_neighbors"}

#: The most worker threads a pool may have (the engine's, as ``--threads``).
_MAX_JOBS = _native.MAX_THREADS


def _refuse_old_names(where: str, given: Mapping[str, object]) -> None:
    """TypeError for any parameter in `given` under its old name, naming
    scikit-learn's (the others are left to the call)."""
    old = {k: v for k, v in given.items() if k in _RENAMED}
    if old:
        _refuse_renamed(where, old)


def _refuse_renamed(
    where: str, given: Mapping[str, object], renamed: Mapping[str, str] = _RENAMED
) -> None:
    """TypeError for keywords `given` (a dict) that are not `where`'s,
    naming scikit-learn's name where one was renamed."""
    for name in given:
        if name in renamed:
            raise TypeError(
                f"{where}: `{name}` is now `{renamed[name]}` (scikit-learn's name): "
                f"pass {renamed[name]}={given[name]!r}"
            )
        raise TypeError(f"{where} got an unexpected keyword argument {name!r}")


def _seed_of(random_state: object) -> int:
    """The engine's 64-bit seed of a scikit-learn `random_state`: an int
    (itself), None (drawn from NumPy's global RandomState, as scikit-learn's
    ``check_random_state(None)`` does), a ``numpy.random.RandomState`` or a
    ``numpy.random.Generator`` (a seed drawn from it)."""
    if random_state is None:
        random_state = np.random.mtrand._rand
    if isinstance(random_state, np.random.RandomState):
        return int(random_state.randint(np.iinfo(np.int64).max, dtype=np.int64))
    if isinstance(random_state, np.random.Generator):
        return int(random_state.integers(np.iinfo(np.int64).max, dtype=np.int64))
    if (
        isinstance(random_state, bool)
        or not isinstance(random_state, numbers.Integral)
        or not 0 <= int(random_state) < 2**64
    ):
        raise ValueError(
            f"random_state: {random_state!r} is not an integer from 0 to 2**64 - 1, None, "
            "a numpy.random.RandomState or a numpy.random.Generator"
        )
    return int(random_state)


def _threads_of(n_jobs: object) -> int | None:
    """Worker threads for scikit-learn's `n_jobs`: None or -1 every core,
    a positive count itself, -2 every core but one and so on (joblib's
    rule); 0 is refused."""
    if n_jobs is None:
        return None
    if isinstance(n_jobs, bool) or not isinstance(n_jobs, numbers.Integral) or n_jobs == 0:
        raise ValueError(
            f"n_jobs: {n_jobs!r} is not a nonzero integer (or None): a count of threads, "
            "or -1 for every core, -2 for every core but one"
        )
    jobs = int(n_jobs)
    if jobs > _MAX_JOBS:
        raise ValueError(f"n_jobs: {jobs} is past {_MAX_JOBS}, the most threads a pool has")
    if jobs < 0:
        return max(1, (os.cpu_count() or 1) + 1 + jobs)
    return jobs


def _snake(params: dict[str, Any]) -> dict[str, Any]:
    """A network's parameters (the engine's nested kebab-case JSON) as one
    flat dict of the estimators' parameter names."""
    flat = {k.replace("-", "_"): v for k, v in params.items() if k != "options"}
    flat.update({k.replace("-", "_"): v for k, v in params["options"].items()})
    return flat


class _RefusesOldNames(type):
    """Refuses the parameters' old names when an estimator is made, naming
    scikit-learn's (``GWR(seed=3)``): before ``__init__``, whose signature
    stays the parameters alone, as scikit-learn's checks require."""

    def __init__(cls, name: str, bases: tuple[type, ...], namespace: dict[str, Any]) -> None:
        super().__init__(name, bases, namespace)
        # The class's signature is its __init__'s (without self), not this
        # __call__'s, for inspect and scikit-learn.
        own = namespace.get("__init__")
        if own is not None:
            init = inspect.signature(own)
            cls.__signature__ = init.replace(parameters=list(init.parameters.values())[1:])

    def __call__(cls, *args: Any, **kwargs: Any) -> Any:
        _refuse_old_names(cls.__name__, kwargs)
        return super().__call__(*args, **kwargs)


class _Network(
    ClassNamePrefixFeaturesOutMixin, TransformerMixin, BaseEstimator, metaclass=_RefusesOldNames
):
    """What GWR and GammaGWR share; see their docstrings."""

    # The parameters every network has (set by the subclasses' __init__).
    base: str
    precision: str
    epochs: int
    shuffle: bool
    random_state: RandomState
    random_seeding: bool
    n_jobs: int | None
    verbose: int
    # Fitted.
    network_: _native.Network
    params_: dict[str, Any]
    history_: list[dict[str, Any]]
    qe_train_: float
    qe_: float
    n_features_in_: int
    feature_names_in_: npt.NDArray[np.object_]
    _cache: dict[str, Any]
    _first_row: FloatArray

    def set_params(self: _N, **params: Any) -> _N:
        """Sets parameters by name (``seed`` and ``threads`` are refused
        naming ``random_state`` and ``n_jobs``); returns self."""
        _refuse_old_names(f"{type(self).__name__}.set_params", params)
        return super().set_params(**params)

    @property
    def _n_features_out(self) -> int:  # type: ignore[override]
        # transform's one column: the distance to the best-matching neuron
        # (get_feature_names_out names it `gwr0` / `gammagwr0`).
        self._fitted()
        return 1

    def _resolved_params(self) -> dict[str, Any]:
        """The engine's parameters: the base with every given value
        replaced, checked (ValueError naming the parameter)."""
        base = _check_choice("base", self.base, BASES)
        overrides: dict[str, Any] = {}
        for name in _REALS:
            value = getattr(self, name, None)
            if value is not None:
                overrides[name] = _check_real(name, value)
        for name, minimum in _INTEGERS.items():
            value = getattr(self, name, None)
            if value is not None:
                overrides[name] = _check_integer(name, value, minimum)
        for name, choices in CHOICES.items():
            value = getattr(self, name, None)
            if value is not None:
                overrides[name] = _check_choice(name, value, choices)
        overrides.update(self._fixed())
        kebab = {k.replace("_", "-"): v for k, v in overrides.items()}
        params: dict[str, Any] = json.loads(_native.resolve_params(base, json.dumps(kebab)))
        self._check_contexts(params["contexts"])
        return params

    def _fixed(self) -> dict[str, Any]:
        return {}

    def _check_contexts(self, contexts: int) -> None:
        pass

    def _dtype(self) -> type[np.floating[Any]]:
        if self.precision not in _PRECISIONS:
            raise ValueError(f"precision: {self.precision!r} is not one of 'f64', 'f32'")
        return _PRECISIONS[self.precision]

    def _threads(self) -> int | None:
        return _threads_of(self.n_jobs)

    def _verbose(self) -> int:
        verbose = int(self.verbose) if isinstance(self.verbose, bool) else self.verbose
        return _check_integer("verbose", verbose, 0)

    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        state.pop("_cache", None)
        return state

    def __sklearn_is_fitted__(self) -> bool:
        return "network_" in self.__dict__

    def _fitted(self) -> _native.Network:
        if "network_" not in self.__dict__:
            raise NotFittedError(
                f"This {type(self).__name__} instance is not fitted yet. Call 'fit' or "
                "'partial_fit' with appropriate arguments before using this estimator."
            )
        return self.network_

    def _adopt(self, network: _native.Network, history: Iterable[dict[str, Any]] = ()) -> None:
        """Makes `network` the fitted network."""
        self.network_ = network
        self.params_ = _snake(json.loads(network.params()))
        self.history_ = list(history)
        self._cache = {}
        self.__dict__.pop("_first_row", None)

    def _forget(self) -> None:
        for name in ("network_", "params_", "history_", "qe_", "qe_train_", "_cache",
                     "_first_row"):
            self.__dict__.pop(name, None)

    def _cached(self, key: str, compute: Callable[[_native.Network], _T]) -> _T:
        network = self._fitted()
        cache = self.__dict__.setdefault("_cache", {})
        if key not in cache:
            cache[key] = compute(network)
        value: _T = cache[key]
        return value

    # --- training -------------------------------------------------------

    def fit(
        self: _N,
        X: npt.ArrayLike,
        y: object = None,
        *,
        epochs: int | None = None,
        shuffle: bool | None = None,
        random_state: RandomState = None,
        **renamed: object,
    ) -> _N:
        """Trains a new network on the rows of X, exactly as ``affcore gwr
        train`` does on the same rows: seeded with rows 0 and 1 (or two rows
        drawn with the seed of `random_state` under ``random_seeding``),
        `epochs` passes in row order (reshuffled every epoch with
        `shuffle`), the end-of-epoch pass after each and the end-of-training
        pass after the last. `epochs`, `shuffle` and `random_state` replace
        the estimator's parameters for this call. `y` is ignored. The
        interpreter lock is released while the engine trains; Ctrl-C
        (KeyboardInterrupt) stops it within a few thousand samples and
        leaves the estimator unfitted. With ``verbose`` it prints its
        progress, then each epoch's figures. Returns self."""
        if renamed:
            _refuse_renamed(f"{type(self).__name__}.fit", renamed)
        params = self._resolved_params()
        dtype = self._dtype()
        epochs = _check_integer("epochs", self.epochs if epochs is None else epochs, 1)
        shuffle = bool(self.shuffle if shuffle is None else shuffle)
        seed = _seed_of(self.random_state if random_state is None else random_state)
        verbose = self._verbose()
        threads = self._threads()
        X = check_rows(self, X, dtype=dtype, reset=True, min_samples=2)
        # What ``verbose`` prints while the fit runs, to standard output as
        # scikit-learn's estimators print: a line a second (every call from
        # verbose 2) with the samples learned, the rate and the time left.
        progress = (
            Lines(f"[{type(self).__name__}]", "samples", "stdout", 0.0 if verbose >= 2 else 1.0)
            if verbose
            else None
        )
        try:
            network, figures = _native.train(
                json.dumps(params),
                X,
                self.precision,
                epochs,
                shuffle,
                seed,
                bool(self.random_seeding),
                threads,
                progress,
            )
        except BaseException:
            # A fit that did not finish (an error, Ctrl-C) leaves the
            # estimator unfitted, not half of the new fit and half the old.
            self._forget()
            raise
        figures = json.loads(figures)
        self._adopt(network, figures["history"])
        self.qe_train_ = figures["qe_train"]
        self.qe_ = figures["qe"]
        if verbose:
            for i, epoch in enumerate(self.history_, 1):
                print(
                    f"[{type(self).__name__}] epoch {i}/{epochs}: {epoch['neurons']} neurons, "
                    f"{epoch['edges']} edges, qe_train {epoch['qe_train']:.6g}",
                    flush=True,
                )
            print(f"[{type(self).__name__}] qe {self.qe_:.6g}", flush=True)
        return self

    def partial_fit(self: _N, X: npt.ArrayLike, y: object = None) -> _N:
        """Learns the rows of X online, one learning step each in order, the
        context carried from row to row and from call to call. A new
        network is seeded with the first two rows it is given (a single
        first row waits for the second); a fitted one continues. There is
        no end-of-epoch pass (edges are pruned and neurons removed only
        where the options do it every step), as the engine's online
        memories learn. Ctrl-C stops it between two rows, the rows before
        learned. `y` is ignored. Returns self."""
        dtype = self._dtype()
        if "network_" in self.__dict__:
            X = check_rows(self, X, dtype=dtype, reset=False)
            # Before learning: a Ctrl-C midway leaves the rows before it
            # learned, and nothing cached from before them.
            self._cache = {}
            self.network_.learn(X)
            return self
        first = self.__dict__.get("_first_row")
        X = check_rows(self, X, dtype=dtype, reset=first is None)
        if first is not None:
            X = np.vstack([first, X])
        if X.shape[0] < 2:
            self._first_row = X
            return self
        params = self._resolved_params()
        self._adopt(_native.online(json.dumps(params), X, self.precision))
        return self

    # --- queries --------------------------------------------------------

    def _search(self, X: npt.ArrayLike, k: int) -> tuple[IndexArray, FloatArray]:
        network = self._fitted()
        X = check_rows(self, X, dtype=self._dtype(), reset=False)
        return network.search(X, k, self._threads())

    def predict(self, X: npt.ArrayLike) -> IndexArray:
        """The best-matching neuron of each row of X, shape (rows,), int64.
        A Gamma-GWR reads the rows as a sequence, from the fitted network's
        context state; the network itself does not change."""
        indices, _ = self._search(X, 1)
        return indices[:, 0]

    def transform(self, X: npt.ArrayLike) -> FloatArray:
        """The distance of each row of X to its best-matching neuron, in the
        network's distance measure: shape (rows, 1), so that the estimator
        fits in a pipeline."""
        _, distances = self._search(X, 1)
        return distances

    def kneighbors(
        self,
        X: npt.ArrayLike,
        n_neighbors: int = 2,
        return_distance: bool = True,
        **renamed: object,
    ) -> tuple[FloatArray, IndexArray] | IndexArray:
        """The `n_neighbors` nearest neurons of each row of X, nearest first
        (ties by lower index): ``(distances, indices)``, each of shape
        (rows, n_neighbors), as scikit-learn's neighbours return them (only
        indices without `return_distance`)."""
        if renamed:
            _refuse_renamed(f"{type(self).__name__}.kneighbors", renamed, _RENAMED_KNEIGHBORS)
        n_neighbors = _check_integer("n_neighbors", n_neighbors, 1)
        if n_neighbors > self.n_neurons_:
            raise ValueError(
                f"Expected n_neighbors <= n_neurons_, but n_neighbors = {n_neighbors}, "
                f"n_neurons_ = {self.n_neurons_}"
            )
        indices, distances = self._search(X, n_neighbors)
        return (distances, indices) if return_distance else indices

    def score(self, X: npt.ArrayLike, y: object = None) -> float:
        """Minus the mean distance of the rows of X to their best-matching
        neurons (higher is better, as scikit-learn's scores are)."""
        return -self.quantization_error(X)

    # --- the map's quality and structure (as SOM and GNG users read it) --

    def topographic_error(self, X: npt.ArrayLike) -> float:
        """The share of the rows of X whose two nearest neurons are not
        joined by an edge: a growing network's analogue of a SOM's
        topographic error (MiniSom's, where the two must be neighbours on
        the grid). 0 when the map's edges keep every row's neighbourhood."""
        _, indices = self.kneighbors(X, n_neighbors=2)
        # Each pair as one key, lower index first (as edges_ stores them).
        n = self.n_neurons_
        pairs = np.sort(indices, axis=1)
        edges = self.edges_
        linked = np.isin(pairs[:, 0] * n + pairs[:, 1], edges[:, 0] * n + edges[:, 1])
        return float(np.mean(~linked))

    def quantization_error(self, X: npt.ArrayLike) -> float:
        """The mean distance of the rows of X to their best-matching neurons,
        in the network's distance measure (MiniSom's quantization error;
        ``-score``)."""
        return float(np.mean(self.transform(X)))

    def win_map(
        self, X: npt.ArrayLike, return_indices: bool = False
    ) -> defaultdict[int, list[Any]]:
        """The rows of X that each neuron wins, as MiniSom's ``win_map``: a
        ``defaultdict(list)`` from a neuron's index to its rows (their
        indices into X with `return_indices`), in row order; a neuron no row
        reaches is absent."""
        bmu = self.predict(X)
        rows = check_rows(self, X, dtype=self._dtype(), reset=False)
        won = defaultdict(list)
        for i, neuron in enumerate(bmu.tolist()):
            won[neuron].append(i if return_indices else rows[i])
        return won

    def activation_response(self, X: npt.ArrayLike) -> IndexArray:
        """How many rows of X each neuron wins, shape (neurons,), int64
        (MiniSom's ``activation_response``)."""
        return np.bincount(self.predict(X), minlength=self.n_neurons_).astype(np.int64)

    def distance_map(self, scaling: str = "sum") -> npt.NDArray[np.float64]:
        """Each neuron's distance to its neighbours on the graph, as
        MiniSom's U-matrix (``distance_map``): the sum (`scaling` "sum") or
        mean ("mean") of the Euclidean distances from its weight to those of
        the neurons its edges join, divided by the largest; shape
        (neurons,), 0 for a neuron without edges."""
        if scaling not in ("sum", "mean"):
            raise ValueError(f"scaling: {scaling!r} is not 'sum' or 'mean'")
        weights = self.weights_
        edges = self.edges_
        n = self.n_neurons_
        lengths = np.linalg.norm(weights[edges[:, 0]] - weights[edges[:, 1]], axis=1)
        total = np.zeros(n)
        np.add.at(total, edges[:, 0], lengths)
        np.add.at(total, edges[:, 1], lengths)
        if scaling == "mean":
            degree = np.bincount(edges[:, :2].ravel(), minlength=n)
            total = np.divide(total, degree, out=np.zeros(n), where=degree > 0)
        largest = total.max() if n else 0.0
        return total / largest if largest > 0 else total

    def to_networkx(self) -> Graph:
        """The fitted map as a ``networkx.Graph`` (networkx is optional:
        ``pip install networkx``): node i per neuron with ``weight`` (its
        weight vector), ``habituation`` and, when labelled, ``label``; an
        edge per edge with its ``age`` and ``length`` (the Euclidean
        distance between the weights). The graph's attributes name the
        estimator and its K."""
        try:
            import networkx as nx
        except ImportError:
            raise ImportError(
                "to_networkx needs networkx, which affcore does not install: "
                "pip install networkx"
            ) from None
        weights, habituation, labels = self.weights_, self.habituation_, self.labels_
        graph = nx.Graph(estimator=type(self).__name__, contexts=int(self.contexts_.shape[1]))
        for i in range(self.n_neurons_):
            attributes = {"weight": weights[i], "habituation": float(habituation[i])}
            if labels.shape[1] > 0:
                attributes["label"] = labels[i]
            graph.add_node(i, **attributes)
        for a, b, age in self.edges_.tolist():
            graph.add_edge(a, b, age=age, length=float(np.linalg.norm(weights[a] - weights[b])))
        return graph

    def plot(
        self,
        X: npt.ArrayLike | None = None,
        *,
        dims: tuple[int, int] = (0, 1),
        ax: Axes | None = None,
        edges: bool = True,
    ) -> Axes:
        """Draws the fitted map with matplotlib (optional: ``pip install
        matplotlib``): each neuron's weight on the features `dims` (two
        column indices), coloured by its habituation, its edges as lines,
        and the rows of X, if given, as small grey points beneath. Returns
        the Axes."""
        try:
            import matplotlib.pyplot as plt
            from matplotlib.collections import LineCollection
        except ImportError:
            raise ImportError(
                "plot needs matplotlib, which affcore does not install: pip install matplotlib"
            ) from None
        weights = self.weights_
        features = weights.shape[1]
        if (
            len(dims) != 2
            or any(isinstance(d, bool) or not isinstance(d, numbers.Integral) for d in dims)
            or not all(0 <= d < features for d in dims)
        ):
            raise ValueError(
                f"dims: {tuple(dims)!r} is not two feature indices from 0 to {features - 1}"
            )
        a, b = (int(d) for d in dims)
        if ax is None:
            _, ax = plt.subplots()
        if X is not None:
            rows = check_rows(self, X, dtype=self._dtype(), reset=False)
            ax.scatter(rows[:, a], rows[:, b], s=4, c="0.75", label="rows", zorder=1)
        if edges and len(self.edges_):
            segments = weights[self.edges_[:, :2]][:, :, [a, b]]
            ax.add_collection(LineCollection(list(segments), colors="0.3", linewidths=0.8, zorder=2))
        points = ax.scatter(
            weights[:, a], weights[:, b], c=self.habituation_, cmap="viridis", s=18,
            vmin=0.0, vmax=1.0, zorder=3, label="neurons",
        )
        names = getattr(self, "feature_names_in_", None)
        ax.set_xlabel(str(names[a]) if names is not None else f"feature {a}")
        ax.set_ylabel(str(names[b]) if names is not None else f"feature {b}")
        ax.set_title(f"{type(self).__name__}: {self.n_neurons_} neurons, {len(self.edges_)} edges")
        ax.figure.colorbar(points, ax=ax, label="habituation")
        ax.autoscale_view()
        return ax

    # --- labels ---------------------------------------------------------

    def set_labels(self: _N, labels: npt.ArrayLike) -> _N:
        """Gives every neuron a label: `labels` has one row per neuron.
        Returns self."""
        network = self._fitted()
        labels = np.asarray(labels)
        if labels.ndim == 1:
            labels = labels.reshape(-1, 1)
        labels = check_rows(
            _Labels(), labels, dtype=self._dtype(), reset=True, min_samples=0, name="labels"
        )
        network.set_labels(labels)
        self._cache = {}
        return self

    def label(self: _N, X: npt.ArrayLike, y: npt.ArrayLike) -> _N:
        """Labels every neuron with the mean of `y` over the rows of X whose
        best-matching neuron it is; a neuron no row reaches takes the label
        of the nearest neuron (by weight) that one does. `y` has one value
        or one row of values per row of X. Returns self."""
        y = np.asarray(y, dtype=np.float64)
        if y.ndim == 1:
            y = y.reshape(-1, 1)
        bmu = self.predict(X)
        if y.ndim != 2 or y.shape[0] != bmu.shape[0]:
            raise ValueError(f"y: has shape {y.shape}, expected one row per row of X ({bmu.shape[0]})")
        if not np.isfinite(y).all():
            raise ValueError("Input y contains NaN or infinity.")
        n = self.n_neurons_
        sums = np.zeros((n, y.shape[1]))
        np.add.at(sums, bmu, y)
        counts = np.bincount(bmu, minlength=n)
        reached = counts > 0
        labels = np.empty_like(sums)
        labels[reached] = sums[reached] / counts[reached, None]
        if not reached.all():
            weights = self.weights_
            hit = np.flatnonzero(reached)
            for i in np.flatnonzero(~reached):
                nearest = hit[np.argmin(((weights[hit] - weights[i]) ** 2).sum(axis=1))]
                labels[i] = labels[nearest]
        return self.set_labels(labels)

    # --- the fitted network ---------------------------------------------

    @property
    def n_neurons_(self) -> int:
        """Number of neurons."""
        return len(self._fitted())

    @property
    def weights_(self) -> FloatArray:
        """Neuron weights, shape (neurons, features)."""
        return self._cached("weights", lambda n: n.weights()[:, 0, :])

    @property
    def contexts_(self) -> FloatArray:
        """Context descriptors, shape (neurons, K, features) (K = 0 for a GWR)."""
        return self._cached("contexts", lambda n: n.weights()[:, 1:, :])

    @property
    def habituation_(self) -> FloatArray:
        """Habituation counters, shape (neurons,)."""
        return self._cached("habituation", lambda n: n.habituation())

    @property
    def labels_(self) -> FloatArray:
        """Neuron labels, shape (neurons, label values); no values until
        labelled (``label`` or ``set_labels``)."""
        return self._cached("labels", lambda n: n.labels())

    @property
    def edges_(self) -> IndexArray:
        """Edges, shape (edges, 3), int64: rows ``[a, b, age]`` with a < b,
        sorted (as the network file stores them)."""
        return self._cached("edges", lambda n: n.edges())

    # --- files ----------------------------------------------------------

    def save(self, path: StrPath) -> None:
        """Writes the network in the engine's network file format (docs/gwr.md),
        which ``affcore gwr``, ``affcore run`` scenarios and ``load`` read;
        the file is complete or absent."""
        self._fitted().save(str(path))

    @classmethod
    def load(cls: type[_N], path: StrPath) -> _N:
        """An estimator holding the network saved at `path` (by ``save``,
        ``affcore gwr train --save`` or a scenario run), with parameters
        that refit the same network."""
        return cls._from_network(_native.Network.load(str(path)))

    @classmethod
    def _from_network(cls: type[_N], network: _native.Network) -> _N:
        params = _snake(json.loads(network.params()))
        expected = cls is GammaGWR
        if (network.contexts > 0) != expected:
            other = "GammaGWR" if network.contexts > 0 else "GWR"
            raise ValueError(
                f"the network has {network.contexts} context descriptors: load it with "
                f"affcore.{other} (or affcore.load)"
            )
        names = set(cls._get_param_names())
        estimator = cls(**{k: v for k, v in params.items() if k in names})
        estimator.precision = network.precision
        estimator.n_features_in_ = network.dim
        estimator._adopt(network)
        return estimator


class _Labels:
    """Stands in for an estimator while a label array is checked."""


_PARAMETER_DOCS = """
    base : str, default "reference"
        Where the parameters start: the preset ``"reference"`` (the GDM
        reference code's numerics: h_T 0.1, a_T 0.95, max age 600) or
        ``"paper"`` (Marsland aging, per-step pruning and isolated-neuron
        removal, with the paper's Perception-GWR row), or one of the paper's
        models: ``"perception-gwr"``, ``"affective-memory"``,
        ``"time-perception"``, ``"social-conditioning"``, ``"mood"``.
    activation_threshold, habituation_threshold : float, optional
        Insertion threshold a_T and habituation threshold h_T.
    tau_b, tau_n, kappa : float, optional
        Habituation rates of the best-matching unit and its neighbours, and
        the habituation constant.
    eps_b, eps_n : float, optional
        Learning rates of the best-matching unit and its neighbours.
    max_age : int, optional
        Largest edge age; older edges are pruned.
    max_nodes : int, optional
        Largest number of neurons (unlimited by default).
    new_node_factor : float, optional
        A new neuron's rows are f W_b + (1 - f) G.
    distance, aging, pruning, isolated, bmu_order : str, optional
        The options on which the paper and the reference code disagree
        (``affcore.CHOICES`` lists their values).
    precision : {"f64", "f32"}, default "f64"
        The network's floating-point precision (the engine's sessions run
        in f32; golden comparisons in f64).
    epochs : int, default 1
        Passes over the data in ``fit``.
    shuffle : bool, default False
        Reshuffle the rows every epoch (row order otherwise).
    random_state : int, RandomState, Generator or None, default 0
        Seed of the network's random draws (shuffles, random seeding): an
        int is the engine's seed (``affcore gwr train --seed``); None, a
        ``numpy.random.RandomState`` or a ``Generator`` draws one. The
        default is 0, so that a fit repeats.
    random_seeding : bool, default False
        Seed the map with two random rows instead of rows 0 and 1.
    n_jobs : int, optional
        Worker threads for this estimator's work: None or -1 every core,
        -2 every core but one; results do not depend on it.
    verbose : int, default 0
        Print the fit's progress (a line a second; every few thousand
        samples from 2) and each epoch's figures to standard output.

    A parameter left None takes the base's value.
"""

_ATTRIBUTE_DOCS = """
    Attributes
    ----------
    network_ : affcore._native.Network
        The engine's network.
    n_neurons_ : int
    weights_ : ndarray of shape (n_neurons, n_features)
    contexts_ : ndarray of shape (n_neurons, K, n_features)
    habituation_ : ndarray of shape (n_neurons,)
    labels_ : ndarray of shape (n_neurons, n_label_values)
    edges_ : ndarray of shape (n_edges, 3)
        Rows ``[a, b, age]``.
    params_ : dict
        Every parameter and option the network was trained with.
    history_ : list of dict
        One entry per epoch of ``fit``: neurons, edges, qe_train.
    qe_train_, qe_ : float
        After ``fit``: the mean best-matching distance over the last epoch,
        and the mean distance of each row to its nearest weight.
    n_features_in_ : int
    feature_names_in_ : ndarray of str
        The DataFrame's column names, when fitted on one.
"""


class GWR(_Network):
    __doc__ = (
        """A growing-when-required network (Marsland et al. 2002) as the
    affcore engine trains it: the Perception-GWR of the paper.

    Parameters
    ----------"""
        + _PARAMETER_DOCS
        + _ATTRIBUTE_DOCS
    )

    def __init__(
        self,
        base: str = "reference",
        *,
        activation_threshold: float | None = None,
        habituation_threshold: float | None = None,
        tau_b: float | None = None,
        tau_n: float | None = None,
        kappa: float | None = None,
        eps_b: float | None = None,
        eps_n: float | None = None,
        max_age: int | None = None,
        max_nodes: int | None = None,
        new_node_factor: float | None = None,
        distance: str | None = None,
        aging: str | None = None,
        pruning: str | None = None,
        isolated: str | None = None,
        bmu_order: str | None = None,
        precision: str = "f64",
        epochs: int = 1,
        shuffle: bool = False,
        random_state: RandomState = 0,
        random_seeding: bool = False,
        n_jobs: int | None = None,
        verbose: int = 0,
    ) -> None:
        self.base = base
        self.activation_threshold = activation_threshold
        self.habituation_threshold = habituation_threshold
        self.tau_b = tau_b
        self.tau_n = tau_n
        self.kappa = kappa
        self.eps_b = eps_b
        self.eps_n = eps_n
        self.max_age = max_age
        self.max_nodes = max_nodes
        self.new_node_factor = new_node_factor
        self.distance = distance
        self.aging = aging
        self.pruning = pruning
        self.isolated = isolated
        self.bmu_order = bmu_order
        self.precision = precision
        self.epochs = epochs
        self.shuffle = shuffle
        self.random_state = random_state
        self.random_seeding = random_seeding
        self.n_jobs = n_jobs
        self.verbose = verbose

    def _fixed(self) -> dict[str, Any]:
        return {"contexts": 0}


class GammaGWR(_Network):
    __doc__ = (
        """A Gamma-GWR (Parisi et al. 2017): a GWR whose neurons carry K
    context descriptors, so that it learns sequences; the affective memory,
    affective cores and mood of the paper are Gamma-GWRs.

    Parameters
    ----------
    contexts : int or None, default 1
        Context descriptors K (at least 1); None takes the base's K (10 for
        "affective-memory" and "mood", 5 for the cores).
    beta : float, optional
        Context blending of the global-context recursion.
    context_rule : {"previous-rows", "paper-eq3"}, optional
        The global-context recursion."""
        + _PARAMETER_DOCS
        + _ATTRIBUTE_DOCS
    )

    def __init__(
        self,
        base: str = "reference",
        *,
        contexts: int | None = 1,
        activation_threshold: float | None = None,
        habituation_threshold: float | None = None,
        tau_b: float | None = None,
        tau_n: float | None = None,
        kappa: float | None = None,
        eps_b: float | None = None,
        eps_n: float | None = None,
        beta: float | None = None,
        max_age: int | None = None,
        max_nodes: int | None = None,
        new_node_factor: float | None = None,
        distance: str | None = None,
        context_rule: str | None = None,
        aging: str | None = None,
        pruning: str | None = None,
        isolated: str | None = None,
        bmu_order: str | None = None,
        precision: str = "f64",
        epochs: int = 1,
        shuffle: bool = False,
        random_state: RandomState = 0,
        random_seeding: bool = False,
        n_jobs: int | None = None,
        verbose: int = 0,
    ) -> None:
        self.base = base
        self.contexts = contexts
        self.activation_threshold = activation_threshold
        self.habituation_threshold = habituation_threshold
        self.tau_b = tau_b
        self.tau_n = tau_n
        self.kappa = kappa
        self.eps_b = eps_b
        self.eps_n = eps_n
        self.beta = beta
        self.max_age = max_age
        self.max_nodes = max_nodes
        self.new_node_factor = new_node_factor
        self.distance = distance
        self.context_rule = context_rule
        self.aging = aging
        self.pruning = pruning
        self.isolated = isolated
        self.bmu_order = bmu_order
        self.precision = precision
        self.epochs = epochs
        self.shuffle = shuffle
        self.random_state = random_state
        self.random_seeding = random_seeding
        self.n_jobs = n_jobs
        self.verbose = verbose

    def _check_contexts(self, contexts: int) -> None:
        if contexts < 1:
            raise ValueError(
                f"contexts: {contexts} (from base {self.base!r}); a Gamma-GWR needs at least 1 "
                "context descriptor (affcore.GWR is the network without)"
            )


def load(path: StrPath) -> GWR | GammaGWR:
    """The network saved at `path` as a GWR or, with context descriptors, a
    GammaGWR."""
    network = _native.Network.load(str(path))
    cls = GammaGWR if network.contexts > 0 else GWR
    return cls._from_network(network)
