"""TLE / 3LE files: split into element sets, check each field, hand the lines to ``sgp4``.

The values are parsed by ``sgp4`` (``Satrec.twoline2rv``, the C++ reader of Vallado's
SGP4). That reader does not check what it reads: a letter inside the mean motion, or a
line cut short, silently gives another number. So before the lines reach it, every
field is checked against the published column layout below (the NORAD two-line format:
columns, 1-based and inclusive), and the checksum against ``sgp4.io.compute_checksum``.
The table only names the field a bad character is in; it converts nothing.

File layout accepted: element sets of two lines (``1 ...``, ``2 ...``), each optionally
preceded by a name line (3LE; a leading ``"0 "``, as Space-Track writes it, is dropped).
Blank lines are ignored, and so are lines starting with ``#`` (comments, as in the
``sgp4`` verification file).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from sgp4.api import SGP4_ERRORS, Satrec
from sgp4.io import compute_checksum

from ssa.catalog._problems import Problem

TLE_LINE_LENGTH = 69

_DECIMAL = r" *[+-]?\d*\.\d+"  # e.g. "  0.0019", "348.7242"
_ASSUMED = r"[ +-]\d{5}[ +-]\d"  # assumed decimal point with exponent, e.g. " 28098-4", "-11606-4"
_CATNUM = r" *\d{1,5}|[A-HJ-NP-Z]\d{4}"  # digits, or alpha-5 (letters A-Z without I and O)

# (field name, first column, last column, pattern, what is expected) -- columns 1-based, inclusive
_LINE1 = (
    ("line number", 1, 1, r"1", "1"),
    ("catalog number", 3, 7, _CATNUM, "5 digits, or a letter and 4 digits (alpha-5)"),
    ("classification", 8, 8, r"[UCS ]", "U, C or S"),
    ("epoch year", 19, 20, r"\d\d", "2 digits"),
    ("epoch day", 21, 32, r" *\d{1,3}\.\d+", "a day of the year such as 179.78495062"),
    ("first derivative of mean motion", 34, 43, r" *[+-]?\.\d+|" + _DECIMAL, "a number such as -.00000084"),
    ("second derivative of mean motion", 45, 52, _ASSUMED, "an assumed-decimal number such as ' 00000-0'"),
    ("BSTAR drag term", 54, 61, _ASSUMED, "an assumed-decimal number such as ' 28098-4'"),
    ("ephemeris type", 63, 63, r"[\d ]", "a digit"),
    ("element set number", 65, 68, r" *\d*", "up to 4 digits"),
    ("checksum", 69, 69, r"\d", "a digit"),
)
_LINE2 = (
    ("line number", 1, 1, r"2", "2"),
    ("catalog number", 3, 7, _CATNUM, "5 digits, or a letter and 4 digits (alpha-5)"),
    ("inclination", 9, 16, _DECIMAL, "degrees such as 34.2682"),
    ("right ascension of the ascending node", 18, 25, _DECIMAL, "degrees such as 348.7242"),
    ("eccentricity", 27, 33, r"[\d ]*\d[\d ]*", "7 digits with an assumed leading decimal point"),
    ("argument of perigee", 35, 42, _DECIMAL, "degrees such as 331.7664"),
    ("mean anomaly", 44, 51, _DECIMAL, "degrees such as 19.3264"),
    ("mean motion", 53, 63, r" *\d{1,2}\.\d+", "revolutions per day such as 10.82419157"),
    ("revolution number at epoch", 64, 68, r" *\d*", "up to 5 digits"),
    ("checksum", 69, 69, r"\d", "a digit"),
)
_SPACES1 = (2, 9, 18, 33, 44, 53, 62, 64)
_SPACES2 = (2, 8, 17, 26, 34, 43, 52)
_COMPILED = {
    id(table): tuple((n, a, b, re.compile(p), what) for n, a, b, p, what in table) for table in (_LINE1, _LINE2)
}
# range checks on line 2 values (degrees, revolutions per day)
_RANGES = {
    "inclination": (0.0, 180.0),
    "right ascension of the ascending node": (0.0, 360.0),
    "argument of perigee": (0.0, 360.0),
    "mean anomaly": (0.0, 360.0),
}


@dataclass(frozen=True)
class RawRecord:
    """One element set as found in the file: name (may be ""), the two lines and their line numbers."""

    name: str
    line1: str
    line2: str
    lineno: int  # line number of line 1 (1-based)
    name_lineno: int | None = None


def split_records(text: str, source: str) -> tuple[list[RawRecord], list[Problem]]:
    """Split a TLE / 3LE text into element sets; stray lines become problems."""
    lines = text.splitlines()
    records: list[RawRecord] = []
    problems: list[Problem] = []
    name, name_no = "", None
    i, n = 0, len(lines)
    while i < n:
        s = lines[i].rstrip("\r\n")
        no = i + 1
        if not s.strip() or s.lstrip().startswith("#"):
            i += 1
            continue
        if _is_line(s, "1"):
            nxt = lines[i + 1] if i + 1 < n else ""
            if _is_line(nxt, "2"):
                records.append(RawRecord(name, s, nxt.rstrip("\r\n"), no, name_no))
                name, name_no = "", None
                i += 2
                continue
            problems.append(Problem(source, no, "line 2", "missing: a TLE line 1 without its line 2 on the next line"))
            name, name_no = "", None
            i += 1
            continue
        if _is_line(s, "2"):
            problems.append(Problem(source, no, "line 1", "missing: a TLE line 2 without its line 1 on the line before"))
            name, name_no = "", None
            i += 1
            continue
        # a name line: must be followed by a line 1
        nxt = lines[i + 1] if i + 1 < n else ""
        if _is_line(nxt, "1"):
            name = s.strip()
            if name.startswith("0 "):
                name = name[2:].strip()
            name_no = no
        else:
            problems.append(Problem(
                source, no, "", f"unexpected line {_show(s)}: neither a TLE line (starting '1 ' or '2 ') "
                "nor a name line followed by one"))
            name, name_no = "", None
        i += 1
    return records, problems


def _is_line(s: str, digit: str) -> bool:
    return len(s) >= 2 and s[0] == digit and s[1] == " "


def _show(s: str, width: int = 40) -> str:
    return repr(s if len(s) <= width else s[:width] + "...")


def check_line(line: str, which: int, source: str, lineno: int) -> list[Problem]:
    """Field-by-field problems of one TLE line (``which`` = 1 or 2); empty if it is well formed."""
    out: list[Problem] = []
    try:
        line.encode("ascii")
    except UnicodeEncodeError:
        bad = next(c for c in line if ord(c) > 127)
        col = line.index(bad) + 1
        return [Problem(source, lineno, _field_at(which, col), f"non-ASCII character {bad!r} in column {col}")]
    body = line.rstrip()
    if len(body) < TLE_LINE_LENGTH:
        missing = _field_at(which, len(body) + 1)
        return [Problem(source, lineno, missing or "line length",
                        f"line {which} is {len(body)} columns long, a TLE line has {TLE_LINE_LENGTH} "
                        "(short line: cut in this field)")]
    if len(body) > TLE_LINE_LENGTH:
        return [Problem(source, lineno, "line length",
                        f"line {which} is {len(body)} columns long, a TLE line has {TLE_LINE_LENGTH} "
                        f"(extra text after column {TLE_LINE_LENGTH}: {_show(body[TLE_LINE_LENGTH:], 20)})")]
    table = _LINE1 if which == 1 else _LINE2
    for name, a, b, pattern, what in _COMPILED[id(table)]:
        text = body[a - 1:b]
        if not pattern.fullmatch(text):
            out.append(Problem(source, lineno, name, f"columns {a}-{b} read {text!r}: expected {what}"
                               if a != b else f"column {a} reads {text!r}: expected {what}"))
    for col in _SPACES1 if which == 1 else _SPACES2:
        if body[col - 1] != " ":
            out.append(Problem(source, lineno, _field_at(which, col) or "layout",
                               f"column {col} reads {body[col - 1]!r}: expected a space between fields "
                               "(the fields are shifted)"))
    if which == 2 and not out:
        for name, a, b, _p, _w in _LINE2:
            if name in _RANGES:
                lo, hi = _RANGES[name]
                v = float(body[a - 1:b])
                if not lo <= v <= hi:
                    out.append(Problem(source, lineno, name, f"{v} deg is outside [{lo:g}, {hi:g}] deg"))
        mm = float(body[52:63])
        if mm <= 0.0:
            out.append(Problem(source, lineno, "mean motion", f"{mm} rev/day: expected a positive mean motion"))
    if not any(p.field == "checksum" for p in out):
        given, tally = int(body[68]), compute_checksum(body)
        if given != tally:
            out.append(Problem(source, lineno, "checksum",
                               f"the line gives checksum {given} but its digits tally to {tally} "
                               "(a corrupted line, or one edited by hand)"))
    return out


def _field_at(which: int, col: int) -> str:
    for name, a, b, _p, _w in _LINE1 if which == 1 else _LINE2:
        if a <= col <= b:
            return name
    return ""


def to_satrec(rec: RawRecord, source: str, verify_checksum: bool = True) -> tuple[Satrec | None, list[Problem]]:
    """Check the two lines of ``rec`` and initialise SGP4 from them (None and problems if bad)."""
    problems = check_line(rec.line1, 1, source, rec.lineno) + check_line(rec.line2, 2, source, rec.lineno + 1)
    if not verify_checksum:
        problems = [p for p in problems if p.field != "checksum"]
    if problems:
        return None, problems
    n1, n2 = rec.line1[2:7], rec.line2[2:7]
    if n1.strip() != n2.strip():
        return None, [Problem(source, rec.lineno + 1, "catalog number",
                              f"line 2 gives {n2.strip()!r}, line 1 gives {n1.strip()!r}")]
    sat = Satrec.twoline2rv(rec.line1.rstrip(), rec.line2.rstrip())
    if sat.error:
        return None, [Problem(source, rec.lineno, "", f"sgp4 cannot initialise this element set: "
                              f"{SGP4_ERRORS.get(sat.error, f'error {sat.error}')}")]
    return sat, []
