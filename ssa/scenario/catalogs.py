"""``[[catalogs]]``: objects taken from catalog files of element sets (TLE / 3LE, CCSDS OMM).

A top-level array of tables, not ``[[objects.catalog]]``: in TOML a ``[[objects.catalog]]``
header after ``[[objects]]`` entries attaches to the last of them. Each table names a
file and says which of its objects to take and how to label them; the reading, the
filters, the class rule and the projection into the plane are ``ssa.catalog``'s
(``docs/catalog.md``).

Validation resolves ``path`` (relative to the scenario file's directory, then to the
installed data package ``ssa.data``; the text of a scenario with no file is relative to
the working directory) and stores it absolute, so a re-validated copy, the written
configuration and a study's workers all name the same file. The model-level check
(:func:`load_catalogs`, called by ``Scenario``) reads and projects every source at the
scenario epoch: a :class:`~ssa.catalog.CatalogError` becomes a problem at
``catalogs[i].path``, each :class:`~ssa.catalog.CatalogWarning` a scenario warning.
The projected objects are kept on the scenario (``Scenario.catalog_objects``) for
``ssa.sim.factories.objects_at_epoch``; loads are cached by file (path, size, mtime),
table and epoch, so re-validating (overrides, sweeps) does not read the file again.

``ssa.catalog`` (sgp4, astropy) is imported only when a scenario has catalogs.
"""

from __future__ import annotations

import os
import re
import warnings
from collections import OrderedDict
from pathlib import Path
from typing import Any

from pydantic import Field, ValidationInfo, field_validator

from ssa.data import data_dir
from ssa.scenario._problems import NO_VALUE, FieldProblem, problem
from ssa.scenario.fields import ScenarioModel
from ssa.scenario.limits import MAX_ID
from ssa.scenario.objects import Label

#: the orbit regimes a catalog filter knows (``ssa.catalog.filters.REGIMES``, in the issue's order)
REGIME_NAMES = ("geo", "meo", "leo", "heo")
#: the catalog formats ``ssa.catalog.read_catalog`` reads (``ssa.catalog.reader.FORMATS``)
FORMAT_NAMES = ("tle", "xml", "kvn", "json", "csv")
#: validation context key: the directory relative catalog paths start from
BASE_DIR = "base_dir"


def _regex(value: str, what: str) -> str:
    try:
        re.compile(value, re.IGNORECASE)
    except re.error as exc:
        raise ValueError(f"not a valid regular expression for {what} ({exc})") from None
    return value


class LabelPattern(ScenarioModel):
    """One class rule entry: objects whose name contains ``pattern`` (a regular expression,
    case-insensitive) get ``label``."""

    pattern: str = Field(min_length=1)
    label: Label

    @field_validator("pattern")
    @classmethod
    def _pattern(cls, v: str) -> str:
        return _regex(v, "a name pattern")


def base_dir_of(source: str) -> Path:
    """Where relative catalog paths of a scenario from ``source`` start: the file's directory,
    the data package for ``builtin:<name>``, else the working directory."""
    if source.startswith("builtin:"):
        return data_dir()
    if source.startswith("<"):  # "<string>", "<stdout>", ...: text with no file
        return Path.cwd()
    return Path(source).resolve().parent


def resolve_path(path: str, base: Path | None) -> Path:
    """The file a catalog ``path`` names: absolute as given, else relative to ``base`` (the
    scenario's directory), else to the data package. ValueError naming where it looked."""
    p = Path(path).expanduser()
    if p.is_absolute():
        candidates = [p]
    else:
        candidates = list(dict.fromkeys([(base or Path.cwd()) / p, data_dir() / p]))
    for c in candidates:
        if c.exists():
            return Path(os.path.abspath(c))
    looked = " or ".join(str(c) for c in candidates)
    raise ValueError(f"no such catalog file (looked for {looked})")


class CatalogSpec(ScenarioModel):
    """One ``[[catalogs]]`` table: a catalog file, which of its objects, and their class rule."""

    path: str = Field(min_length=1)
    format: str | None = None
    on_error: str = "skip"
    regime: str | list[str] | None = None
    max_inclination_deg: float | None = Field(None, ge=0.0, le=180.0)
    name: str | None = None
    norad_ids: list[int] | None = Field(None, min_length=1)
    default_label: Label = "G"
    labels: list[LabelPattern] = []

    @field_validator("path")
    @classmethod
    def _path(cls, v: str, info: ValidationInfo) -> str:
        base = (info.context or {}).get(BASE_DIR)
        return str(resolve_path(v, Path(base) if base is not None else None))

    @field_validator("format")
    @classmethod
    def _format(cls, v: str | None) -> str | None:
        if v is not None and v.lower() not in FORMAT_NAMES:
            raise ValueError(f"expected one of {', '.join(FORMAT_NAMES)} (or leave it out: from the name ending "
                             "and the content)")
        return v.lower() if v is not None else None

    @field_validator("on_error")
    @classmethod
    def _on_error(cls, v: str) -> str:
        if v not in ("skip", "refuse"):
            raise ValueError("expected 'skip' (bad records left out, a warning each) or 'refuse' (any bad record "
                             "makes the file an error)")
        return v

    @field_validator("regime")
    @classmethod
    def _regime(cls, v: str | list[str] | None) -> str | list[str] | None:
        if v is None:
            return v
        items = [v] if isinstance(v, str) else v
        if not items:
            raise ValueError(f"expected a regime or a non-empty list of them ({', '.join(REGIME_NAMES)})")
        bad = [(k, r) for k, r in enumerate(items) if r.lower() not in REGIME_NAMES]
        if bad:
            sub = () if isinstance(v, str) else (bad[0][0],)
            raise FieldProblem((sub, f"expected one of {', '.join(REGIME_NAMES)} (by period and eccentricity, "
                                "docs/catalog.md)", bad[0][1]))
        return v.lower() if isinstance(v, str) else [r.lower() for r in v]

    @field_validator("name")
    @classmethod
    def _name(cls, v: str | None) -> str | None:
        return _regex(v, "the name filter") if v is not None else None

    @field_validator("norad_ids")
    @classmethod
    def _ids(cls, v: list[int] | None) -> list[int] | None:
        bad = [(k, i) for k, i in enumerate(v or []) if not 0 <= i <= MAX_ID]
        if bad:
            raise FieldProblem(((bad[0][0],), f"expected a catalog number 0 .. {MAX_ID}", bad[0][1]))
        return v

    @property
    def regimes(self) -> tuple[str, ...]:
        """The regimes to keep (empty: every regime)."""
        if self.regime is None:
            return ()
        return (self.regime,) if isinstance(self.regime, str) else tuple(self.regime)

    def source(self):
        """This table as an ``ssa.catalog.CatalogSource``."""
        from ssa.catalog import CatalogFilter, CatalogSource, ClassRule

        return CatalogSource(
            self.path, format=self.format, on_error=self.on_error,
            filter=CatalogFilter(regimes=self.regimes, max_inclination_deg=self.max_inclination_deg, name=self.name,
                                 norad_ids=tuple(self.norad_ids or ())),
            classes=ClassRule(default=self.default_label, patterns=tuple((p.pattern, p.label) for p in self.labels)))


# --- loading at the epoch (the model-level check) -----------------------------------------------

_CACHE: OrderedDict = OrderedDict()
_CACHE_SIZE = 8


def _load_one(spec: CatalogSpec, epoch_time, epoch_ns: int) -> tuple[Any, tuple[str, ...]]:
    """(CatalogObjects, warning messages) of one source at the epoch; CatalogError passes through."""
    from ssa.catalog import CatalogWarning, load_catalog_objects

    try:
        st = os.stat(spec.path)
        key = (spec.model_dump_json(), st.st_size, st.st_mtime_ns, epoch_ns)
    except OSError:
        key = None
    if key is not None and key in _CACHE:
        _CACHE.move_to_end(key)
        return _CACHE[key]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", CatalogWarning)
        objs = load_catalog_objects(spec.source(), epoch_time)
    messages = []
    for w in caught:
        if issubclass(w.category, CatalogWarning):
            messages.append(str(w.message))
        else:  # not the catalog's: pass it on
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    out = (objs, tuple(messages))
    if key is not None:
        _CACHE[key] = out
        while len(_CACHE) > _CACHE_SIZE:
            _CACHE.popitem(last=False)
    return out


def load_catalogs(specs: list[CatalogSpec], epoch_time, epoch_ns: int) -> tuple[tuple, tuple[str, ...]]:
    """Every source projected at the epoch: (CatalogObjects per source, warnings as
    ``catalogs[i]: ...`` lines). A FieldProblem at ``catalogs[i].path`` for each unusable
    source, and at ``catalogs[i]`` for a catalog number another source also gives."""
    from ssa.catalog import CatalogError

    found, parts, messages = [], [], []
    owner: dict[int, int] = {}
    for i, spec in enumerate(specs):
        try:
            objs, notes = _load_one(spec, epoch_time, epoch_ns)
        except CatalogError as exc:
            found.append((("catalogs", i, "path"), str(exc).replace("\n", "\n    "), NO_VALUE))  # listed records indented
            continue
        parts.append(objs)
        messages.extend(f"catalogs[{i}]: {m}" for m in notes)
        if not len(objs):
            messages.append(f"catalogs[{i}]: no object of {spec.path} passes the filter (the source adds nothing)")
        for k, n in enumerate(objs.ids.tolist()):
            if n in owner:
                found.append((("catalogs", i), f"catalog number {n} ({objs.names[k]}) also comes from "
                              f"catalogs[{owner[n]}]; filter one of them out (norad_ids, name)", NO_VALUE))
                break
            owner[n] = i
    if found:
        raise FieldProblem(*found)
    return tuple(parts), tuple(messages)


def id_clashes(parts, object_ids: dict[int, str], spans: list[tuple[int, int, str]]) -> list[tuple[tuple, str, Any]]:
    """Problems for catalog numbers that are also a listed object's id (``object_ids``: id ->
    its field path) or fall in a population's id range (``spans``: (low, high, name))."""
    found = []
    for i, objs in enumerate(parts):
        for k, n in enumerate(objs.ids.tolist()):
            if n in object_ids:
                found.append((("catalogs", i), f"catalog number {n} ({objs.names[k]}) is also the id of "
                              f"{object_ids[n]}; object ids must be unique", NO_VALUE))
                break
            span = next((s for s in spans if s[0] <= n <= s[1]), None)
            if span is not None:
                found.append((("catalogs", i), f"catalog number {n} ({objs.names[k]}) falls in the ids "
                              f"{span[0]}..{span[1]} of {span[2]}; object ids must be unique", NO_VALUE))
                break
    return found


def site_problem(name: str):
    """(Site, None) for a known ground site name, else (None, a FieldProblem at ``site``)."""
    from ssa.catalog import CatalogError
    from ssa.catalog.sites import site

    try:
        return site(name), None
    except CatalogError as exc:
        text = str(exc)
        prefix = f"site = {name!r}: "
        return None, problem("site", text[len(prefix):] if text.startswith(prefix) else text, name)
