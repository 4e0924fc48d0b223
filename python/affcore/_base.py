"""What the estimators take from scikit-learn when it is not installed:
``get_params`` / ``set_params`` read from ``__init__``'s signature, a
``repr`` of the parameters that differ from their defaults,
``fit_transform``, ``set_output`` and ``get_feature_names_out``, and the
not-fitted error (a ValueError and an
AttributeError, as scikit-learn's)."""

from __future__ import annotations

import functools
import inspect
from typing import Any, Callable, TypeVar

import numpy as np
import numpy.typing as npt

_Self = TypeVar("_Self")


class NotFittedError(ValueError, AttributeError):
    """An estimator used before ``fit`` or ``partial_fit``."""


class BaseEstimator:
    """Parameters as scikit-learn's estimators keep them."""

    @classmethod
    def _get_param_names(cls) -> list[str]:
        signature = inspect.signature(cls.__init__)
        return sorted(
            p.name
            for p in signature.parameters.values()
            if p.name != "self" and p.kind != p.VAR_KEYWORD
        )

    def get_params(self, deep: bool = True) -> dict[str, Any]:
        """The estimator's parameters, by name."""
        return {name: getattr(self, name) for name in self._get_param_names()}

    def set_params(self: _Self, **params: Any) -> _Self:
        """Sets parameters by name; returns self."""
        valid = self._get_param_names()  # type: ignore[attr-defined]
        for name, value in params.items():
            if name not in valid:
                raise ValueError(
                    f"Invalid parameter {name!r} for estimator {self!r}. Valid parameters "
                    f"are: {valid!r}."
                )
            setattr(self, name, value)
        return self

    def __repr__(self) -> str:
        defaults = {
            p.name: p.default for p in inspect.signature(type(self).__init__).parameters.values()
        }
        changed = [
            f"{name}={value!r}"
            for name, value in self.get_params().items()
            if defaults.get(name, inspect.Parameter.empty) != value
        ]
        return f"{type(self).__name__}({', '.join(changed)})"


class ClassNamePrefixFeaturesOutMixin:
    """``get_feature_names_out``: the class's name in lower case and the
    output column's number (``gwr0``), as scikit-learn names them."""

    _n_features_out: int
    n_features_in_: int

    def get_feature_names_out(
        self, input_features: npt.ArrayLike | None = None
    ) -> npt.NDArray[np.object_]:
        """The names of ``transform``'s columns; `input_features`, if
        given, must be the fitted feature names."""
        n_out = self._n_features_out
        if input_features is not None:
            given = np.asarray(input_features, dtype=object)
            fitted = getattr(self, "feature_names_in_", None)
            if fitted is not None and not np.array_equal(given, fitted):
                raise ValueError("input_features is not equal to feature_names_in_")
            if len(given) != self.n_features_in_:
                raise ValueError(
                    f"input_features should have length equal to number of features "
                    f"({self.n_features_in_}), got {len(given)}"
                )
        prefix = type(self).__name__.lower()
        return np.asarray([f"{prefix}{i}" for i in range(n_out)], dtype=object)


class TransformerMixin:
    """``fit_transform`` and ``set_output`` (``"default"`` or ``"pandas"``,
    as scikit-learn's ``set_output`` wraps ``transform``)."""

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        for name in ("transform", "fit_transform"):
            method = cls.__dict__.get(name)
            if method is not None and not getattr(method, "_wrapped_output", False):
                setattr(cls, name, _wrap_output(method))

    def fit_transform(self, X: Any, y: Any = None, **fit_params: Any) -> Any:
        """``fit`` then ``transform`` on the same rows."""
        return self.fit(X, y, **fit_params).transform(X)  # type: ignore[attr-defined]

    def set_output(self: _Self, *, transform: str | None = None) -> _Self:
        """How ``transform`` and ``fit_transform`` return their columns:
        ``"default"`` (NumPy arrays), ``"pandas"`` (a DataFrame named by
        ``get_feature_names_out``, indexed as X), None unchanged. Returns
        self."""
        if transform is None:
            return self
        if transform not in ("default", "pandas"):
            raise ValueError(f"transform: {transform!r} is not 'default' or 'pandas'")
        self._sklearn_output_config = {"transform": transform}
        return self


def _wrap_output(method: Callable[..., Any]) -> Callable[..., Any]:
    @functools.wraps(method)
    def wrapped(self: Any, X: Any, *args: Any, **kwargs: Any) -> Any:
        out = method(self, X, *args, **kwargs)
        config = getattr(self, "_sklearn_output_config", {})
        if config.get("transform", "default") != "pandas":
            return out
        import pandas as pd

        index = getattr(X, "index", None)
        return pd.DataFrame(out, index=index, columns=self.get_feature_names_out())

    wrapped._wrapped_output = True  # type: ignore[attr-defined]
    return wrapped
