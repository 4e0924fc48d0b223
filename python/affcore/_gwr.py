"""The GWR and Gamma-GWR estimators: the engine's networks with
scikit-learn's conventions (parameters in ``__init__``, ``get_params`` /
``set_params``, fitted attributes with a trailing underscore)."""

import json
import numbers

import numpy as np

from . import _native
from ._validation import check_rows

try:  # scikit-learn is optional: with it the estimators are its own kind.
    from sklearn.base import BaseEstimator, TransformerMixin
    from sklearn.exceptions import NotFittedError
except ImportError:  # pragma: no cover - exercised without scikit-learn
    from ._base import BaseEstimator, NotFittedError, TransformerMixin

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
_PRECISIONS = {"f64": np.float64, "f32": np.float32}


def _check_choice(name, value, choices):
    if not isinstance(value, str) or value.replace("_", "-") not in choices:
        raise ValueError(f"{name}: {value!r} is not one of {', '.join(choices)}")
    return value.replace("_", "-")


def _check_integer(name, value, minimum):
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum:
        raise ValueError(f"{name}: {value!r} is not an integer >= {minimum}")
    return int(value)


def _check_real(name, value):
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name}: {value!r} is not a number")
    return float(value)


def _snake(params):
    """A network's parameters (the engine's nested kebab-case JSON) as one
    flat dict of the estimators' parameter names."""
    flat = {k.replace("-", "_"): v for k, v in params.items() if k != "options"}
    flat.update({k.replace("-", "_"): v for k, v in params["options"].items()})
    return flat


class _Network(TransformerMixin, BaseEstimator):
    """What GWR and GammaGWR share; see their docstrings."""

    def _resolved_params(self):
        """The engine's parameters: the base with every given value
        replaced, checked (ValueError naming the parameter)."""
        base = _check_choice("base", self.base, BASES)
        overrides = {}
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
        params = json.loads(_native.resolve_params(base, json.dumps(kebab)))
        self._check_contexts(params["contexts"])
        return params

    def _fixed(self):
        return {}

    def _check_contexts(self, contexts):
        pass

    def _dtype(self):
        if self.precision not in _PRECISIONS:
            raise ValueError(f"precision: {self.precision!r} is not one of 'f64', 'f32'")
        return _PRECISIONS[self.precision]

    def _threads(self):
        if self.threads is None:
            return None
        return _check_integer("threads", self.threads, 1)

    def __getstate__(self):
        state = dict(self.__dict__)
        state.pop("_cache", None)
        return state

    def __sklearn_is_fitted__(self):
        return "network_" in self.__dict__

    def _fitted(self):
        if "network_" not in self.__dict__:
            raise NotFittedError(
                f"This {type(self).__name__} instance is not fitted yet. Call 'fit' or "
                "'partial_fit' with appropriate arguments before using this estimator."
            )
        return self.network_

    def _adopt(self, network, history=()):
        """Makes `network` the fitted network."""
        self.network_ = network
        self.params_ = _snake(json.loads(network.params()))
        self.history_ = list(history)
        self._cache = {}
        self.__dict__.pop("_first_row", None)

    def _forget(self):
        for name in ("network_", "params_", "history_", "qe_", "qe_train_", "_cache",
                     "_first_row"):
            self.__dict__.pop(name, None)

    def _cached(self, key, compute):
        network = self._fitted()
        cache = self.__dict__.setdefault("_cache", {})
        if key not in cache:
            cache[key] = compute(network)
        return cache[key]

    # --- training -------------------------------------------------------

    def fit(self, X, y=None, *, epochs=None, shuffle=None, seed=None):
        """Trains a new network on the rows of X, exactly as ``affcore gwr
        train`` does on the same rows: seeded with rows 0 and 1 (or two rows
        drawn with `seed` under ``random_seeding``), `epochs` passes in row
        order (reshuffled every epoch with `shuffle`), the end-of-epoch pass
        after each and the end-of-training pass after the last. `epochs`,
        `shuffle` and `seed` replace the estimator's parameters for this
        call. `y` is ignored. The interpreter lock is released while the
        engine trains; Ctrl-C (KeyboardInterrupt) stops it within a few
        thousand samples and leaves the estimator unfitted. Returns self."""
        params = self._resolved_params()
        dtype = self._dtype()
        epochs = _check_integer("epochs", self.epochs if epochs is None else epochs, 1)
        shuffle = bool(self.shuffle if shuffle is None else shuffle)
        seed = _check_integer("seed", self.seed if seed is None else seed, 0)
        X = check_rows(self, X, dtype=dtype, reset=True, min_samples=2)
        try:
            network, figures = _native.train(
                json.dumps(params),
                X,
                self.precision,
                epochs,
                shuffle,
                seed,
                bool(self.random_seeding),
                self._threads(),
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
        return self

    def partial_fit(self, X, y=None):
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

    def _search(self, X, k):
        network = self._fitted()
        X = check_rows(self, X, dtype=self._dtype(), reset=False)
        return network.search(X, k, self._threads())

    def predict(self, X):
        """The best-matching neuron of each row of X, shape (rows,), int64.
        A Gamma-GWR reads the rows as a sequence, from the fitted network's
        context state; the network itself does not change."""
        indices, _ = self._search(X, 1)
        return indices[:, 0]

    def transform(self, X):
        """The distance of each row of X to its best-matching neuron, in the
        network's distance measure: shape (rows, 1), so that the estimator
        fits in a pipeline."""
        _, distances = self._search(X, 1)
        return distances

    def kneighbors(self, X, k=2, return_distance=True):
        """The `k` nearest neurons of each row of X, nearest first (ties by
        lower index): ``(distances, indices)``, each of shape (rows, k), as
        scikit-learn's neighbours return them (only indices without
        `return_distance`)."""
        k = _check_integer("k", k, 1)
        indices, distances = self._search(X, k)
        return (distances, indices) if return_distance else indices

    def score(self, X, y=None):
        """Minus the mean distance of the rows of X to their best-matching
        neurons (higher is better, as scikit-learn's scores are)."""
        return -float(np.mean(self.transform(X)))

    # --- labels ---------------------------------------------------------

    def set_labels(self, labels):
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

    def label(self, X, y):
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
    def n_neurons_(self):
        """Number of neurons."""
        return len(self._fitted())

    @property
    def weights_(self):
        """Neuron weights, shape (neurons, features)."""
        return self._cached("weights", lambda n: n.weights()[:, 0, :])

    @property
    def contexts_(self):
        """Context descriptors, shape (neurons, K, features) (K = 0 for a GWR)."""
        return self._cached("contexts", lambda n: n.weights()[:, 1:, :])

    @property
    def habituation_(self):
        """Habituation counters, shape (neurons,)."""
        return self._cached("habituation", lambda n: n.habituation())

    @property
    def labels_(self):
        """Neuron labels, shape (neurons, label values); no values until
        labelled (``label`` or ``set_labels``)."""
        return self._cached("labels", lambda n: n.labels())

    @property
    def edges_(self):
        """Edges, shape (edges, 3), int64: rows ``[a, b, age]`` with a < b,
        sorted (as the network file stores them)."""
        return self._cached("edges", lambda n: n.edges())

    # --- files ----------------------------------------------------------

    def save(self, path):
        """Writes the network in the engine's network file format (docs/gwr.md),
        which ``affcore gwr``, ``affcore run`` scenarios and ``load`` read;
        the file is complete or absent."""
        self._fitted().save(str(path))

    @classmethod
    def load(cls, path):
        """An estimator holding the network saved at `path` (by ``save``,
        ``affcore gwr train --save`` or a scenario run), with parameters
        that refit the same network."""
        return cls._from_network(_native.Network.load(str(path)))

    @classmethod
    def _from_network(cls, network):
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
    seed : int, default 0
        Seed of the network's random draws (shuffles, random seeding).
    random_seeding : bool, default False
        Seed the map with two random rows instead of rows 0 and 1.
    threads : int, optional
        Worker threads for this estimator's work (default every core);
        results do not depend on it.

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
        base="reference",
        *,
        activation_threshold=None,
        habituation_threshold=None,
        tau_b=None,
        tau_n=None,
        kappa=None,
        eps_b=None,
        eps_n=None,
        max_age=None,
        max_nodes=None,
        new_node_factor=None,
        distance=None,
        aging=None,
        pruning=None,
        isolated=None,
        bmu_order=None,
        precision="f64",
        epochs=1,
        shuffle=False,
        seed=0,
        random_seeding=False,
        threads=None,
    ):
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
        self.seed = seed
        self.random_seeding = random_seeding
        self.threads = threads

    def _fixed(self):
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
        base="reference",
        *,
        contexts=1,
        activation_threshold=None,
        habituation_threshold=None,
        tau_b=None,
        tau_n=None,
        kappa=None,
        eps_b=None,
        eps_n=None,
        beta=None,
        max_age=None,
        max_nodes=None,
        new_node_factor=None,
        distance=None,
        context_rule=None,
        aging=None,
        pruning=None,
        isolated=None,
        bmu_order=None,
        precision="f64",
        epochs=1,
        shuffle=False,
        seed=0,
        random_seeding=False,
        threads=None,
    ):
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
        self.seed = seed
        self.random_seeding = random_seeding
        self.threads = threads

    def _check_contexts(self, contexts):
        if contexts < 1:
            raise ValueError(
                f"contexts: {contexts} (from base {self.base!r}); a Gamma-GWR needs at least 1 "
                "context descriptor (affcore.GWR is the network without)"
            )


def load(path):
    """The network saved at `path` as a GWR or, with context descriptors, a
    GammaGWR."""
    network = _native.Network.load(str(path))
    cls = GammaGWR if network.contexts > 0 else GWR
    return cls._from_network(network)
