"""Let the bound C++ API take plain Python sequences wherever it takes Eigen vectors and matrices.

nanobind's Eigen casters accept arrays only; users write ``[0.01, inf, inf]``. Each public method and
property setter of the exported classes is wrapped once, at import, to turn numeric sequences into
float64 arrays. Anything else (a list of HalfSpace, say) passes through unchanged.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def _as_array(value: Any) -> Any:
    if isinstance(value, (list, tuple)):
        try:
            return np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            return value
    if isinstance(value, np.ndarray) and value.dtype != np.float64 and value.dtype.kind in "iuf":
        return value.astype(np.float64)
    return value


def _wrap(fn, name: str):
    def call(*args, **kwargs):
        return fn(*(_as_array(a) for a in args), **{k: _as_array(v) for k, v in kwargs.items()})

    call.__name__ = name
    call.__doc__ = getattr(fn, "__doc__", None)
    call.__wrapped__ = fn
    return call


def accept_sequences(*classes: type) -> None:
    for cls in classes:
        for name, attr in list(vars(cls).items()):
            if isinstance(attr, property):
                if attr.fset is not None:
                    setattr(cls, name, property(attr.fget, _wrap(attr.fset, name), attr.fdel, attr.__doc__))
            elif callable(attr) and (name == "__init__" or not name.startswith("_")):
                setattr(cls, name, _wrap(attr, name))
