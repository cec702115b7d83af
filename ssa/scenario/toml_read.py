"""TOML reading for scenarios, ``--set`` and sweep values: a number written out of float64's
range is an error, not a silent inf or 0 (``1e400`` would otherwise read as ``inf``, which
some keys take as a meaning of its own, e.g. an angles-only sensor)."""

from __future__ import annotations

import math
import tomllib
from typing import Any

__all__ = ["NumberRangeError", "line_of", "read_toml", "read_toml_value", "toml_float"]


class NumberRangeError(ValueError):
    """A number literal outside float64's range; ``literal`` is the text as written."""

    def __init__(self, message: str, literal: str):
        super().__init__(message)
        self.literal = literal


def line_of(text: str, literal: str) -> int | None:
    """The 1-based line of ``text`` where ``literal`` first appears as a word, or None."""
    import re

    pattern = re.compile(r"(?<![\w.+-])" + re.escape(literal) + r"(?![\w.])")
    for n, line in enumerate(text.splitlines(), 1):
        if pattern.search(line.split("#")[0]):
            return n
    return None


def toml_float(text: str) -> float:
    """A TOML float literal as a float; NumberRangeError for a finite literal that overflows
    to +-inf or a non-zero one that underflows to 0 (``inf``, ``nan`` and ``0.0`` are kept)."""
    x = float(text.replace("_", ""))
    mantissa = text.lower().split("e")[0]
    if math.isinf(x) and "inf" not in text:
        raise NumberRangeError(f"the number {text} is beyond float64's range (about 1.8e308); "
                               "write inf for an infinite value", text)
    if x == 0.0 and any(c in "123456789" for c in mantissa):
        raise NumberRangeError(f"the number {text} is too small for a float64 (below about 4.9e-324); "
                               "write 0.0 for zero", text)
    return x


def read_toml(text: str) -> dict:
    """``tomllib.loads`` with :func:`toml_float`: TOMLDecodeError for bad syntax, ValueError
    naming the number for one out of range."""
    return tomllib.loads(text, parse_float=toml_float)


def read_toml_value(text: str) -> Any:
    """One TOML value (``text`` as the right-hand side of ``v = ...``); errors as :func:`read_toml`."""
    return read_toml(f"v = {text}")["v"]
