"""Named ground sites (``data/sites.toml``, installed as ``ssa.data``): real published surveillance sites.

``site("socorro")`` returns a :class:`Site`: name, geodetic longitude (the planar
Earth-fixed polar angle of a ground sensor) and latitude (metadata: the model is
planar), optional altitude, and the source of the coordinates. Names are matched after
lower-casing and turning spaces and underscores into hyphens, against each site's key
and aliases; an unknown name is an :class:`~ssa.catalog.CatalogError` with a
did-you-mean and the list of known sites.
"""

from __future__ import annotations

import difflib
import math
import tomllib
from dataclasses import dataclass
from functools import lru_cache

from ssa.catalog._problems import CatalogError
from ssa.data import data_dir


@dataclass(frozen=True)
class Site:
    """A ground site: geodetic longitude / latitude [deg], altitude [km], provenance."""

    key: str
    name: str
    kind: str
    longitude_deg: float
    latitude_deg: float
    altitude_km: float
    source: str
    aliases: tuple[str, ...] = ()
    note: str = ""

    @property
    def longitude_rad(self) -> float:
        """Earth-fixed polar angle [rad, 0..2 pi): east longitude, counter-clockwise seen from the north."""
        return math.radians(self.longitude_deg) % (2.0 * math.pi)

    @property
    def latitude_rad(self) -> float:
        return math.radians(self.latitude_deg)


def _norm(name: str) -> str:
    return "-".join(str(name).strip().lower().replace("_", " ").split())


def _parse(text: str, source: str) -> dict[str, Site]:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CatalogError(f"{source}: not valid TOML: {exc}") from None
    out: dict[str, Site] = {}
    allowed = {"key", "aliases", "name", "kind", "longitude_deg", "latitude_deg", "altitude_km", "source", "note"}
    for i, row in enumerate(data.get("site", [])):
        where = f"{source}: site[{i}]"
        extra = sorted(set(row) - allowed)
        if extra:
            raise CatalogError(f"{where}: unknown key {extra[0]!r} (allowed: {', '.join(sorted(allowed))})")
        for k in ("key", "name", "longitude_deg", "latitude_deg", "source"):
            if k not in row:
                raise CatalogError(f"{where}: missing {k!r}")
        lon, lat = row["longitude_deg"], row["latitude_deg"]
        if not (isinstance(lon, (int, float)) and -180.0 <= lon <= 360.0):
            raise CatalogError(f"{where}.longitude_deg: expected degrees in [-180, 360] (got {lon!r})")
        if not (isinstance(lat, (int, float)) and -90.0 <= lat <= 90.0):
            raise CatalogError(f"{where}.latitude_deg: expected degrees in [-90, 90] (got {lat!r})")
        alt = row.get("altitude_km", 0.0)
        if not (isinstance(alt, (int, float)) and alt >= 0.0):
            raise CatalogError(f"{where}.altitude_km: expected a height >= 0 km (got {alt!r})")
        s = Site(key=_norm(row["key"]), name=row["name"], kind=row.get("kind", ""), longitude_deg=float(lon),
                 latitude_deg=float(lat), altitude_km=float(alt), source=row["source"],
                 aliases=tuple(_norm(a) for a in row.get("aliases", ())), note=row.get("note", ""))
        for n in (s.key, *s.aliases):
            if n in out:
                raise CatalogError(f"{where}: name {n!r} is already used by site {out[n].key!r}")
            out[n] = s
    return out


@lru_cache(maxsize=1)
def _builtin() -> dict[str, Site]:
    f = data_dir() / "sites.toml"
    return _parse(f.read_text(encoding="utf-8"), "sites.toml")


def load_sites(path=None) -> list[Site]:
    """Every site of the built-in file (or of the TOML file ``path``), in file order."""
    table = _builtin() if path is None else _load_file(path)
    return list(dict.fromkeys(table.values()))


def _load_file(path) -> dict[str, Site]:
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
    except OSError as exc:
        raise CatalogError(f"{path}: cannot read the sites file ({exc.strerror or exc})") from None
    return _parse(text, str(path))


def site(name: str, path=None) -> Site:
    """The site called ``name`` (key or alias, case and spacing ignored)."""
    table = _builtin() if path is None else _load_file(path)
    key = _norm(name)
    if key in table:
        return table[key]
    close = difflib.get_close_matches(key, list(table), n=3, cutoff=0.6)
    hint = f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
    keys = ", ".join(s.key for s in dict.fromkeys(table.values()))
    raise CatalogError(f"site = {name!r}: no such site{hint} (known sites: {keys})")
