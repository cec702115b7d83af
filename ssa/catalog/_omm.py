"""CCSDS Orbit Mean-Elements Messages (OMM) in XML, KVN, JSON and CSV, as CelesTrak and Space-Track serve them.

Each message becomes a dict of keyword -> text, is checked keyword by keyword (missing
keywords, numbers that are not numbers, values out of range, a mean element theory
other than SGP4), and is handed to ``sgp4.omm.initialize``, the ``sgp4`` library's own
OMM initialiser (the same ``sgp4init`` call that ``Satrec.twoline2rv`` ends in, so an
OMM and the TLE it was made from give the same satellite record).

Splitting a file into messages: CSV by ``sgp4.omm.parse_csv`` (a ``csv.DictReader``);
XML with ``xml.etree.ElementTree`` over every ``segment`` element (``sgp4.omm.parse_xml``
does the same but fails on namespaced files and on a segment without its
``tleParameters``); KVN (``KEY = VALUE [unit]`` lines, a message starting at each
``CCSDS_OMM_VERS``) and JSON (an array of flat objects, or one object) here.
"""

from __future__ import annotations

import io
import json
import math
import re
import xml.etree.ElementTree as ET
from datetime import datetime, timedelta

from sgp4 import omm as sgp4_omm
from sgp4.alpha5 import from_alpha5
from sgp4.api import SGP4_ERRORS, Satrec

from ssa.catalog._problems import CatalogError, Problem

#: keywords SGP4 needs (the mean elements and the TLE parameters)
REQUIRED = (
    "NORAD_CAT_ID", "EPOCH", "MEAN_MOTION", "ECCENTRICITY", "INCLINATION", "RA_OF_ASC_NODE",
    "ARG_OF_PERICENTER", "MEAN_ANOMALY", "BSTAR", "MEAN_MOTION_DOT", "MEAN_MOTION_DDOT",
)
#: keywords ``sgp4.omm.initialize`` reads but the propagation does not use: defaults when absent
OPTIONAL_DEFAULTS = {
    "CLASSIFICATION_TYPE": "U", "OBJECT_ID": "", "EPHEMERIS_TYPE": "0", "ELEMENT_SET_NO": "999",
    "REV_AT_EPOCH": "0",
}
#: metadata keywords that, when present, must have these values for SGP4 to apply
EXPECTED_METADATA = {
    "MEAN_ELEMENT_THEORY": ("SGP4",), "CENTER_NAME": ("EARTH",), "REF_FRAME": ("TEME",),
    "TIME_SYSTEM": ("UTC",),
}
_FLOATS = (
    "MEAN_MOTION", "ECCENTRICITY", "INCLINATION", "RA_OF_ASC_NODE", "ARG_OF_PERICENTER", "MEAN_ANOMALY",
    "BSTAR", "MEAN_MOTION_DOT", "MEAN_MOTION_DDOT",
)
_RANGES = {
    "ECCENTRICITY": (0.0, 1.0, "0 <= e < 1", True),
    "INCLINATION": (0.0, 180.0, "0..180 deg", False),
    "RA_OF_ASC_NODE": (-360.0, 360.0, "-360..360 deg", False),
    "ARG_OF_PERICENTER": (-360.0, 360.0, "-360..360 deg", False),
    "MEAN_ANOMALY": (-360.0, 360.0, "-360..360 deg", False),
}
_EPOCH_RE = re.compile(
    r"(\d{4})-(?:(\d{2})-(\d{2})|(\d{3}))T(\d{2}):(\d{2}):(\d{2})(\.\d+)?(Z|[+-]00:?00)?")


class Message:
    """One OMM: keyword -> text, the line it starts on (None if unknown) and its index in the file."""

    __slots__ = ("fields", "line", "index")

    def __init__(self, fields: dict[str, str], line: int | None, index: int):
        self.fields, self.line, self.index = fields, line, index


# --- splitting files into messages ---------------------------------------------------------

def split_xml(text: str, source: str) -> list[Message]:
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        line, col = exc.position
        what = re.sub(r": line \d+, column \d+$", "", str(exc))
        raise CatalogError(f"{source}:{line}: not well-formed OMM XML (column {col}): {what}") from None
    starts = [text.count("\n", 0, m.start()) + 1 for m in re.finditer(r"<(?:[\w.-]+:)?segment[\s>]", text)]
    out = []
    segments = [el for el in root.iter() if _local(el.tag) == "segment"]
    if not segments:
        raise CatalogError(f"{source}: no OMM <segment> elements in this XML file (is it an OMM?)")
    for k, seg in enumerate(segments):
        fields: dict[str, str] = {}
        for el in seg.iter():
            if len(el) == 0 and el is not seg:  # leaf keyword elements
                tag = _local(el.tag)
                if tag == "USER_DEFINED":  # one element per parameter, as KVN's USER_DEFINED_<parameter>
                    tag = f"USER_DEFINED_{el.get('parameter', '')}"
                if tag != "COMMENT":
                    _put(fields, tag, (el.text or "").strip())
        out.append(Message(fields, starts[k] if k < len(starts) else None, k))
    return out


def _put(fields: dict[str, str], key: str, value: str) -> None:
    """fields[key] = value; a key given twice in one message is marked (the record is then
    rejected: which of the two values is meant cannot be known)."""
    if key in fields and key != "CCSDS_OMM_VERS":
        fields.setdefault("__twice__", key)
    fields[key] = value


def _local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1] if isinstance(tag, str) else ""


def split_kvn(text: str, source: str) -> tuple[list[Message], list[Problem]]:
    out: list[Message] = []
    problems: list[Problem] = []
    fields: dict[str, str] | None = None
    start = 0
    for no, raw in enumerate(text.splitlines(), start=1):
        s = raw.strip()
        if not s or s.startswith("COMMENT"):
            continue
        if "=" not in s:
            problems.append(Problem(source, no, "", f"not a KVN line 'KEYWORD = value': {s[:40]!r}"))
            continue
        key, value = (x.strip() for x in s.split("=", 1))
        value = re.sub(r"\s*\[[^\]]*\]\s*$", "", value)  # a trailing [unit]
        if key == "CCSDS_OMM_VERS":
            if fields is not None:
                out.append(Message(fields, start, len(out)))
            fields, start = {}, no
        elif fields is None:
            fields, start = {}, no  # a message without its version line: still read it
        _put(fields, key, value)
    if fields is not None:
        out.append(Message(fields, start, len(out)))
    return out, problems


def split_json(text: str, source: str) -> list[Message]:
    dec = json.JSONDecoder()
    i = _skip_ws(text, 0)
    try:
        if text.startswith("{", i):
            obj, _ = dec.raw_decode(text, i)
            return [Message(_flat(obj, source, text.count("\n", 0, i) + 1), text.count("\n", 0, i) + 1, 0)]
        if not text.startswith("[", i):
            raise CatalogError(f"{source}:{text.count(chr(10), 0, i) + 1}: JSON OMM must be an array of objects "
                               "or one object")
        out = []
        i = _skip_ws(text, i + 1)
        while not text.startswith("]", i):
            line = text.count("\n", 0, i) + 1
            obj, i = dec.raw_decode(text, i)
            out.append(Message(_flat(obj, source, line), line, len(out)))
            i = _skip_ws(text, i)
            if text.startswith(",", i):
                i = _skip_ws(text, i + 1)
            elif not text.startswith("]", i):
                raise json.JSONDecodeError("expected ',' or ']'", text, i)
        return out
    except json.JSONDecodeError as exc:
        raise CatalogError(f"{source}:{exc.lineno}: not valid JSON (column {exc.colno}): {exc.msg}") from None
    except RecursionError:
        raise CatalogError(f"{source}: JSON arrays or objects nested too deeply to read; an OMM is an object "
                           "of fields (one level), in an array") from None


def _skip_ws(text: str, i: int) -> int:
    while i < len(text) and text[i] in " \t\r\n":
        i += 1
    return i


def _flat(obj, source: str, line: int) -> dict[str, str]:
    if not isinstance(obj, dict):
        raise CatalogError(f"{source}:{line}: expected a JSON object per OMM, got {type(obj).__name__}")
    out = {}
    for k, v in obj.items():
        if v is None:
            continue
        out[str(k)] = v if isinstance(v, str) else (repr(v) if isinstance(v, float) else str(v))
    return out


def split_csv(text: str, source: str) -> list[Message]:
    reader = sgp4_omm.parse_csv(io.StringIO(text))
    out = []
    try:
        if not reader.fieldnames:
            raise CatalogError(f"{source}: no CSV header line")
        names = [n.strip() for n in reader.fieldnames]
        twice = next((n for k, n in enumerate(names) if n in names[:k]), None)
        if twice is not None:
            raise CatalogError(f"{source}:1: column {twice!r} appears twice in the CSV header; expected each "
                               "OMM field once")
        for row in reader:
            fields = {k.strip(): (v or "").strip() for k, v in row.items() if k is not None}
            if None in row:
                fields["__extra__"] = "yes"
            out.append(Message({k: v for k, v in fields.items() if v != ""}, reader.line_num, len(out)))
    except Exception as exc:  # csv.Error
        if isinstance(exc, CatalogError):
            raise
        raise CatalogError(f"{source}:{reader.line_num}: not valid CSV: {exc}") from None
    return out


# --- one message -> Satrec -------------------------------------------------------------------

def to_satrec(msg: Message, source: str) -> tuple[Satrec | None, int | None, str, list[Problem]]:
    """(Satrec or None, catalog number, name, problems) of one message."""
    f = msg.fields
    line = msg.line
    name = f.get("OBJECT_NAME", "").strip()
    problems: list[Problem] = []
    who = f" (message {msg.index + 1}{', ' + name if name else ''})"

    def bad(field: str, text: str):
        problems.append(Problem(source, line, field, text + who))

    if f.get("__extra__"):
        bad("", "a CSV row with more values than the header has columns")
    if f.get("__twice__"):
        bad(f["__twice__"], "given twice in one message; expected each field once (which value is meant?)")
    for key, allowed in EXPECTED_METADATA.items():
        if key in f and f[key].strip().upper() not in allowed:
            extra = " (SGP4-XP elements need the SGP4-XP propagator, which sgp4 does not provide)" \
                if key == "MEAN_ELEMENT_THEORY" else ""
            bad(key, f"{f[key]!r}: expected {' or '.join(allowed)}{extra}")
    missing = [k for k in REQUIRED if not f.get(k, "").strip()]
    for k in missing:
        bad(k, "missing (SGP4 needs it)")
    values: dict[str, float] = {}
    for k in _FLOATS:
        if k in missing:
            continue
        try:
            v = float(f[k])
        except ValueError:
            bad(k, f"{f[k]!r}: expected a number")
            continue
        if not math.isfinite(v):
            bad(k, f"{f[k]!r}: expected a finite number")
            continue
        values[k] = v
        if k in _RANGES:
            lo, hi, what, open_hi = _RANGES[k]
            if not (lo <= v < hi if open_hi else lo <= v <= hi):
                bad(k, f"{v}: expected {what}")
    if "MEAN_MOTION" in values and values["MEAN_MOTION"] <= 0.0:
        bad("MEAN_MOTION", f"{values['MEAN_MOTION']} rev/day: expected a positive mean motion")
    norad = None
    if "NORAD_CAT_ID" not in missing:
        norad = _catalog_number(f["NORAD_CAT_ID"])
        if norad is None:
            bad("NORAD_CAT_ID", f"{f['NORAD_CAT_ID']!r}: expected a catalog number (digits, or alpha-5 "
                "such as A0001)")
    epoch = None
    if "EPOCH" not in missing:
        epoch = _epoch(f["EPOCH"])
        if epoch is None:
            bad("EPOCH", f"{f['EPOCH']!r}: expected a UTC date-time such as 2006-06-25T11:12:14.455008")
    for k, default in OPTIONAL_DEFAULTS.items():
        if k in ("EPHEMERIS_TYPE", "ELEMENT_SET_NO", "REV_AT_EPOCH") and f.get(k, "").strip():
            try:
                int(f[k])
            except ValueError:
                bad(k, f"{f[k]!r}: expected an integer")
    if problems:
        return None, norad, name, problems
    fields = {k: f.get(k, "").strip() or d for k, d in OPTIONAL_DEFAULTS.items()}
    fields.update({k: f[k].strip() for k in REQUIRED})
    fields["NORAD_CAT_ID"] = str(norad)
    fields["EPOCH"] = epoch
    sat = Satrec()
    try:
        sgp4_omm.initialize(sat, fields)
    except (ValueError, KeyError, TypeError) as exc:
        return None, norad, name, [Problem(source, line, "", f"sgp4 cannot read this message: {exc}{who}")]
    if sat.error:
        return None, norad, name, [Problem(source, line, "", "sgp4 cannot initialise this element set: "
                                          f"{SGP4_ERRORS.get(sat.error, f'error {sat.error}')}{who}")]
    return sat, norad, name, []


def _catalog_number(text: str) -> int | None:
    s = text.strip()
    if re.fullmatch(r"\d{1,9}", s):
        return int(s)
    if re.fullmatch(r"[A-HJ-NP-Z]\d{4}", s):
        return from_alpha5(s)
    return None


def _epoch(text: str) -> str | None:
    """The epoch as ``sgp4.omm.initialize`` reads it (``%Y-%m-%dT%H:%M:%S.%f``), or None."""
    m = _EPOCH_RE.fullmatch(text.strip())
    if not m:
        return None
    y, mo, d, doy, hh, mm, ss, frac, _tz = m.groups()
    try:
        if doy is not None:
            day = datetime(int(y), 1, 1) + timedelta(days=int(doy) - 1)
            mo, d = day.month, day.day
        frac = (frac or ".0")[1:]
        micro = frac[:6].ljust(6, "0")
        dt = datetime(int(y), int(mo), int(d), int(hh), int(mm), int(ss), int(micro))
        if len(frac) > 6 and frac[6] >= "5":  # round to the microsecond sgp4.omm reads
            dt += timedelta(microseconds=1)
    except ValueError:
        return None
    return dt.strftime("%Y-%m-%dT%H:%M:%S.%f")
