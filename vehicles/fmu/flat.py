"""Vehicle parameter dataclasses as flat FMI parameters, and back (exact: float64 both ways)."""

from __future__ import annotations

import dataclasses

import numpy as np


def flat_params(params, prefix: str = "") -> dict[str, float | int]:
    """Scalar FMI parameters of a params dataclass: floats, ints, arrays flattened (``name_i``).

    Strings and booleans are left out (not FMI parameters of the vehicle FMUs).
    """
    out: dict[str, float | int] = {}
    for f in dataclasses.fields(params):
        value = getattr(params, f.name)
        if isinstance(value, (bool, str)):
            continue
        if isinstance(value, np.ndarray):
            for i, v in enumerate(value.ravel().tolist()):
                out[f"{prefix}{f.name}_{i}"] = float(v)
        elif isinstance(value, int):
            out[f"{prefix}{f.name}"] = int(value)
        else:
            out[f"{prefix}{f.name}"] = float(value)
    return out


def with_flat(params, flat: dict[str, float | int], prefix: str = ""):
    """``params`` with the values of :func:`flat_params` (under ``prefix``) put back."""
    changes = {}
    for f in dataclasses.fields(params):
        value = getattr(params, f.name)
        if isinstance(value, np.ndarray):
            changes[f.name] = np.array([flat[f"{prefix}{f.name}_{i}"] for i in range(value.size)],
                                       dtype=float).reshape(value.shape)
        elif f"{prefix}{f.name}" in flat:
            changes[f.name] = flat[f"{prefix}{f.name}"]
    return dataclasses.replace(params, **changes)
