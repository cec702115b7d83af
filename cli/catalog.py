"""``ssa-sim catalog``: what a TLE / OMM catalog file would give a scenario.

``catalog inspect FILE`` reads the file and prints counts per regime, the inclination
and eccentricity spread, and every rejected line with its reason; ``--epoch`` also
projects the selection into the plane and reports what the projection leaves out.
``catalog accuracy FILE`` measures the planar propagation against SGP4 (the figures of
``docs/catalog.md``).
"""

from __future__ import annotations

import argparse
import sys
import warnings

from ssa.errors import InputError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "catalog",
        help="inspect a TLE / OMM catalog file, or compare the planar model with SGP4 (`catalog inspect|accuracy FILE`)",
        description="Read a catalog of element sets (TLE / 3LE, or CCSDS OMM as XML, KVN, JSON or CSV) and "
        "show what a scenario would load from it.",
    )
    actions = p.add_subparsers(dest="action", metavar="ACTION")
    ins = actions.add_parser(
        "inspect", help="counts per regime, inclination spread, rejected lines with reasons",
        description="Print what would be loaded from FILE: element sets per regime (LEO / MEO / GEO / HEO "
        "by period and eccentricity, docs/catalog.md), their inclination and eccentricity spread, and every "
        "rejected line with the file, line, field and reason. Exit 2 if the file cannot be used.")
    _common_args(ins)
    ins.add_argument("--epoch", help="also project the selection into the plane at this UTC time "
                     "(ISO 8601, e.g. 2024-01-01T00:00:00) and report what it leaves out")
    ins.add_argument("--list", action="store_true", help="list every selected object")
    ins.set_defaults(func=run_inspect)
    acc = actions.add_parser(
        "accuracy", help="longitude and cell error of the planar propagation against SGP4",
        description="Project the selected objects at --epoch (or each at its own element epoch), propagate "
        "the planar Keplerian objects and compare their Earth-fixed longitude and cell with SGP4 over the "
        "horizons given.")
    _common_args(acc)
    when = acc.add_mutually_exclusive_group()
    when.add_argument("--epoch", help="project every object at this UTC time (ISO 8601)")
    when.add_argument("--own-epoch", action="store_true", help="project each object at its element epoch "
                      "(the default)")
    acc.add_argument("--days", type=float, nargs="+", default=[1.0, 7.0], help="horizons [days] (default 1 7)")
    acc.add_argument("--step", type=float, default=600.0, help="sample step [s] (default 600)")
    acc.add_argument("--grid-from", default="sbss-paper", metavar="SCENARIO",
                     help="take the polar grid of this scenario (file or built-in name) for the cell "
                     "comparison (default sbss-paper)")
    acc.set_defaults(func=run_accuracy)
    p.set_defaults(func=lambda args: (p.print_help(sys.stderr), 2)[1])


def _common_args(p) -> None:
    p.add_argument("file", help="catalog file: .tle/.3le/.txt (TLE), .xml, .kvn, .json, .csv (OMM)")
    p.add_argument("--format", choices=["tle", "xml", "kvn", "json", "csv"],
                   help="file format (default: from the file name, else the content)")
    p.add_argument("--regime", action="append", choices=["leo", "meo", "geo", "heo"],
                   help="keep only this regime (repeatable)")
    p.add_argument("--max-inclination", type=float, metavar="DEG", help="keep inclinations <= DEG")
    p.add_argument("--name", metavar="REGEX", help="keep names matching REGEX (case-insensitive)")
    p.add_argument("--norad", type=int, action="append", metavar="ID", help="keep this catalog number "
                   "(repeatable)")
    p.add_argument("--refuse", action="store_true", help="refuse the file if any record is bad (exit 2) "
                   "instead of skipping bad records")


def _epoch(text: str):
    """--epoch as an astropy Time (utc), read as a scenario's epoch is: one line on an error."""
    import warnings

    from astropy.time import Time

    from ssa.scenario.simulation import check_epoch

    try:
        dt = check_epoch(text)
    except ValueError as exc:
        raise InputError(f"--epoch: {text!r}; {exc}") from None
    with warnings.catch_warnings():  # ERFA's "dubious year" beyond its leap-second table: said by the projection
        warnings.simplefilter("ignore")
        return Time(dt, scale="utc") if dt is not None else Time(text, format="isot", scale="utc")


def _isot(t) -> str:
    """``t.utc.isot`` without ERFA's "dubious year" warning (an epoch beyond its leap-second table)."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return t.utc.isot


def _read(args):
    from ssa.catalog import CatalogFilter, read_catalog

    try:
        flt = CatalogFilter(regimes=tuple(args.regime or ()), max_inclination_deg=args.max_inclination,
                            name=args.name, norad_ids=tuple(args.norad or ()))
    except ValueError as exc:
        raise InputError(str(exc).replace("max_inclination_deg", "--max-inclination")
                         .replace("name =", "--name").replace("norad_ids =", "--norad")) from None
    cat = read_catalog(args.file, format=args.format, on_error="refuse" if args.refuse else "skip", warn=False)
    return cat, cat.select(flt), flt


def _spread(values) -> str:
    import numpy as np

    if not len(values):
        return "-"
    return f"{np.min(values):7.3f} {np.median(values):7.3f} {np.max(values):7.3f}"


def run_inspect(args) -> int:
    import numpy as np

    from ssa.catalog import REGIMES, CatalogWarning, objects_from_catalog

    epoch = _epoch(args.epoch) if args.epoch else None
    cat, sel, flt = _read(args)
    out = [f"catalog:   {cat.source} ({cat.format.upper()}, {len(cat)} element sets read, "
           f"{len(cat.rejected)} rejected)"]
    conds = []
    if flt.regimes:
        conds.append("regime " + "/".join(flt.regimes))
    if flt.max_inclination_deg is not None:
        conds.append(f"inclination <= {flt.max_inclination_deg:g} deg")
    if flt.name:
        conds.append(f"name ~ {flt.name!r}")
    if flt.norad_ids:
        conds.append(f"{len(flt.norad_ids)} NORAD id(s)")
    out.append(f"selected:  {len(sel)}" + (f" ({', '.join(conds)})" if conds else " (no filter)"))
    out.append("")
    out.append(f"{'regime':6s} {'count':>6s}   {'inclination deg (min median max)':>31s}   "
               f"{'eccentricity max':>16s}   {'period min (min max)':>20s}")
    regimes, inc, ecc, per = sel.regimes, sel.inclination_deg, sel.eccentricity, sel.period_min
    for r in REGIMES:
        m = regimes == r if len(sel) else np.zeros(0, bool)
        if not m.any():
            out.append(f"{r:6s} {0:6d}")
            continue
        out.append(f"{r:6s} {int(m.sum()):6d}   {_spread(inc[m]):>31s}   {np.max(ecc[m]):16.4f}   "
                   f"{np.min(per[m]):9.1f} {np.max(per[m]):10.1f}")
    if len(sel):
        out.append(f"{'all':6s} {len(sel):6d}   {_spread(inc):>31s}   {np.max(ecc):16.4f}   "
                   f"{np.min(per):9.1f} {np.max(per):10.1f}")
    if args.list and len(sel):
        out.append("")
        out.append(f"{'NORAD':>7s}  {'name':24s} {'regime':6s} {'incl deg':>9s} {'ecc':>8s} {'period min':>10s}  line")
        for k, e in enumerate(sel.entries):
            out.append(f"{e.norad_id:7d}  {e.name[:24]:24s} {regimes[k]:6s} {inc[k]:9.4f} {ecc[k]:8.5f} "
                       f"{per[k]:10.2f}  {e.line}")
    if cat.rejected:
        out.append("")
        out.append(f"rejected ({len(cat.rejected)}):")
        out.extend(f"  {p}" for p in cat.rejected)
    if cat.notes:
        out.append("")
        out.append("notes:")
        out.extend(f"  {p}" for p in cat.notes)
    caught = []
    if epoch is not None and len(sel):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", CatalogWarning)
            objs = objects_from_catalog(sel, epoch)
        left = objs.rejected[len(cat.rejected):]
        out.append("")
        out.append(f"projected at {_isot(epoch)}: {len(objs)} object(s) "
                   f"({int((objs.labels == 1).sum())} F, {int((objs.labels == 2).sum())} G), "
                   f"{len(left)} left out")
        out.extend(f"  {p}" for p in left)
    print("\n".join(out))
    for w in caught:
        if issubclass(w.category, CatalogWarning):
            if "left out" not in str(w.message):  # listed above already
                print(f"ssa-sim: warning: {w.message}", file=sys.stderr)
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return 0


def run_accuracy(args) -> int:
    import numpy as np

    from ssa.catalog.accuracy import projection_error
    from ssa.scenario import load_scenario
    from ssa.sim.factories import polar_grid

    epoch = _epoch(args.epoch) if args.epoch else None
    from ssa.catalog.accuracy import check_sampling

    try:
        check_sampling(args.days, args.step)
    except ValueError as exc:
        msg = str(exc).replace("horizons_days: ", "--days: ", 1).replace("step_s: ", "--step: ", 1)
        raise InputError(msg) from None
    grid = polar_grid(load_scenario(args.grid_from).domain)
    _cat, sel, _flt = _read(args)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = projection_error(sel.satrecs, epoch, horizons_days=tuple(args.days), step_s=args.step, grid=grid,
                               ids=sel.norad_ids, names=sel.names)
    hs = res.horizons_days
    print(f"catalog: {sel.source}, {len(sel)} object(s); epoch: "
          f"{_isot(epoch) if epoch is not None else 'each object at its element epoch'}; "
          f"grid of {args.grid_from} ({grid.n_cells} cells); samples every {args.step:g} s")
    head = "".join(f" {'lon err ' + format(h, 'g') + ' d':>12s}" for h in hs)
    head += "".join(f" {'cell ' + format(h, 'g') + ' d':>10s}" for h in hs)
    print(f"{'NORAD':>7s}  {'name':22s} {'incl deg':>9s} {'2tan^2(i/2)':>11s}{head}")
    for k in range(len(res.ids)):
        if not res.ok[k]:
            print(f"{res.ids[k]:7d}  {res.names[k][:22]:22s}  (not projected)")
            continue
        bound = np.degrees(2 * np.tan(np.radians(res.inclination_deg[k]) / 2) ** 2)
        row = "".join(f" {res.lon_err_deg[h][k]:10.4f}d " for h in hs)
        row += "".join(f" {'differs' if res.cell_sphere_differs[h][k] else 'same':>10s}" for h in hs)
        print(f"{res.ids[k]:7d}  {res.names[k][:22]:22s} {res.inclination_deg[k]:9.3f} {bound:10.4f}d{row}")
    ok = res.ok
    if ok.any():
        for h in hs:
            print(f"horizon {h:g} d: max |longitude error| {np.nanmax(res.lon_err_deg[h][ok]):.4f} deg "
                  f"(median {np.nanmedian(res.lon_err_deg[h][ok]):.4f}); cell differs for "
                  f"{int(res.cell_sphere_differs[h][ok].sum())}/{int(ok.sum())} objects at some sample "
                  f"({100 * res.cell_sphere_fraction[h][ok].mean():.2f}% of samples; "
                  f"{int(res.cell_plane_differs[h][ok].sum())}/{int(ok.sum())} against the plain projection "
                  f"r cos(latitude))")
    return 0
