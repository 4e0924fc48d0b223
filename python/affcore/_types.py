"""The type aliases the package's annotations share."""

from __future__ import annotations

from os import PathLike
from typing import Any, Union

import numpy as np
import numpy.typing as npt

#: A path as the functions take one.
StrPath = Union[str, "PathLike[str]"]
#: A float array as the networks return them (float64, or float32 for an
#: "f32" network).
FloatArray = npt.NDArray[np.floating[Any]]
#: Neuron indices.
IndexArray = npt.NDArray[np.int64]
#: What ``random_state`` takes.
RandomState = Union[int, np.random.RandomState, np.random.Generator, None]
