"""The astropy edge: accept ``Quantity`` / ``TimeDelta`` where cheap, hand floats inward.

astropy is never imported here: a value with a ``to_value`` method is converted with
it, anything else is taken as already being in the kernel unit (km, s, rad).
"""

from __future__ import annotations

import numpy as np


def strip(x, unit: str, name: str) -> np.ndarray:
    """``x`` as a float64 array in ``unit`` ('km', 's', 'rad', 'km3 / s2', '' ...).

    An astropy ``Quantity`` (or ``TimeDelta``) is converted to ``unit``; a plain number or
    array is assumed to be in ``unit`` already. Raises ValueError naming ``name`` if the
    unit does not convert or the value is not numeric.
    """
    if hasattr(x, "to_value"):
        try:
            x = x.to_value(unit)
        except Exception as exc:  # astropy UnitConversionError, TypeError for Time, ...
            raise ValueError(f"{name} = {x!r} cannot be expressed in {unit or 'dimensionless'} units: {exc}") from None
    if isinstance(x, (str, bytes)) or np.asarray(x).dtype.kind in "USb":  # "0" and True are not numbers
        raise ValueError(f"{name} = {x!r} is not a number or an array of numbers")
    try:
        return np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {x!r} is not a number or an array of numbers") from None


def strip_scalar(x, unit: str, name: str) -> float:
    """Like :func:`strip` for a scalar parameter; ValueError if not a finite scalar."""
    arr = strip(x, unit, name)
    if arr.ndim != 0:
        raise ValueError(f"{name} must be a scalar, got an array of shape {arr.shape}")
    value = float(arr)
    if not np.isfinite(value):
        raise ValueError(f"{name} = {value} must be finite")
    return value
