"""What the estimators take from scikit-learn when it is not installed:
``get_params`` / ``set_params`` read from ``__init__``'s signature, a
``repr`` of the parameters that differ from their defaults,
``fit_transform``, and the not-fitted error (a ValueError and an
AttributeError, as scikit-learn's)."""

import inspect


class NotFittedError(ValueError, AttributeError):
    """An estimator used before ``fit`` or ``partial_fit``."""


class BaseEstimator:
    """Parameters as scikit-learn's estimators keep them."""

    @classmethod
    def _get_param_names(cls):
        signature = inspect.signature(cls.__init__)
        return sorted(
            p.name
            for p in signature.parameters.values()
            if p.name != "self" and p.kind != p.VAR_KEYWORD
        )

    def get_params(self, deep=True):
        """The estimator's parameters, by name."""
        return {name: getattr(self, name) for name in self._get_param_names()}

    def set_params(self, **params):
        """Sets parameters by name; returns self."""
        valid = self._get_param_names()
        for name, value in params.items():
            if name not in valid:
                raise ValueError(
                    f"Invalid parameter {name!r} for estimator {self!r}. Valid parameters "
                    f"are: {valid!r}."
                )
            setattr(self, name, value)
        return self

    def __repr__(self):
        defaults = {
            p.name: p.default for p in inspect.signature(type(self).__init__).parameters.values()
        }
        changed = [
            f"{name}={value!r}"
            for name, value in self.get_params().items()
            if defaults.get(name, inspect.Parameter.empty) != value
        ]
        return f"{type(self).__name__}({', '.join(changed)})"


class TransformerMixin:
    """``fit_transform``."""

    def fit_transform(self, X, y=None, **fit_params):
        """``fit`` then ``transform`` on the same rows."""
        return self.fit(X, y, **fit_params).transform(X)
