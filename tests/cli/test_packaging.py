"""Every Python package directory is listed in pyproject.toml, so a non-editable install has
it all; the data-only packages under ``data/`` (``ssa.data.scenarios``, ``ssa.data.catalogs``:
directories without ``__init__.py``, listed so that setuptools does not warn that it would
ignore them) ship their files as package data."""

import fnmatch
import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def _setuptools() -> dict:
    return tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]


def _package_dir(cfg: dict, package: str) -> Path:
    """The directory of ``package`` under the package-dir mapping (a parent's mapping applies)."""
    mapping = cfg.get("package-dir", {})
    parts = package.split(".")
    for i in range(len(parts), 0, -1):
        head = ".".join(parts[:i])
        if head in mapping:
            return REPO.joinpath(mapping[head], *parts[i:])
    return REPO.joinpath(*parts)


def _data_patterns(cfg: dict) -> list[str]:
    """Every package-data pattern as a path pattern relative to ``data/`` (``ssa.data``'s directory)."""
    root = _package_dir(cfg, "ssa.data")
    out = []
    for package, patterns in cfg["package-data"].items():
        rel = _package_dir(cfg, package).relative_to(root).as_posix()
        out += [p if rel == "." else f"{rel}/{p}" for p in patterns]
    return out


def test_every_package_is_listed():
    cfg = _setuptools()
    listed = set(cfg["packages"])
    mapped = {v: k for k, v in cfg.get("package-dir", {}).items()}
    found = set()
    for top in ("ssa", "orbits", "sensors", "cli", "data"):
        for init in (REPO / top).rglob("__init__.py"):
            rel = init.parent.relative_to(REPO).as_posix()
            found.add(mapped.get(rel, rel.replace("/", ".")))
    data_only = {p for p in listed - found if p.startswith("ssa.data.")}
    for p in data_only:  # a data-only package: an existing directory whose files are package data
        assert _package_dir(cfg, p).is_dir() and cfg["package-data"].get(p), p
    assert found | data_only == listed, \
        f"unlisted: {sorted(found - listed)}; listed but missing: {sorted(listed - found - data_only)}"


def test_builtin_scenarios_ship_as_package_data():
    patterns = _data_patterns(_setuptools())
    tomls = list((REPO / "data" / "scenarios").glob("*.toml"))
    assert tomls
    for t in tomls:
        rel = t.relative_to(REPO / "data").as_posix()
        assert any(fnmatch.fnmatch(rel, p) for p in patterns), (rel, patterns)


def test_builtin_scenario_catalogs_ship_as_package_data():
    """Every catalog file a built-in scenario reads is matched by a package-data pattern under data/."""
    import warnings

    from ssa.scenario import ScenarioWarning, builtin_names, load_scenario

    patterns = _data_patterns(_setuptools())
    used = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ScenarioWarning)
        for name in builtin_names():
            for spec in load_scenario(name).catalogs:
                rel = Path(spec.path).relative_to(REPO / "data").as_posix()
                assert any(fnmatch.fnmatch(rel, p) for p in patterns), (name, rel, patterns)
                used.append(rel)
    assert "catalogs/sgp4-ver.tle" in used
