"""``[[sensors]]``: space and ground sensors, their regions and likelihoods (5.18-5.22, 5.10).

The ``(3, 3)`` likelihood array a run uses is built by ``ssa.sim.factories.likelihood_matrix``;
validation checks the error model with ``sensors.likelihood`` itself.
"""

from __future__ import annotations

import math
import warnings
from typing import Annotated, Any, Literal, Union

from pydantic import AfterValidator, Field, model_validator

from orbits.constants import R_EARTH
from ssa.scenario._problems import problem
from ssa.scenario.fields import K, Deg, Km, ScenarioModel, StochasticMatrix, Unit
from ssa.scenario.limits import MAX_ID
from ssa.scenario.objects import Orbit
from ssa.scenario.tracking import Measurement


class Region(ScenarioModel):
    """A range-angle region (5.22): within range_km and within half_angle_deg of the local vertical."""

    range_km: Km = Field(gt=0.0)
    half_angle_deg: float = Field(gt=0.0, le=180.0)

    @property
    def half_angle(self) -> float:
        """[rad]"""
        return math.radians(self.half_angle_deg)


def _weights(v: Any) -> Any:
    """nu of the error model: 3 weights or a 3x3 matrix, numbers >= 0."""
    def number(x):
        return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) and x >= 0.0
    ok = isinstance(v, list) and len(v) == K and (
        all(number(x) for x in v)
        or all(isinstance(r, list) and len(r) == K and all(number(x) for x in r) for r in v))
    if not ok:
        raise ValueError("expected 3 weights or a 3x3 matrix of per-row weights, finite numbers >= 0")
    return v


class Likelihood(ScenarioModel):
    """A sensor's ternary likelihood: ``matrix[i][j] = P(Y = j | X = i)``, or the error model (5.10)."""

    matrix: StochasticMatrix | None = None
    beta_diag: Annotated[list[Unit], Field(min_length=K, max_length=K)] | None = None
    nu: Annotated[list, AfterValidator(_weights)] | None = None

    @model_validator(mode="after")
    def _form(self) -> "Likelihood":
        if self.matrix is not None:
            for key in ("beta_diag", "nu"):
                if getattr(self, key) is not None:
                    raise problem(key, "give either matrix or beta_diag (with optional nu), not both",
                                  getattr(self, key))
            return self
        if self.beta_diag is None:
            missing = "beta_diag" if self.nu is not None else "matrix"
            raise problem(missing, "missing: give matrix, or beta_diag with optional nu (error model 5.10)")
        from sensors.likelihood import LikelihoodWarning, likelihood_from_error_model  # numba: only when needed

        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", LikelihoodWarning)  # reported by Scenario.warnings
                likelihood_from_error_model(self.beta_diag, self.nu)
        except ValueError as exc:
            raise problem("nu", str(exc), self.nu) from None
        return self

    @property
    def zeros(self) -> list[tuple[int, int]]:
        """The (x, y) with P(Y = y | X = x) = 0 (matrix, or the error model's)."""
        if self.matrix is not None:
            m = self.matrix
        else:
            from sensors.likelihood import LikelihoodWarning, likelihood_from_error_model

            with warnings.catch_warnings():
                warnings.simplefilter("ignore", LikelihoodWarning)
                m = likelihood_from_error_model(self.beta_diag, self.nu)
        return [(i, j) for i in range(K) for j in range(K) if float(m[i][j]) == 0.0]

    @property
    def diagonal(self) -> list[float]:
        """P(Y = i | X = i) for i = 0, 1, 2 (the error model's beta_diag)."""
        if self.matrix is not None:
            return [float(self.matrix[i][i]) for i in range(K)]
        return [float(b) for b in self.beta_diag]


def _display_text(v: str) -> str:
    """A sensor name as figures and tables show it: visible text on one line."""
    if not v.strip():
        raise ValueError("expected a name with a visible character (or leave name out: the sensor is then "
                         "shown as <kind>-<id>)")
    bad = next((c for c in v if not c.isprintable()), None)
    if bad is not None:
        raise ValueError(f"expected a name on one line without control or invisible characters (tabs, line "
                         f"breaks, zero-width spaces); it holds U+{ord(bad):04X}")
    return v


class SensorBase(ScenarioModel):
    """What every sensor has: id, name, regions, likelihood and occlusion."""

    id: int = Field(ge=0, le=MAX_ID)
    name: Annotated[str, AfterValidator(_display_text)] | None = None
    field_of_regard: Region
    communication: Region | None = None
    likelihood: Likelihood
    occlusion: bool = True
    occulting_radius_km: Km = Field(R_EARTH, gt=0.0)
    measurement: Measurement | None = None  # range-bearing noise for [tracking]; None: the kind's defaults

    @property
    def display_name(self) -> str:
        return self.name if self.name else f"{self.kind}-{self.id}"

    @property
    def measurement_sigmas(self) -> tuple[float, float]:
        """(range sigma [km], inf = angles only; bearing sigma [rad]) of its range-bearing measurements."""
        return (self.measurement or Measurement()).sigmas(self.kind)

    @property
    def comm_region(self) -> Region:
        """Communication region; the field of regard when not given (the seed's Gamma^c = Gamma)."""
        return self.communication if self.communication is not None else self.field_of_regard

    @property
    def occulting_radius(self) -> float:
        """Radius of the disc blocking the field of regard [km]; NaN with occlusion off."""
        return self.occulting_radius_km if self.occlusion else float("nan")


class SpaceSensor(SensorBase, Orbit):
    """An orbiting sensor (5.19); half angles up to 180 deg (it can re-orient freely)."""

    kind: Literal["space"]


class GroundSensor(SensorBase):
    """A sensor fixed on the Earth (5.18); half angles up to 90 deg (the local horizon).

    Placed by ``longitude_deg`` or by ``site``, the name of a ground site of
    ``data/sites.toml`` (``ssa.catalog.sites``), exactly one of the two; with a site,
    ``altitude_km`` defaults to the site's altitude.
    """

    kind: Literal["ground"]
    longitude_deg: Deg | None = None
    site: str | None = None
    altitude_km: Km = Field(0.0, ge=0.0)

    @model_validator(mode="after")
    def _place(self) -> "GroundSensor":
        if self.site is None and self.longitude_deg is None:
            raise problem("longitude_deg", "missing: give longitude_deg (Earth-fixed) or site (a named ground site, "
                          "docs/catalog.md)")
        if self.site is not None and self.longitude_deg is not None:
            raise problem("site", f"give either longitude_deg or site, not both (also got longitude_deg = "
                          f"{self.longitude_deg!r})", self.site)
        if self.site is not None:
            from ssa.scenario.catalogs import site_problem  # ssa.catalog: only when a site is named

            found, error = site_problem(self.site)
            if error is not None:
                raise error
            if "altitude_km" not in self.model_fields_set:
                self.__dict__["altitude_km"] = found.altitude_km  # frozen model: set once, while validating
        return self

    @model_validator(mode="after")
    def _horizon(self) -> "GroundSensor":
        for key in ("field_of_regard", "communication"):
            region = getattr(self, key)
            if region is not None and region.half_angle_deg > 90.0:
                raise problem((key, "half_angle_deg"), "expected a half angle <= 90 deg for a ground sensor "
                              "(limited by the local horizon)", region.half_angle_deg)
        return self

    @property
    def site_info(self):
        """The ``ssa.catalog.Site`` of ``site`` (None when placed by ``longitude_deg``)."""
        if self.site is None:
            return None
        from ssa.catalog.sites import site

        return site(self.site)

    @property
    def east_longitude_deg(self) -> float:
        """Earth-fixed longitude [deg]: ``longitude_deg``, or the site's."""
        return self.longitude_deg if self.longitude_deg is not None else self.site_info.longitude_deg

    @property
    def longitude(self) -> float:
        """Earth-fixed longitude [rad]."""
        return math.radians(self.east_longitude_deg)


Sensor = Annotated[Union[SpaceSensor, GroundSensor], Field(discriminator="kind")]
