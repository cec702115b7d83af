"""Parameter validation shared by the orbit and site constructors."""

from __future__ import annotations

import numpy as np


def fmt(x) -> str:
    """A value for an error message: 1.5, nan, [7000.0, 0.0] (no numpy reprs)."""
    x = np.asarray(x)
    return repr(x.item()) if x.ndim == 0 else repr(x.tolist())


def fail(name: str, values: np.ndarray, mask, expected: str, unit: str = "") -> None:
    """Raise ValueError for the first index where ``mask`` is True (if any).

    The message names ``name`` (with the index when there are several entries), the
    value with its unit, what was expected, and how many other entries fail too.
    """
    if not np.any(mask):
        return
    idx = np.flatnonzero(mask)
    i = idx[0]
    where = f"{name}[{i}]" if values.shape[0] > 1 else name
    more = f" ({idx.size - 1} more entries fail the same check)" if idx.size > 1 else ""
    raise ValueError(f"{where} = {fmt(values[i])}{unit}: expected {expected}{more}")


def as_1d(values: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Broadcast named parameters to a common 1-D shape (scalars -> length 1), copied."""
    shapes = ", ".join(f"{k} {np.shape(v)}" for k, v in values.items())
    try:
        arrays = np.broadcast_arrays(*values.values())
    except ValueError:
        raise ValueError(f"parameters have mismatched shapes: {shapes}; expected equal lengths or scalars") from None
    if arrays and arrays[0].ndim > 1:
        raise ValueError(f"parameters must be scalars or 1-D arrays, got shapes {shapes}")
    return {k: np.atleast_1d(np.array(v, dtype=float)) for k, v in zip(values, arrays)}
