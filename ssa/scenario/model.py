"""The scenario: the top-level model of a scenario TOML file, its cross-checks and warnings.

Fields keep the file's units (degrees ``*_deg``, kilometres ``*_km``, seconds ``*_s``);
properties give the simulator radians, km and s. The tables are in ``simulation``,
``domain`` (with the prior), ``decision`` (with belief and recording), ``objects`` and
``sensor_specs``; what a run and its recording can hold is in ``limits``. Physical checks
live in validators on the model they concern and raise
:class:`~ssa.scenario._problems.FieldProblem` naming the sub-field, so the error shows
the full path (see ``docs/scenario.md``). Runtime arrays and objects (the grid, the
prior array, likelihood matrices, objects at the epoch) are built by ``ssa.sim.factories``.
"""

from __future__ import annotations

import re
import warnings
from collections.abc import Mapping
from typing import Any

from pydantic import Field, PrivateAttr, ValidationError, field_validator, model_validator

from ssa.scenario._problems import (
    NO_VALUE,
    FieldProblem,
    Problem,
    ScenarioError,
    ScenarioWarning,
    format_path,
    problems_from_validation_error,
)
from ssa.scenario.catalogs import BASE_DIR, CatalogSpec, base_dir_of, id_clashes, load_catalogs
from ssa.scenario.decision import Belief, Decision, Recording
from ssa.scenario.tracking import Tracking
from ssa.scenario.domain import Domain, Prior
from ssa.scenario.fields import ScenarioModel
from ssa.scenario.limits import MAX_NESTING, MAX_RUN_BYTES, format_bytes, run_memory_estimate, too_deep
from ssa.scenario.objects import ObjectSpec, Population
from ssa.scenario.overrides import apply_overrides, parse_path
from ssa.scenario.sensor_specs import Sensor
from ssa.scenario.simulation import Simulation

_FIRST_KEYS = ("id", "name", "description", "kind", "label")


def _tidy(value: Any) -> Any:
    """Dumped data for writing: identifying keys first, empty lists dropped (they are the defaults)."""
    if isinstance(value, dict):
        keys = [k for k in _FIRST_KEYS if k in value] + [k for k in value if k not in _FIRST_KEYS]
        return {k: _tidy(value[k]) for k in keys if value[k] != []}
    if isinstance(value, list):
        return [_tidy(v) for v in value]
    return value


_NAME_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")


# --- the scenario -----------------------------------------------------------------------------


#: [tracking] keys that act with tracking off too (a budget of search looks)
_TRACKING_OFF_KEYS = ("enabled", "looks_per_step", "allocation")


class Scenario(ScenarioModel):
    """A validated scenario. Build it with ``load_scenario`` / ``parse_scenario``.

    Equality compares the configuration only, not where it came from. ``source`` is
    the file path or ``builtin:<name>``; ``source_text`` the TOML text as read (for a
    recording's metadata); ``overrides`` the dotted-path overrides applied since
    (see :func:`ssa.scenario.scenario_with`); :meth:`to_toml` renders the effective
    configuration.
    """

    name: str
    description: str = ""
    simulation: Simulation
    domain: Domain
    prior: Prior = Field(default_factory=Prior)
    decision: Decision = Field(default_factory=Decision)
    belief: Belief = Field(default_factory=Belief)
    recording: Recording = Field(default_factory=Recording)
    tracking: Tracking | None = None  # None: no [tracking] table, the seed's system
    objects: list[ObjectSpec] = []
    populations: list[Population] = []
    catalogs: list[CatalogSpec] = []
    sensors: list[Sensor] = Field(min_length=1)

    _source: str = PrivateAttr("<string>")
    _source_text: str | None = PrivateAttr(None)
    _overrides: dict = PrivateAttr(default_factory=dict)
    _catalog_objects: tuple = PrivateAttr(())
    _catalog_warnings: tuple = PrivateAttr(())

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Scenario):
            return NotImplemented
        return self.model_dump() == other.model_dump()

    __hash__ = None  # mutable-looking lists inside; compare, don't hash

    @property
    def tracking_config(self) -> Tracking:
        """The ``[tracking]`` table, or its defaults (tracking off, unlimited looks) when absent."""
        return self.tracking if self.tracking is not None else Tracking()

    @property
    def source(self) -> str:
        """Where the scenario came from: a file path, ``builtin:<name>`` or ``<string>``."""
        return self._source

    @property
    def source_text(self) -> str | None:
        """The TOML text as read (before any override), or None if built from a dict."""
        return self._source_text

    @property
    def overrides(self) -> dict:
        """Dotted-path overrides applied after reading (``{}`` if none)."""
        return dict(self._overrides)

    def with_overrides(self, duration_s: float | None = None, step_s: float | None = None,
                       seed: int | None = None) -> "Scenario":
        """A re-validated copy with simulation.duration_s / step_s / seed replaced (None: keep)."""
        return scenario_with(self, simulation_overrides(duration_s, step_s, seed))

    def to_toml(self) -> str:
        """The effective configuration as TOML text (parses back to an equal scenario)."""
        import tomli_w

        source = " ".join(self.source.splitlines())  # a comment ends at a line break
        return f"# scenario {self.name} (from {source})\n" + tomli_w.dumps(_tidy(self.model_dump(exclude_none=True)))

    @field_validator("name")
    @classmethod
    def _name(cls, v: str) -> str:
        if not _NAME_RE.fullmatch(v):
            raise ValueError("expected letters, digits, '.', '_' or '-', starting with a letter or digit "
                             "(the name is the default recording file name)")
        return v

    @model_validator(mode="after")
    def _cross_checks(self):
        found: list[tuple[tuple, str, Any]] = []
        # sensor ids
        seen: dict[int, int] = {}
        for i, s in enumerate(self.sensors):
            if s.id in seen:
                found.append((("sensors", i, "id"), f"duplicate sensor id (also sensors[{seen[s.id]}].id)", s.id))
            else:
                seen[s.id] = i
        # object ids, explicit and population ranges
        owners: dict[int, str] = {}
        for i, o in enumerate(self.objects):
            if o.id in owners:
                found.append((("objects", i, "id"), f"duplicate object id (also {owners[o.id]})", o.id))
            else:
                owners[o.id] = f"objects[{i}].id"
        spans: list[tuple[int, int, str]] = []
        for p, pop in enumerate(self.populations):
            if pop.count == 0:
                continue
            lo, hi = pop.id_start, pop.id_start + pop.count - 1
            clash = [k for k in owners if lo <= k <= hi]
            if clash:
                found.append((("populations", p, "id_start"), f"ids {lo}..{hi} include object id {min(clash)} "
                              f"({owners[min(clash)]})", pop.id_start))
                continue
            other = next((s for s in spans if s[0] <= hi and lo <= s[1]), None)
            if other is not None:
                found.append((("populations", p, "id_start"), f"ids {lo}..{hi} overlap ids {other[0]}..{other[1]} "
                              f"of {other[2]}", pop.id_start))
                continue
            spans.append((lo, hi, f"populations[{p}]"))
        # prior overrides
        n = self.domain.n_cells
        where: dict[int, int] = {}
        for k, ov in enumerate(self.prior.override):
            for c_i, c in enumerate(ov.cells):
                if c >= n:
                    found.append((("prior", "override", k, "cells", c_i), f"no such cell: the grid has cells "
                                  f"0..{n - 1}", c))
                elif c in where:
                    found.append((("prior", "override", k, "cells", c_i), f"cell {c} is also set by "
                                  f"prior.override[{where[c]}]", c))
                else:
                    where[c] = k
        if found:
            raise FieldProblem(*found)
        return self

    @model_validator(mode="after")
    def _catalogs(self):
        if not self.catalogs:
            return self
        sim = self.simulation  # every source read and projected at the epoch (ssa.scenario.catalogs)
        parts, messages = load_catalogs(self.catalogs, sim.epoch_time, sim.epoch_unix_ns)
        owners = {o.id: f"objects[{i}].id" for i, o in enumerate(self.objects)}
        spans = [(p.id_start, p.id_start + p.count - 1, f"populations[{k}]")
                 for k, p in enumerate(self.populations) if p.count]
        found = id_clashes(parts, owners, spans)
        if found:
            raise FieldProblem(*found)
        self._catalog_objects, self._catalog_warnings = parts, messages
        return self

    @model_validator(mode="after")
    def _advection_step(self):
        if self.belief.transition != "keplerian-advection":
            return self
        from ssa.core.grid import PolarGrid
        from ssa.core.transition import radial_exchange

        try:  # the step the transition model accepts (ssa.core.transition), checked before any run
            radial_exchange(PolarGrid(self.domain.edges, self.domain.n_sectors), self.simulation.step_s,
                            self.belief.params["e_max"])
        except ValueError as exc:
            raise FieldProblem((("simulation", "step_s"), str(exc), self.simulation.step_s)) from None
        return self

    @model_validator(mode="after")
    def _fits_in_memory(self):
        sim = self.simulation
        parts = run_memory_estimate(sim.n_steps, self.n_cells, len(self.sensors), self.n_objects)
        total = sum(parts.values())
        if total <= MAX_RUN_BYTES:
            return self
        biggest = max(parts, key=parts.get)
        where = {
            "belief maps": ("sensors",) if len(self.sensors) > self.n_cells else ("domain",),
            "sensor links": ("sensors",),
            "steps": ("simulation", "duration_s" if sim.duration_s is not None else "duration_sidereal_days"),
            "objects": ("populations",) if self.populations else ("catalogs",) if self.catalogs else ("objects",),
        }[biggest]
        counts = (f"{sim.n_steps} steps, {self.n_cells} cells, {len(self.sensors)} sensors, "
                  f"{self.n_objects} objects")
        detail = ", ".join(f"{k} {format_bytes(v)}" for k, v in sorted(parts.items(), key=lambda kv: -kv[1]))
        raise FieldProblem((where, f"the run would need about {format_bytes(total)} of memory ({counts}: {detail}), "
                            f"more than the limit {format_bytes(MAX_RUN_BYTES)} (docs/scenario.md, \"Limits\")",
                            NO_VALUE))

    # --- conveniences for the simulator --------------------------------------------------

    @property
    def n_cells(self) -> int:
        return self.domain.n_cells

    @property
    def n_steps(self) -> int:
        return self.simulation.n_steps

    @property
    def n_objects(self) -> int:
        """Explicit objects plus population counts plus catalog objects."""
        return len(self.objects) + sum(p.count for p in self.populations) + self.n_catalog_objects

    @property
    def catalog_objects(self) -> tuple:
        """The ``ssa.catalog.CatalogObjects`` of each ``[[catalogs]]`` source, projected at the epoch
        when the scenario was validated (empty tuple without catalogs)."""
        return self._catalog_objects

    @property
    def n_catalog_objects(self) -> int:
        return sum(len(p) for p in self._catalog_objects)

    @property
    def warnings(self) -> list[str]:
        """Questionable but valid settings, one message each (empty when there are none)."""
        out = []
        for i, s in enumerate(self.sensors):
            diag = s.likelihood.diagonal
            weak = [j for j, d in enumerate(diag) if d <= 0.5]
            if weak:
                out.append(f"sensors[{i}].likelihood: P(Y = i | X = i) <= 0.5 for state(s) {weak} "
                           f"(diagonal {diag}); the seed assumes a 'good' sensor with "
                           f"beta_ii > 0.5 (5.3.1) and fusion convergence needs it (2.4.5)")
            zeros = s.likelihood.zeros
            if zeros:
                out.append(f"sensors[{i}].likelihood: P(Y = y | X = x) = 0 for (x, y) in {zeros}: one observation "
                           "rules a state out of a cell for good, and if the cell's truth is in that state later (an "
                           "object moving in or out, or a prior of 0 for its true state) an observation contradicts "
                           "every state left and the run stops with an error; entries > 0 avoid it")
        first_named: dict[str, int] = {}
        for i, s in enumerate(self.sensors):
            if s.name is not None and first_named.setdefault(s.name, i) != i:
                out.append(f"sensors[{i}].name: {s.name!r} also names sensors[{first_named[s.name]}]; figures and "
                           "tables tell them apart only by id")
        r_min, r_max = self.domain.r_min, self.domain.r_max
        for i, o in enumerate(self.objects):
            if o.apogee_km > r_max or o.perigee_km < r_min:
                out.append(f"objects[{i}]: orbit radius {o.perigee_km:.10g}..{o.apogee_km:.10g} km leaves the "
                           f"grid ({r_min:.10g}..{r_max:.10g} km); it is in no cell part of the time")
        for p, pop in enumerate(self.populations):
            if pop.count and (pop.a_km[1] * (1.0 + pop.e[1]) > r_max or pop.a_km[0] * (1.0 - pop.e[1]) < r_min):
                out.append(f"populations[{p}]: some orbits may leave the grid ({r_min:.10g}..{r_max:.10g} km)")
        if self.decision.policy == "fixed-sample":
            for key in ("completion_entropy", "j_scope"):
                if getattr(self.decision, key) is not None:
                    out.append(f"decision.{key}: set, but decision.policy is 'fixed-sample' (it acts on the "
                               "sequential rule only): no effect")
        out.extend(self._tracking_warnings())
        out.extend(self._catalog_warnings)
        for i, objs in enumerate(self._catalog_objects):
            outside = [int(n) for n, a, e in zip(objs.ids, objs.a_km, objs.e)
                       if a * (1.0 + e) > r_max or a * (1.0 - e) < r_min]
            if outside:
                out.append(f"catalogs[{i}]: {len(outside)} object(s) with orbits leaving the grid "
                           f"({r_min:.10g}..{r_max:.10g} km), e.g. {', '.join(map(str, outside[:5]))}; they are "
                           "in no cell part of the time")
        return out

    def _tracking_warnings(self) -> list[str]:
        """Tracking settings that change nothing: tracker keys with tracking off, a sensor's
        ``measurement`` with tracking off, an allocation without a budget."""
        tr, out = self.tracking_config, []
        fields = type(tr).model_fields
        changed = [k for k in fields if k not in _TRACKING_OFF_KEYS and getattr(tr, k) != fields[k].default]
        if not tr.enabled and changed:
            out.append(f"tracking.{', tracking.'.join(changed)}: set, but tracking is off (tracking.enabled = "
                       "false): no effect")
        if not tr.enabled:
            out += [f"sensors[{i}].measurement: set, but tracking is off (tracking.enabled = false): no effect"
                    for i, s in enumerate(self.sensors) if s.measurement is not None]
        if tr.looks_per_step is None and tr.allocation != fields["allocation"].default:
            out.append(f"tracking.allocation: {tr.allocation!r}, but there is no budget (tracking.looks_per_step "
                       "unset: every wanted look is taken): no effect")
        return out


def validate_data(data: dict[str, Any], source: str = "<dict>", context: str = "") -> Scenario:
    """Validate already-parsed TOML data (a dict) into a :class:`Scenario` (no source text)."""
    deep = too_deep(data)
    if deep is not None:
        while len(deep) > 1 and isinstance(deep[-1], int):  # name the field, not the innermost item
            deep = deep[:-1]
        shown = format_path(deep[:6]) + (" (and below)" if len(deep) > 6 else "")
        raise ScenarioError(f"invalid scenario {source}{context} (1 problem)", [Problem(
            shown, f"arrays or tables nested more than {MAX_NESTING} deep (a scenario needs at most 5)")])
    try:
        scenario = Scenario.model_validate(data, context={BASE_DIR: base_dir_of(source)})
    except ValidationError as exc:
        problems = problems_from_validation_error(Scenario, exc)
        n = len(problems)
        raise ScenarioError(f"invalid scenario {source}{context} ({n} problem{'s' if n != 1 else ''})",
                            problems) from None
    scenario._source = source
    return scenario


def as_toml(value) -> str:
    """``value`` as one line of TOML, as a user writes it after ``--set KEY=`` (true, "text",
    [1, 2]); anything TOML cannot hold as its repr."""
    import tomli_w

    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(as_toml(v) for v in value) + "]"
    if isinstance(value, dict):  # an inline table, {a = 1, b = "x"} ({} when empty)
        return "{" + ", ".join(f"{_toml_key(k)} = {as_toml(v)}" for k, v in value.items()) + "}"
    try:
        return tomli_w.dumps({"v": value}).split("=", 1)[1].strip()
    except (TypeError, ValueError):
        return repr(value)


def _toml_key(key) -> str:
    """A TOML key as written: bare when it can be (A-Z a-z 0-9 _ -), else quoted."""
    key = str(key)
    return key if key and re.fullmatch(r"[A-Za-z0-9_-]+", key) else as_toml(key)


def simulation_overrides(duration_s: float | None = None, step_s: float | None = None,
                         seed: int | None = None) -> dict:
    """The dotted-path overrides of simulation.duration_s [s] / step_s [s] / seed (None: not given)."""
    values = {"simulation.duration_s": duration_s, "simulation.step_s": step_s, "simulation.seed": seed}
    return {k: v for k, v in values.items() if v is not None}


def overridden(scenario: Scenario, overrides: Mapping[str, Any]) -> tuple[Scenario, str]:
    """The re-validated copy of :func:`scenario_with`, without warnings, and the overrides as
    shown in messages (``a.b=1, c="x"``)."""
    data = scenario.model_dump(exclude_none=True)
    for path in overrides:
        _sensor_defaults(scenario, data, parse_path(path))
    applied = apply_overrides(data, overrides)
    shown = ", ".join(f"{k}={as_toml(v)}" for k, v in applied.items())
    out = validate_data(data, scenario.source, context=f" after override {shown}")
    out._source_text = scenario.source_text
    out._overrides = {**scenario.overrides, **applied}
    return out, shown


def _sensor_defaults(scenario: Scenario, data: dict, parts: list) -> None:
    """What an override of a sensor starts from, in ``data`` (the dumped scenario): a sensor
    changing kind keeps what its file wrote, not its old kind's filled-in defaults; a key of a
    communication region the sensor does not give starts from the region it stands for, the
    field of regard (so ``communication.range_km`` alone changes the range only)."""
    if len(parts) < 3 or parts[0] != "sensors" or not isinstance(parts[1], int) or parts[1] >= len(scenario.sensors):
        return
    sensor, item = scenario.sensors[parts[1]], data["sensors"][parts[1]]
    if len(parts) == 3 and parts[2] == "kind":
        data["sensors"][parts[1]] = sensor.model_dump(exclude_none=True, exclude_unset=True)
    elif len(parts) == 4 and parts[2] == "communication" and "communication" not in item and "field_of_regard" in item:
        item["communication"] = dict(item["field_of_regard"])


def scenario_with(scenario: Scenario, overrides: Mapping[str, Any]) -> Scenario:
    """A re-validated copy of ``scenario`` with values replaced at dotted paths.

    Paths use the file's keys; list items are 0-based indices (``sensors[0]``). An
    unknown key or index, or a value that breaks a rule, raises ``ScenarioError``
    (an ``InputError``) naming the path (``ssa.scenario.overrides``). Emits a
    ScenarioWarning for each warning the overrides added.
    """
    if not overrides:
        return scenario
    out, shown = overridden(scenario, overrides)
    for text in override_warnings(scenario, out, shown)[1]:  # what the overrides made questionable
        warnings.warn(ScenarioWarning(text), stacklevel=2)
    return out


def override_warnings(before: Scenario, after: Scenario, shown: str) -> tuple[list[str], list[str]]:
    """The ScenarioWarning texts of ``after`` (``before`` with the overrides ``shown``
    applied): those ``before`` had too, named by the source as the file's own, and those
    the overrides added, naming them."""
    own = set(before.warnings)
    return ([f"scenario {before.source}: {m}" for m in after.warnings if m in own],
            [f"scenario {before.source} after override {shown}: {m}" for m in after.warnings if m not in own])
