"""``[simulation]``: the epoch, the span, the step and the random seed of a run."""

from __future__ import annotations

import datetime as _dt
import math
import re
from typing import Any

from pydantic import Field, field_validator, model_validator

from orbits.constants import SIDEREAL_DAY
from ssa.scenario._problems import problem
from ssa.scenario.fields import ScenarioModel
from ssa.scenario.limits import EPOCH_MAX, EPOCH_MIN, MAX_STEPS, MAX_TIME_NS, MIN_STEP_S


def parse_epoch(value: str):
    """ISO 8601 UTC text -> astropy ``Time`` (scale utc). Raises ValueError if unreadable."""
    from astropy.time import Time

    dt = epoch_datetime(value)
    if dt is None:  # e.g. a leap second, which datetime cannot hold
        return Time(value, format="isot", scale="utc")
    return Time(dt, scale="utc")


_EXPECTED = "expected an ISO 8601 UTC date-time such as \"2011-03-20T00:00:00\""


def epoch_datetime(value: str) -> _dt.datetime | None:
    """ISO 8601 UTC text -> naive UTC datetime; None for a leap second (23:59:60 at the end of
    a day that had one). ValueError if unreadable."""
    if not (value.isascii() and value.isprintable()):
        raise ValueError(f"{_EXPECTED} (the text holds a control or non-ASCII character)")
    try:
        dt = _dt.datetime.fromisoformat(value)
    except ValueError:
        if re.fullmatch(r"\d{4}-\d\d-\d\dT23:59:60(\.\d+)?Z?", value):
            _check_leap_second(value)
            return None
        raise ValueError(_EXPECTED) from None
    if dt.tzinfo is not None:
        dt = dt.astimezone(_dt.timezone.utc).replace(tzinfo=None)
    return dt


def _check_leap_second(value: str) -> None:
    """ValueError unless the day of ``value`` (``YYYY-MM-DDT23:59:60...``) ended with a leap
    second: UTC - TAI changed at the start of the next day (ERFA's table, no download)."""
    import erfa

    try:
        day = _dt.date.fromisoformat(value[:10])
    except ValueError:  # a date that does not exist
        raise ValueError(_EXPECTED) from None
    nxt = day + _dt.timedelta(days=1)
    changes = {(int(y), int(m)) for y, m, _ in erfa.leap_seconds.get()}
    if nxt.day != 1 or (nxt.year, nxt.month) not in changes:
        raise ValueError(f"{_EXPECTED}: {day.isoformat()} ended without a leap second, so it has no 23:59:60")


def check_epoch(value: str) -> _dt.datetime | None:
    """An epoch text a recording can time-stamp -> naive UTC datetime (None for a leap second).

    ValueError, whose message says what is expected, if the text is unreadable or falls outside
    1970-01-01 .. 2262-04-11T23:47:16.854775 UTC (log times are int64 nanoseconds since 1970).
    """
    dt = epoch_datetime(value)
    day = dt if dt is not None else _dt.datetime.fromisoformat(value[:10])  # a leap second's day
    if not EPOCH_MIN <= day < EPOCH_MAX:
        raise ValueError(f"expected an epoch from {EPOCH_MIN:%Y-%m-%d} to {EPOCH_MAX.isoformat()} UTC "
                         "(recording log times are nanoseconds since 1970 in a signed 64-bit integer)")
    return dt


class Simulation(ScenarioModel):
    """Time span, step and seed of a run."""

    epoch: str
    duration_s: float | None = Field(None, gt=0.0)
    duration_sidereal_days: float | None = Field(None, gt=0.0)
    step_s: float = Field(60.0, gt=0.0)
    seed: int = Field(0, ge=0)

    @field_validator("epoch", mode="before")
    @classmethod
    def _epoch_from_toml_datetime(cls, v: Any) -> Any:
        # TOML has native date-times (an unquoted epoch); keep the text form
        if isinstance(v, _dt.datetime):
            if v.tzinfo is not None:
                v = v.astimezone(_dt.timezone.utc).replace(tzinfo=None)
            return v.isoformat()
        if isinstance(v, _dt.date):
            return v.isoformat()
        return v

    @field_validator("epoch")
    @classmethod
    def _epoch_parses(cls, v: str) -> str:
        check_epoch(v)
        return v

    @model_validator(mode="after")
    def _durations(self) -> "Simulation":
        if (self.duration_s is None) == (self.duration_sidereal_days is None):
            given = "both" if self.duration_s is not None else "neither"
            raise problem("duration_s", f"give exactly one of duration_s and duration_sidereal_days ({given} given)")
        key = "duration_s" if self.duration_s is not None else "duration_sidereal_days"
        if not math.isfinite(self.duration):
            raise problem(key, f"the duration {self.duration!r} s is not a finite number of seconds",
                          getattr(self, key))
        if self.step_s < MIN_STEP_S:
            raise problem("step_s", f"expected a step of at least {MIN_STEP_S:g} s (recording log times are "
                          "integer nanoseconds)", self.step_s)
        if self.step_s > self.duration:
            raise problem("step_s", f"expected step_s <= the duration ({self.duration:.12g} s)", self.step_s)
        ratio = self.duration / self.step_s
        if not ratio < MAX_STEPS or self.n_steps > MAX_STEPS:
            raise problem(key, f"duration / step_s = {ratio:.4g} steps, more than the recording can number "
                          f"({MAX_STEPS} = 2^32 - 1 steps)", getattr(self, key))
        end_ns = self.epoch_unix_ns + math.ceil((self.n_steps - 1) * self.step_s * 1e9)
        if end_ns > MAX_TIME_NS:
            raise problem(key, f"the last step falls after {EPOCH_MAX.isoformat()} UTC (recording log times are "
                          "nanoseconds since 1970 in a signed 64-bit integer)", getattr(self, key))
        return self

    @property
    def duration(self) -> float:
        """Simulated span [s]."""
        if self.duration_s is not None:
            return self.duration_s
        return self.duration_sidereal_days * SIDEREAL_DAY

    @property
    def n_steps(self) -> int:
        """Number of steps t_k = k * step_s, k = 0..n_steps-1, covering [0, duration].

        The last step is the first at or after the end (same rule as ``ssa.sim.world.n_steps_for``).
        """
        return int(math.ceil(self.duration / self.step_s - 1e-9)) + 1

    @property
    def epoch_time(self):
        """The epoch as an astropy ``Time`` (scale utc)."""
        return parse_epoch(self.epoch)

    @property
    def epoch_unix_ns(self) -> int:
        """Unix time of the epoch [ns] (UTC, leap seconds not counted, as Unix time does); exact."""
        dt = epoch_datetime(self.epoch)
        if dt is None:  # a leap second: astropy knows where it is
            return int(round(self.epoch_time.to_value("unix", subfmt="decimal") * 10**9))
        delta = dt - _dt.datetime(1970, 1, 1)
        return (delta.days * 86400 + delta.seconds) * 10**9 + delta.microseconds * 1000
