"""Which catalog objects a scenario takes, and which class label each one gets.

Regimes, from the element set's mean motion n (the TLE / OMM ``MEAN_MOTION``, Kozai
mean, rev/day; period P = 1440 / n minutes) and eccentricity e, tested in this order:

==========  ==========================================================================
``heo``     e >= 0.25 (highly eccentric: Molniya, GTO, ...), or P > 1600 min (above
            the GEO band), or a GEO-band period with 0.1 <= e < 0.25
``leo``     P < 128 min (about 2,000 km altitude for a circular orbit)
``geo``     1300 <= P <= 1600 min and e < 0.1: the geosynchronous band (one sidereal
            day is 1436.07 min), drifting and graveyard objects included
``meo``     everything else: 128 <= P < 1300 min, e < 0.25 (GNSS, Molniya-free MEO)
==========  ==========================================================================

The class rule gives each object label F (1) or G (2), the codes of the scenario schema
and the recordings (``docs/design.md``: states 0 empty, 1 class F, 2 class G): the first
name pattern that matches decides, else the default. Patterns are Python regular
expressions searched in the name, case-insensitively, so a plain word such as ``DEB``
or ``R/B`` matches anywhere in ``COSMOS 1024 DEB`` or ``SL-6 R/B(2)``.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

import numpy as np

from ssa.core.labels import LABEL_CODES

REGIMES = ("leo", "meo", "geo", "heo")
#: regime thresholds (see the module docstring)
HEO_MIN_ECCENTRICITY = 0.25
LEO_MAX_PERIOD_MIN = 128.0
GEO_PERIOD_RANGE_MIN = (1300.0, 1600.0)
GEO_MAX_ECCENTRICITY = 0.1
#: label codes, as in the scenario schema (1 = F, 2 = G)
#: the default class rule: debris and rocket bodies are F, everything else G
DEFAULT_LABEL_PATTERNS = (("DEB", "F"), ("R/B", "F"))


def regime_of(mean_motion_rev_per_day, eccentricity) -> np.ndarray:
    """Regime names (``"leo"``, ``"meo"``, ``"geo"``, ``"heo"``) of (N,) mean motions [rev/day] and eccentricities."""
    n = np.asarray(mean_motion_rev_per_day, dtype=float)
    e = np.asarray(eccentricity, dtype=float)
    with np.errstate(divide="ignore"):
        period = 1440.0 / n
    lo, hi = GEO_PERIOD_RANGE_MIN
    out = np.full(np.broadcast(n, e).shape, "meo", dtype="<U3")
    out[period < LEO_MAX_PERIOD_MIN] = "leo"
    out[(period >= lo) & (period <= hi) & (e < GEO_MAX_ECCENTRICITY)] = "geo"
    out[(e >= HEO_MIN_ECCENTRICITY) | (period > hi)
        | ((period >= lo) & (period <= hi) & (e >= GEO_MAX_ECCENTRICITY))] = "heo"
    return out


def _regex(pattern: str, what: str) -> re.Pattern:
    try:
        return re.compile(pattern, re.IGNORECASE)
    except re.error as exc:
        raise ValueError(f"{what} = {pattern!r}: not a valid regular expression ({exc})") from None


def label_code(label) -> int:
    """1 for "F" (or 1), 2 for "G" (or 2); ValueError naming the value otherwise."""
    if isinstance(label, str) and label.upper() in LABEL_CODES:
        return LABEL_CODES[label.upper()]
    if isinstance(label, (int, np.integer)) and not isinstance(label, bool) and int(label) in (1, 2):
        return int(label)
    raise ValueError(f"label = {label!r}: expected \"F\" or \"G\" (1 or 2)")


@dataclass(frozen=True)
class CatalogFilter:
    """Which objects to take: all conditions must hold (an empty condition always holds).

    regimes : regime names (see the module docstring); empty = every regime
    max_inclination_deg : keep objects with inclination <= this [deg] (the element set's
        mean inclination); None = no limit
    name : regular expression searched (case-insensitive) in the object name
    norad_ids : keep only these catalog numbers; empty = all
    """

    regimes: tuple[str, ...] = ()
    max_inclination_deg: float | None = None
    name: str | None = None
    norad_ids: tuple[int, ...] = ()

    def __post_init__(self):
        regimes = (self.regimes,) if isinstance(self.regimes, str) else tuple(self.regimes)
        regimes = tuple(r.lower() for r in regimes)
        bad = [r for r in regimes if r not in REGIMES]
        if bad:
            raise ValueError(f"regime = {bad[0]!r}: expected one of {', '.join(REGIMES)}")
        object.__setattr__(self, "regimes", regimes)
        if self.max_inclination_deg is not None:
            v = float(self.max_inclination_deg)
            if not (math.isfinite(v) and 0.0 <= v <= 180.0):
                raise ValueError(f"max_inclination_deg = {self.max_inclination_deg!r}: expected 0..180 deg")
        if self.name is not None:
            _regex(self.name, "name")
        ids = tuple(int(i) for i in self.norad_ids)
        bad_ids = [i for i in ids if not 0 <= i <= 2**31 - 1]
        if bad_ids:
            raise ValueError(f"norad_ids = {bad_ids[0]}: expected a catalog number 0 .. {2**31 - 1}")
        object.__setattr__(self, "norad_ids", ids)

    def mask(self, names, regimes, inclination_deg, norad_ids) -> np.ndarray:
        """(N,) bool: which of N objects pass."""
        keep = np.ones(len(norad_ids), dtype=bool)
        if self.regimes:
            keep &= np.isin(np.asarray(regimes), self.regimes)
        if self.max_inclination_deg is not None:
            keep &= np.asarray(inclination_deg, dtype=float) <= self.max_inclination_deg
        if self.name is not None:
            rx = _regex(self.name, "name")
            keep &= np.array([bool(rx.search(n)) for n in names], dtype=bool)
        if self.norad_ids:
            keep &= np.isin(np.asarray(norad_ids, dtype=np.int64), np.array(self.norad_ids, dtype=np.int64))
        return keep


@dataclass(frozen=True)
class ClassRule:
    """Label per object: the first ``(pattern, label)`` whose pattern is found in the name, else ``default``."""

    default: str = "G"
    patterns: tuple[tuple[str, str], ...] = field(default=DEFAULT_LABEL_PATTERNS)

    def __post_init__(self):
        label_code(self.default)
        pats = tuple((str(p), lab) for p, lab in (self.patterns.items() if isinstance(self.patterns, dict)
                                                   else self.patterns))
        for p, lab in pats:
            _regex(p, "label pattern")
            label_code(lab)
        object.__setattr__(self, "patterns", pats)

    def labels(self, names) -> np.ndarray:
        """(N,) int64 label codes (1 = F, 2 = G) of N names."""
        compiled = [(_regex(p, "label pattern"), label_code(lab)) for p, lab in self.patterns]
        default = label_code(self.default)
        out = np.empty(len(names), dtype=np.int64)
        for k, n in enumerate(names):
            out[k] = next((code for rx, code in compiled if rx.search(n)), default)
        return out
