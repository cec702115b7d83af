"""Reading a catalog file (TLE / 3LE or CCSDS OMM in XML, KVN, JSON, CSV) into SGP4 satellite records.

``read_catalog(path)`` returns a :class:`Catalog`: one :class:`ElementSet` per object
(catalog number, name, ``sgp4.api.Satrec``, where it was read) and the list of records
it rejected. A bad record is a :class:`~ssa.catalog.CatalogWarning` and is skipped
(``on_error="skip"``, the default) or makes the whole file a
:class:`~ssa.catalog.CatalogError` (``on_error="refuse"``); either way the message names
the file, the line and the field. A file that cannot be used at all (missing, larger
than ``max_bytes``, empty, not text, XML / JSON syntax, no valid element set) is always
a ``CatalogError``. Nothing here raises anything else for bad input.

When a catalog number appears more than once, the element set with the latest epoch is
kept (a warning names the lines).
"""

from __future__ import annotations

import os
import stat
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from sgp4.api import Satrec

from ssa.catalog import _omm, _tle
from ssa.catalog._problems import CatalogError, CatalogWarning, Problem
from ssa.catalog.filters import CatalogFilter, regime_of
from ssa.data import data_dir

#: largest catalog file read [bytes]; the full public catalog as 3LE is about 7 MB, as OMM XML about 60 MB
MAX_CATALOG_BYTES = 64 * 1024 * 1024
#: formats and the file name endings that select them
FORMATS = ("tle", "xml", "kvn", "json", "csv")
_SUFFIX = {".tle": "tle", ".3le": "tle", ".2le": "tle", ".txt": "tle", ".xml": "xml", ".kvn": "kvn",
           ".omm": "kvn", ".json": "json", ".csv": "csv"}
ON_ERROR = ("skip", "refuse")
#: skipped records warned about one by one before a summary warning
MAX_WARNED = 20


@dataclass(frozen=True)
class ElementSet:
    """One object of a catalog: catalog number, name, SGP4 record, file, line, format."""

    norad_id: int
    name: str
    satrec: Satrec
    source: str
    line: int | None
    format: str


@dataclass
class Catalog:
    """The element sets read from one file, and what was rejected or warned about.

    Array properties are (N,) in file order. ``inclination_deg``, ``eccentricity`` and
    ``mean_motion`` [rev/day] are the element set's mean elements (as published);
    ``epoch_jd`` is the element epoch as a UTC Julian date.
    """

    source: str
    format: str
    entries: list[ElementSet]
    rejected: list[Problem] = field(default_factory=list)
    notes: list[Problem] = field(default_factory=list)  # warnings about kept records (duplicates)

    def __len__(self) -> int:
        return len(self.entries)

    @property
    def norad_ids(self) -> np.ndarray:
        return np.array([e.norad_id for e in self.entries], dtype=np.int64)

    @property
    def names(self) -> list[str]:
        return [e.name for e in self.entries]

    @property
    def satrecs(self) -> list[Satrec]:
        return [e.satrec for e in self.entries]

    @property
    def inclination_deg(self) -> np.ndarray:
        return np.degrees(np.array([e.satrec.inclo for e in self.entries], dtype=float))

    @property
    def eccentricity(self) -> np.ndarray:
        return np.array([e.satrec.ecco for e in self.entries], dtype=float)

    @property
    def mean_motion(self) -> np.ndarray:
        """Kozai mean motion [rev/day] as published (``MEAN_MOTION``)."""
        return np.array([e.satrec.no_kozai for e in self.entries], dtype=float) * 1440.0 / (2.0 * np.pi)

    @property
    def period_min(self) -> np.ndarray:
        return 1440.0 / self.mean_motion

    @property
    def epoch_jd(self) -> np.ndarray:
        return np.array([e.satrec.jdsatepoch + e.satrec.jdsatepochF for e in self.entries], dtype=float)

    @property
    def regimes(self) -> np.ndarray:
        return regime_of(self.mean_motion, self.eccentricity)

    def select(self, flt: CatalogFilter | None) -> "Catalog":
        """The sub-catalog passing ``flt`` (same rejected list)."""
        if flt is None or not self.entries:
            return self
        keep = flt.mask(self.names, self.regimes, self.inclination_deg, self.norad_ids)
        return Catalog(self.source, self.format, [e for e, k in zip(self.entries, keep) if k],
                       self.rejected, self.notes)


def detect_format(path: Path, text: str) -> str:
    """Format from the file name ending, else from the content."""
    suffix = path.suffix.lower()
    if suffix in _SUFFIX:
        return _SUFFIX[suffix]
    s = text.lstrip("\ufeff \t\r\n")
    if s.startswith("<"):
        return "xml"
    if s.startswith(("[", "{")):
        return "json"
    if s.startswith(("CCSDS_OMM_VERS", "COMMENT")):
        return "kvn"
    first = s.split("\n", 1)[0]
    if "," in first and ("NORAD_CAT_ID" in first or "MEAN_MOTION" in first):
        return "csv"
    return "tle"


def _read_text(path: Path, source: str, max_bytes: int) -> str:
    try:
        st = path.stat()
    except FileNotFoundError:
        raise CatalogError(f"{source}: no such catalog file") from None
    except OSError as exc:
        raise CatalogError(f"{source}: cannot read the catalog file ({exc.strerror or exc})") from None
    if path.is_dir():
        raise CatalogError(f"{source}: is a directory, expected a catalog file")
    if not stat.S_ISREG(st.st_mode):  # a pipe or a device would block or never end
        raise CatalogError(f"{source}: not a regular file (a pipe or a device); expected a catalog file")
    if st.st_size > max_bytes:
        raise CatalogError(
            f"{source}: the file is {st.st_size / 2**20:.1f} MiB, larger than the {max_bytes / 2**20:.0f} MiB "
            "a catalog may be (the full public catalog is about 7 MiB as 3LE); refusing to read it. "
            "Filter it first, or raise max_bytes.")
    try:
        with open(path, "rb") as fh:  # bounded: a file may grow, or say size 0 and hold more (/proc)
            data = fh.read(max_bytes + 1)
    except OSError as exc:
        raise CatalogError(f"{source}: cannot read the catalog file ({exc.strerror or exc})") from None
    if len(data) > max_bytes:
        raise CatalogError(f"{source}: more than the {max_bytes:,} bytes a catalog may be; refusing to read it. "
                           "Filter it first, or raise max_bytes.")
    if b"\x00" in data[:65536]:
        raise CatalogError(f"{source}: a binary file (NUL bytes), expected a text catalog (TLE or OMM)")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        raise CatalogError(f"{source}:{line}: not UTF-8 text (byte 0x{data[exc.start]:02x}); a catalog is "
                           "ASCII (TLE) or UTF-8 (OMM)") from None


def read_catalog(path, *, format: str | None = None, on_error: str = "skip", verify_checksums: bool = True,
                 max_bytes: int = MAX_CATALOG_BYTES, warn: bool = True) -> Catalog:
    """Read one catalog file.

    path : the file (str or Path); a relative path not found from the working directory is
        looked up in the installed data package (``catalogs/sgp4-ver.tle``)
    format : ``"tle"`` (TLE or 3LE), ``"xml"``, ``"kvn"``, ``"json"``, ``"csv"`` (OMM); None
        = from the file name ending (.tle .3le .2le .txt, .xml, .kvn .omm, .json, .csv),
        else from the content
    on_error : ``"skip"`` bad records with a warning each, or ``"refuse"`` the file
    verify_checksums : check the TLE line checksums (modulo-10, ``sgp4.io``)
    max_bytes : larger files are refused before they are read
    warn : issue :class:`CatalogWarning` s for skipped records (they are listed in
        ``Catalog.rejected`` either way)
    """
    if on_error not in ON_ERROR:
        raise ValueError(f"on_error = {on_error!r}: expected one of {', '.join(ON_ERROR)}")
    if format is not None and format not in FORMATS:
        raise ValueError(f"format = {format!r}: expected one of {', '.join(FORMATS)}")
    p = Path(os.fspath(path)).expanduser()
    source = str(path)
    if not p.is_absolute() and not p.exists() and (data_dir() / p).is_file():
        p = data_dir() / p  # as a scenario's catalog path: the installed data package's copy
    text = _read_text(p, source, max_bytes)
    if not text.strip():
        raise CatalogError(f"{source}: empty file, no element sets")
    fmt = format or detect_format(p, text)
    entries: list[ElementSet] = []
    rejected: list[Problem] = []
    if fmt == "tle":
        records, rejected = _tle.split_records(text, source)
        for rec in records:
            sat, probs = _tle.to_satrec(rec, source, verify_checksum=verify_checksums)
            if sat is None:
                rejected.extend(probs)
            else:
                entries.append(ElementSet(int(sat.satnum), rec.name, sat, source, rec.lineno, fmt))
    else:
        if fmt == "xml":
            messages = _omm.split_xml(text, source)
        elif fmt == "kvn":
            messages, rejected = _omm.split_kvn(text, source)
        elif fmt == "json":
            messages = _omm.split_json(text, source)
        else:
            messages = _omm.split_csv(text, source)
        for msg in messages:
            sat, norad, name, probs = _omm.to_satrec(msg, source)
            if sat is None:
                rejected.extend(probs)
            else:
                entries.append(ElementSet(int(norad), name, sat, source, msg.line, fmt))
    if rejected and on_error == "refuse":
        n_bad = len({p.line for p in rejected})
        raise CatalogError(f"{source}: {n_bad} bad record(s) or line(s), refused (on_error = 'refuse'):", rejected)
    if not entries:
        what = f" ({len(rejected)} problem(s) found)" if rejected else ""
        raise CatalogError(f"{source}: no valid element set in this {fmt.upper()} file{what}", rejected)
    entries, notes = _dedupe(entries)
    if warn:
        for p in rejected[:MAX_WARNED]:
            warnings.warn(CatalogWarning(f"{p} (record skipped)"), stacklevel=2)
        if len(rejected) > MAX_WARNED:
            warnings.warn(CatalogWarning(f"{source}: {len(rejected) - MAX_WARNED} more problem(s) "
                                         "(Catalog.rejected lists them all)"), stacklevel=2)
        for p in notes[:MAX_WARNED]:
            warnings.warn(CatalogWarning(str(p)), stacklevel=2)
    return Catalog(source, fmt, entries, rejected, notes)


def _dedupe(entries: list[ElementSet]) -> tuple[list[ElementSet], list[Problem]]:
    by_id: dict[int, int] = {}
    keep: list[ElementSet | None] = []
    notes: list[Problem] = []
    for e in entries:
        k = by_id.get(e.norad_id)
        if k is None:
            by_id[e.norad_id] = len(keep)
            keep.append(e)
            continue
        old = keep[k]
        t_old = old.satrec.jdsatepoch + old.satrec.jdsatepochF
        t_new = e.satrec.jdsatepoch + e.satrec.jdsatepochF
        newer = e if t_new > t_old else old
        why = "the later epoch" if t_new != t_old else "the same epoch: the first one"
        notes.append(Problem(e.source, e.line, "catalog number",
                             f"{e.norad_id} appears again (first at line {old.line}); keeping the element set "
                             f"of line {newer.line}, {why}"))
        keep[k] = newer
    return [e for e in keep if e is not None], notes
