"""Input checks for the estimators: arrays in, with scikit-learn's rules and
wording (so its estimator checks and users' habits carry over), without
scikit-learn itself."""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
import numpy.typing as npt


def _feature_names(X: Any) -> npt.NDArray[np.object_] | None:
    """The column names of a DataFrame whose columns are all strings, else
    None (as scikit-learn reads them)."""
    columns = getattr(X, "columns", None)
    if columns is None or not hasattr(X, "iloc"):
        return None
    names = np.asarray(columns, dtype=object)
    kinds = {type(name) for name in names}
    if names.size and all(issubclass(kind, str) for kind in kinds):
        return names
    if names.size and any(issubclass(kind, str) for kind in kinds):
        raise TypeError(
            "Feature names are only supported if all input features have string names, "
            f"but your input has {sorted(kind.__name__ for kind in kinds)} as feature name "
            "/ column name types. Convert them to strings to use feature names."
        )
    return None


def _listed(names: list[Any]) -> str:
    text = ""
    for i, name in enumerate(names):
        if i >= 5:
            text += "- ...\n"
            break
        text += f"- {name}\n"
    return text


def _check_feature_names(estimator: Any, X: Any, reset: bool) -> None:
    names = _feature_names(X)
    if reset:
        if names is not None:
            estimator.feature_names_in_ = names
        elif hasattr(estimator, "feature_names_in_"):
            del estimator.feature_names_in_
        return
    fitted = getattr(estimator, "feature_names_in_", None)
    cls = type(estimator).__name__
    if fitted is None and names is None:
        return
    if fitted is None:
        warnings.warn(
            f"X has feature names, but {cls} was fitted without feature names",
            UserWarning,
            stacklevel=4,
        )
        return
    if names is None:
        warnings.warn(
            f"X does not have valid feature names, but {cls} was fitted with feature names",
            UserWarning,
            stacklevel=4,
        )
        return
    if len(fitted) == len(names) and np.all(fitted == names):
        return
    message = "The feature names should match those that were passed during fit.\n"
    unseen = sorted(set(names) - set(fitted))
    missing = sorted(set(fitted) - set(names))
    if unseen:
        message += "Feature names unseen at fit time:\n" + _listed(unseen)
    if missing:
        message += "Feature names seen at fit time, yet now missing:\n" + _listed(missing)
    if not unseen and not missing:
        message += "Feature names must be in the same order as they were in fit.\n"
    raise ValueError(message)


def check_rows(
    estimator: Any,
    X: Any,
    *,
    dtype: type[np.floating[Any]],
    reset: bool,
    min_samples: int = 1,
    name: str = "X",
) -> npt.NDArray[np.floating[Any]]:
    """`X` as a C-ordered 2-D array of `dtype` (float32 or float64), checked:
    numeric, real, finite, at least `min_samples` rows and one column; with
    `reset` its width (and DataFrame column names) become the estimator's
    `n_features_in_` (and `feature_names_in_`), else they must match them.
    Raises ValueError (TypeError for sparse matrices) naming what is wrong."""
    if hasattr(X, "toarray") and hasattr(X, "nnz"):
        raise TypeError(
            f"{name}: a sparse matrix; {type(estimator).__name__} needs a dense array "
            "(X.toarray())"
        )
    _check_feature_names(estimator, X, reset)
    array = np.asarray(X)
    if np.iscomplexobj(array):
        raise ValueError(f"Complex data not supported: {name} has dtype {array.dtype}")
    if array.dtype.kind not in "fiub":
        try:
            array = np.asarray(array, dtype=np.float64)
        except (TypeError, ValueError) as e:
            raise type(e)(f"{name}: dtype {array.dtype} is not numeric: {e}") from None
    if array.ndim != 2:
        raise ValueError(
            f"Expected a 2D array for {name}, got {array.ndim}D array instead (shape "
            f"{array.shape}). Reshape your data either using array.reshape(-1, 1) if your "
            "data has a single feature or array.reshape(1, -1) if it contains a single "
            "sample."
        )
    rows, columns = array.shape
    if rows < min_samples:
        raise ValueError(
            f"Found array with {rows} sample(s) (shape={array.shape}) while a minimum of "
            f"{min_samples} is required by {type(estimator).__name__}"
            + (" (a map is seeded with 2 samples)." if min_samples == 2 else ".")
        )
    if columns < 1:
        raise ValueError(
            f"Found array with 0 feature(s) (shape={array.shape}) while a minimum of 1 is "
            "required."
        )
    with np.errstate(over="ignore"):
        array = np.ascontiguousarray(array, dtype=dtype)
    finite = np.isfinite(array)
    if not finite.all():
        row, column = np.argwhere(~finite)[0]
        value = array[row, column]
        what = "NaN" if np.isnan(value) else f"infinity or a value too large for {dtype.__name__}"
        raise ValueError(f"Input {name} contains {what} (row {row}, column {column}).")
    if reset:
        estimator.n_features_in_ = columns
    elif columns != estimator.n_features_in_:
        raise ValueError(
            f"X has {columns} features, but {type(estimator).__name__} is expecting "
            f"{estimator.n_features_in_} features as input."
        )
    return array
