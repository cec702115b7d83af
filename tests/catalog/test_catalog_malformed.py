"""Malformed catalogs give clear errors or warnings naming file, line and field; never a traceback.

Library: ``read_catalog`` raises only ``CatalogError`` (an ``InputError``) and warns with
``CatalogWarning``. CLI: ``ssa-sim catalog inspect`` exits 2 with the file and line named
(``--refuse`` or an unusable file) and lists skipped lines with their reasons (exit 0).
"""

from __future__ import annotations

import os
import subprocess
import sys
import warnings
from pathlib import Path

import pytest
from sgp4.io import fix_checksum

from ssa.catalog import CatalogError, CatalogWarning, read_catalog
from ssa.errors import InputError
from tests.catalog.omm_files import WRITERS, tle_to_fields

REPO = Path(__file__).resolve().parents[2]

NAME = "ITALSAT 2"
L1 = "1 24208U 96044A   06177.04061740 -.00000094  00000-0  10000-3 0  1600"
L2 = "2 24208   3.8536  80.0121 0026640 311.0977  48.3000  1.00778054 36119"
GOOD = ("XM-3",
        "1 28626U 05008A   06176.46683397 -.00000205  00000-0  10000-3 0  2190",
        "2 28626   0.0019 286.9433 0000335  13.7918  55.6504  1.00270176  4891")


def _set(line: str, col: int, text: str, fix: bool = True) -> str:
    """Put ``text`` at 1-based column ``col``; recompute the checksum unless fix is False."""
    s = line[:col - 1] + text + line[col - 1 + len(text):]
    return fix_checksum(s) if fix else s


def _write(tmp_path, name, lines) -> Path:
    p = tmp_path / name
    p.write_text("\n".join(lines) + "\n")
    return p


# (case, line 1, line 2, field named, words in the message); the bad set is on lines 4-6 of the file
TLE_CASES = [
    ("checksum", L1, L2[:68] + "0", "checksum", "tally"),
    ("checksum-line1", L1[:68] + "9", L2, "checksum", "gives checksum 9"),
    ("short-line2", L1, L2[:50], "mean anomaly", "short line"),
    ("short-line1", L1[:40], L2, "first derivative of mean motion", "short line"),
    ("letter-mean-motion", L1, _set(L2, 56, "X"), "mean motion", "columns 53-63"),
    ("letter-inclination", L1, _set(L2, 11, "O"), "inclination", "expected degrees"),
    ("letter-eccentricity", L1, _set(L2, 29, "I"), "eccentricity", "7 digits"),
    ("letter-epoch", _set(L1, 25, "x"), L2, "epoch day", "day of the year"),
    ("letter-bstar", _set(L1, 56, "Z"), L2, "BSTAR drag term", "assumed-decimal"),
    ("bad-alpha5", _set(L1, 3, "I"), _set(L2, 3, "I"), "catalog number", "alpha-5"),
    ("numbers-differ", L1, _set(L2, 3, "24209"), "catalog number", "line 2 gives"),
    ("shifted", L1, _set(L2, 8, "3"), "layout", "fields are shifted"),
    ("inclination-range", L1, _set(L2, 9, "190.0000"), "inclination", "outside"),
    ("too-long", L1, L2 + "     0.0  1440.0  120.0", "line length", "extra text"),
    ("non-ascii", L1, L2[:20] + "é" + L2[21:], "right ascension of the ascending node", "non-ASCII"),
]


@pytest.mark.parametrize("case,l1,l2,field,words", TLE_CASES, ids=[c[0] for c in TLE_CASES])
def test_bad_tle_is_skipped_with_a_warning_naming_file_line_and_field(tmp_path, case, l1, l2, field, words):
    path = _write(tmp_path, f"{case}.tle", [*GOOD, NAME, l1, l2])
    with pytest.warns(CatalogWarning) as record:
        cat = read_catalog(path)
    assert cat.norad_ids.tolist() == [28626]  # the good set stays
    assert len(cat.rejected) >= 1
    p = cat.rejected[0]
    assert p.source == str(path) and p.line in (5, 6) and p.field == field, p
    assert words in p.message, p
    text = str(record[0].message)
    assert f"{path}:{p.line}: {field}:" in text and "skipped" in text


@pytest.mark.parametrize("case,l1,l2,field,words", TLE_CASES[:5], ids=[c[0] for c in TLE_CASES[:5]])
def test_bad_tle_refused(tmp_path, case, l1, l2, field, words):
    path = _write(tmp_path, f"{case}.tle", [*GOOD, NAME, l1, l2])
    with pytest.raises(CatalogError) as exc:
        read_catalog(path, on_error="refuse")
    assert isinstance(exc.value, InputError)
    msg = str(exc.value)
    assert "refused" in msg and f"{path}:" in msg and field in msg
    assert exc.value.problems and exc.value.problems[0].field == field


def test_stray_lines(tmp_path):
    path = _write(tmp_path, "stray.tle", [*GOOD, L1, "hello there", L2, *GOOD[1:]])
    with pytest.warns(CatalogWarning):
        cat = read_catalog(path)
    got = [(p.line, p.field) for p in cat.rejected]
    assert got == [(4, "line 2"), (5, ""), (6, "line 1")], cat.rejected
    assert "unexpected line" in cat.rejected[1].message
    assert [n.field for n in cat.notes] == ["catalog number"]  # 28626 twice: kept once, with a note
    assert "the same epoch: the first one" in cat.notes[0].message  # the copy has the same epoch
    assert "missing: a TLE line 1 without its line 2" in cat.rejected[0].message
    assert cat.norad_ids.tolist() == [28626]


def test_checksums_can_be_ignored(tmp_path):
    path = _write(tmp_path, "ck.tle", [NAME, L1, L2[:68] + "0"])
    assert read_catalog(path, verify_checksums=False).norad_ids.tolist() == [24208]


def _omm_record():
    return tle_to_fields(NAME, L1, L2)


@pytest.mark.parametrize("fmt", sorted(WRITERS))
@pytest.mark.parametrize("key", ["MEAN_MOTION", "EPOCH", "NORAD_CAT_ID", "BSTAR"])
def test_missing_omm_field(tmp_path, fmt, key):
    good = tle_to_fields(*GOOD)
    bad = _omm_record()
    del bad[key]
    text = WRITERS[fmt]([good, bad]) if fmt != "csv" else WRITERS[fmt]([good, {**bad, key: ""}])
    path = tmp_path / f"missing.{fmt}"
    path.write_text(text)
    with pytest.warns(CatalogWarning, match=f"{key}: missing"):
        cat = read_catalog(path)
    assert cat.norad_ids.tolist() == [28626]
    p = cat.rejected[0]
    assert p.field == key and "missing" in p.message and NAME in p.message
    assert p.line is not None and p.line > 1  # where the second message starts
    with pytest.raises(CatalogError, match=key):
        read_catalog(path, on_error="refuse")


@pytest.mark.parametrize("fmt", ["kvn", "xml"])
def test_a_field_given_twice_rejects_its_message(tmp_path, fmt):
    """ECCENTRICITY twice (0.0002, then 0.9) would silently make a GEO object HEO: which is meant?"""
    good = tle_to_fields(*GOOD)
    text = WRITERS[fmt]([good, _omm_record()])
    end = text.index("\n", text.index("ECCENTRICITY", text.index(NAME)))  # the second message's line
    again = "ECCENTRICITY = 0.9\n" if fmt == "kvn" else "<ECCENTRICITY>0.9</ECCENTRICITY>\n"
    text = text[:end + 1] + again + text[end + 1:]
    path = tmp_path / f"twice.{fmt}"
    path.write_text(text)
    with pytest.warns(CatalogWarning, match="ECCENTRICITY: given twice in one message"):
        cat = read_catalog(path)
    assert cat.norad_ids.tolist() == [28626] and cat.rejected[0].field == "ECCENTRICITY"


def test_a_csv_column_given_twice_refuses_the_file(tmp_path):
    text = WRITERS["csv"]([tle_to_fields(*GOOD)])
    header, rest = text.split("\n", 1)
    row, tail = rest.split("\n", 1)
    path = tmp_path / "twice.csv"
    path.write_text(f"{header},MEAN_MOTION\n{row},15.0\n{tail}")
    with pytest.raises(CatalogError, match=r"twice.csv:1: column 'MEAN_MOTION' appears twice in the CSV header"):
        read_catalog(path)


@pytest.mark.parametrize("fmt", ["kvn", "csv", "xml"])
def test_bad_omm_values(tmp_path, fmt):
    recs = [dict(_omm_record(), MEAN_MOTION="1.0O778054"), dict(_omm_record(), ECCENTRICITY="1.2"),
            dict(_omm_record(), EPOCH="2006-13-45T00:00:00"), tle_to_fields(*GOOD)]
    path = tmp_path / f"bad.{fmt}"
    path.write_text(WRITERS[fmt](recs))
    with pytest.warns(CatalogWarning):
        cat = read_catalog(path)
    assert [p.field for p in cat.rejected] == ["MEAN_MOTION", "ECCENTRICITY", "EPOCH"]
    assert "expected a number" in cat.rejected[0].message
    assert cat.norad_ids.tolist() == [28626]


def test_omm_other_theory_refused(tmp_path):
    text = WRITERS["kvn"]([_omm_record()]).replace("MEAN_ELEMENT_THEORY = SGP4", "MEAN_ELEMENT_THEORY = SGP4-XP")
    path = tmp_path / "xp.kvn"
    path.write_text(text)
    with pytest.raises(CatalogError, match="MEAN_ELEMENT_THEORY: 'SGP4-XP'"):
        read_catalog(path, warn=False)


@pytest.mark.parametrize("name,content,words", [
    ("empty.tle", "", "empty file"),
    ("blank.tle", "\n  \n\n", "empty file"),
    ("comments.tle", "# nothing here\n", "no valid element set"),
    ("junk.tle", "hello\nworld\n", "no valid element set"),
    ("broken.xml", "<ndm><omm><body><segment>\n<metadata>\n</segment></ndm>\n", "broken.xml:3: not well-formed"),
    ("noseg.xml", "<ndm/>\n", "no OMM <segment>"),
    ("broken.json", '[\n {"OBJECT_NAME": "X",\n  "EPOCH": }\n]\n', "broken.json:3: not valid JSON"),
    ("scalar.json", "42\n", "array of objects"),
    ("deep.json", "[" * 100_000 + "]" * 100_000, "nested too deeply"),
    ("empty.json", "[]\n", "no valid element set"),
    ("header.csv", "OBJECT_NAME,NORAD_CAT_ID\n", "no valid element set"),
])
def test_unusable_files(tmp_path, name, content, words):
    path = tmp_path / name
    path.write_text(content)
    with pytest.raises(CatalogError) as exc:
        read_catalog(path, warn=False)
    assert words in str(exc.value) and str(tmp_path) in str(exc.value)


def test_missing_directory_binary_and_non_utf8(tmp_path):
    with pytest.raises(CatalogError, match="no such catalog file"):
        read_catalog(tmp_path / "nope.tle")
    with pytest.raises(CatalogError, match="is a directory"):
        read_catalog(tmp_path)
    p = tmp_path / "bin.tle"
    p.write_bytes(b"\x00\x01\x02" * 10)
    with pytest.raises(CatalogError, match="binary file"):
        read_catalog(p)
    p = tmp_path / "latin1.tle"
    p.write_bytes(b"ITALSAT\n" + b"caf\xe9\n")
    with pytest.raises(CatalogError, match=r"latin1.tle:2: not UTF-8"):
        read_catalog(p)


def test_a_100_mb_file_is_refused_before_reading(tmp_path):
    p = tmp_path / "huge.tle"
    with open(p, "wb") as fh:  # sparse: 100 MB by size, nothing written
        fh.truncate(100 * 1024 * 1024)
    with pytest.raises(CatalogError, match=r"100.0 MiB, larger than the 64 MiB"):
        read_catalog(p)


def test_a_pipe_or_a_device_is_refused_not_read_forever(tmp_path):
    import os

    fifo = tmp_path / "feed.tle"
    os.mkfifo(fifo)  # reading it would block until a writer came
    for path in (fifo, Path("/dev/zero")):  # /dev/zero would never end
        with pytest.raises(CatalogError, match="not a regular file \\(a pipe or a device\\)"):
            read_catalog(path)


def test_a_file_that_holds_more_than_its_size_says_is_read_only_to_the_bound(tmp_path, monkeypatch):
    """A /proc file's stat says 0 bytes whatever it holds: the read itself stops at max_bytes."""
    p = tmp_path / "grows.tle"
    p.write_bytes(b"x" * 4096)
    real_stat, mode = Path.stat, os.stat(p).st_mode
    monkeypatch.setattr(Path, "stat", lambda self, *a, **k: os.stat_result((mode, 0, 0, 1, 0, 0, 0, 0, 0, 0))
                        if self == p else real_stat(self, *a, **k))
    with pytest.raises(CatalogError, match="more than the 1,024 bytes a catalog may be"):
        read_catalog(p, max_bytes=1024)


def test_only_catalog_errors_escape(tmp_path):
    """A fuzz of damaged copies of the test catalog: CatalogError or a result, nothing else."""
    import numpy as np

    from importlib import resources

    text = (resources.files("ssa.data") / "catalogs" / "sgp4-ver.tle").read_text()
    rng = np.random.default_rng(7)
    alphabet = list("0123456789 .+-ABXZé\t")
    for k in range(150):
        chars = list(text)
        for _ in range(int(rng.integers(1, 12))):
            chars[int(rng.integers(len(chars)))] = alphabet[int(rng.integers(len(alphabet)))]
        if k % 5 == 0:  # also drop or duplicate a line
            lines = "".join(chars).splitlines()
            j = int(rng.integers(len(lines)))
            lines = lines[:j] + lines[j + 1:] if k % 2 else lines[:j] + [lines[j]] + lines[j:]
            chars = list("\n".join(lines))
        p = tmp_path / f"fuzz{k}.tle"
        p.write_text("".join(chars), encoding="utf-8")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", CatalogWarning)
            try:
                cat = read_catalog(p)
            except CatalogError:
                continue
        for e in cat.entries:  # every kept set is a valid SGP4 record
            assert e.satrec.error == 0 and 0 <= e.satrec.ecco < 1


# --- the CLI -----------------------------------------------------------------------------

def _cli(*argv: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    return subprocess.run([sys.executable, "-m", "cli.main", *argv], capture_output=True, text=True, cwd=REPO,
                          env=env, timeout=120)


def test_cli_exit_2_naming_file_line_and_field(tmp_path):
    bad = _write(tmp_path, "bad.tle", [*GOOD, NAME, L1, _set(L2, 56, "X")])
    empty = _write(tmp_path, "empty.tle", [""])
    missing = tmp_path / "missing.kvn"
    rec = _omm_record()
    del rec["MEAN_MOTION"]
    missing.write_text(WRITERS["kvn"]([rec]))
    huge = tmp_path / "huge.tle"
    with open(huge, "wb") as fh:
        fh.truncate(100 * 1024 * 1024)
    cases = [
        (["--refuse", str(bad)], f"{bad}:6: mean motion: columns 53-63"),
        ([str(empty)], f"{empty}: empty file"),
        ([str(missing)], "MEAN_MOTION: missing"),
        ([str(huge)], "100.0 MiB"),
        ([str(tmp_path / "nope.tle")], "no such catalog file"),
        (["--regime", "geo", "--max-inclination", "200", str(bad)], "--max-inclination"),
        (["--name", "(", str(bad)], "not a valid regular expression"),
        (["--epoch", "yesterday", str(bad)], "--epoch: 'yesterday'; expected an ISO 8601"),
        (["--norad", "-5", str(bad)], "--norad -5: expected a catalog number 0 .. 2147483647"),
    ]
    for args, words in cases:
        r = _cli("catalog", "inspect", *args)
        assert r.returncode == 2, (args, r.stdout, r.stderr)
        assert "Traceback" not in r.stderr, r.stderr
        assert r.stderr.startswith("ssa-sim: error: ") and words in r.stderr, (args, r.stderr)


def test_cli_inspect_lists_rejected_lines(tmp_path, tle_path):
    bad = _write(tmp_path, "mixed.tle", [*GOOD, NAME, L1, L2[:68] + "0", tle_path.read_text().strip()])
    r = _cli("catalog", "inspect", str(bad), "--regime", "geo", "--epoch", "2006-06-26T00:00:00")
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr
    out = r.stdout
    assert "selected:  5 (regime geo)" in out  # 28626 twice (kept once), 24208 rejected here but in the file
    assert "rejected (1):" in out and f"{bad}:6: checksum:" in out
    assert "geo         5" in out
    assert "projected at 2006-06-26T00:00:00.000: 5 object(s)" in out
    assert "inclined enough" in r.stderr and "14128" in r.stderr
