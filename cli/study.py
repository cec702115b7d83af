"""``ssa-sim study``: the seed's studies, reproduced.

``ssa-sim study seq-vs-fixed``: the 20 x 20 grid study of section 5.3.5 (Tables 5.1 and
5.2), the sequential rule against fixed-sample MAP tests; prints both tables beside the
seed's printed values (:func:`ssa.study.gridstudy.run_grid_study`).

``ssa-sim study detection | estimation | integrated``: chapter 6 (Tables 6.1-6.3,
Figures 6.2-6.4, the 10-cell problem of 6.6); see :mod:`ssa.study.chapter6` and
docs/estimation.md.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cli._common import add_overwrite
from ssa.errors import InputError
from ssa.io.files import check_output_file


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "study",
        help="reproduce a study of the seed (Tables 5.1, 5.2, 6.1-6.3; Figures 6.2-6.4; the 10-cell problem of 6.6)",
        description="Reproduce a study of the seed dissertation.",
    )
    studies = p.add_subparsers(dest="study", metavar="STUDY", required=True)
    s = studies.add_parser(
        "seq-vs-fixed",
        help="20x20 grid study: sequential rule vs fixed-sample MAP tests (seed 5.3.5)",
        description="The seed's 20x20 grid study (section 5.3.5): the risk-based sequential rule "
        "against fixed-sample MAP tests with L = 1..4 looks, over the same runs. Prints Table 5.2 "
        "and Table 5.1 beside the seed's printed numbers. See docs/grid-study.md.",
    )
    s.add_argument("--runs", type=int, default=100, metavar="R", help="Monte-Carlo runs (default 100)")
    s.add_argument("--seed", type=int, default=0, metavar="S", help="root seed, >= 0 (default 0)")
    s.add_argument("--steps", type=int, default=800, metavar="N", help="step budget, one look per step (default 800)")
    s.add_argument("--gamma", type=float, default=0.05, metavar="G", help="c_obs = gamma * J (default 0.05)")
    s.add_argument("--max-obs", type=int, default=4, metavar="M", help="look-ahead of the sequential rule (default 4)")
    s.add_argument(
        "--policies",
        default="sequential,fixed-1,fixed-2,fixed-3,fixed-4",
        metavar="LIST",
        help="comma-separated: sequential, fixed-L, fixed-L-complete (default: sequential and fixed-1..4)",
    )
    s.add_argument(
        "--fixed-complete",
        action="store_true",
        help="run every fixed-L test until each cell has L looks (max(steps, 400 L) steps)",
    )
    s.add_argument("--no-revisit", action="store_true", help="decided cells never reopen under the sequential rule")
    s.add_argument("--completion-entropy", type=float, metavar="H",
                   help="completion criterion [nats] of the sequential rule (Wang (2011) 5.3.5.1 sets 0.02): a cell "
                        "stays a candidate while its entropy exceeds H (default: none)")
    s.add_argument("--markdown", metavar="OUT.md", help="also write the tables to this markdown file")
    s.add_argument("--csv", metavar="OUT.csv", help="write the per-run metrics of every policy to this CSV file")
    add_overwrite(s)
    s.set_defaults(func=run)
    _register_chapter6(studies)


def _common6(p, runs: int) -> None:
    p.add_argument("--runs", type=int, default=runs, metavar="R", help=f"Monte-Carlo runs per setting (default {runs})")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="root seed, >= 0 (default 0)")
    p.add_argument("-o", "--output", metavar="TABLE.csv", help="write the table (one row per setting) to this CSV file")
    add_overwrite(p)


def _register_chapter6(studies) -> None:
    d = studies.add_parser(
        "detection",
        help="Tables 6.1-6.3: single-cell sequential detection with c_d = (1, 0.3) (seed 6.2.2.3)",
        description="The seed's Tables 6.1-6.3: one cell, true X = 1, c_d(0) = 1, c_d(1) = 0.3, varying the prior, "
        "beta and c_obs. Prints thresholds, E[p_hat], P(missed detection) and mean observations with 95 % intervals "
        "beside the seed's 30-run figures and the range of 30-run samples. See docs/estimation.md.",
    )
    _common6(d, 10_000)
    d.add_argument("--seed-runs", type=int, default=30, metavar="N", help="size of the seed's samples (default 30)")
    d.set_defaults(func=run_detection)
    e = studies.add_parser(
        "estimation",
        help="Figures 6.2-6.4: sequential estimation, varying Q, R, c_obs (seed 6.3.3.3)",
        description="The seed's Figures 6.2-6.4: a scalar Kalman filter with the accept-or-measure rule (UCA, "
        "epsilon = 0.1), varying Q, R and c_obs. Prints the number of measurements, the switching step and the "
        "errors, and whether the seed's orderings hold. See docs/estimation.md.",
    )
    _common6(e, 10_000)
    e.add_argument("--steps", type=int, default=50, metavar="N", help="time steps per run (default 50)")
    e.add_argument("--figures", metavar="DIR", help="also draw Figures 6.2-6.4 into this existing directory")
    e.set_defaults(func=run_estimation)
    i = studies.add_parser(
        "integrated",
        help="the 10-cell integrated detection-and-estimation problem (seed 6.6) and its kappa x c_e(1) sweep",
        description="The seed's 10-cell problem (6.6): risk-based sensor management over detection and estimation, "
        "over many worlds per (kappa, c_e(1)) setting (the seed's 0.06, 0.16 first). Prints decided elements, missed "
        "and false detections, accepted estimates and their errors. See docs/estimation.md.",
    )
    _common6(i, 200)
    i.add_argument("--steps", type=int, default=1000, metavar="N", help="time steps per run (default 1000)")
    i.add_argument("--kappa", default="0.06,0.3,1,3", metavar="LIST", help="comma-separated kappa values")
    i.add_argument("--ce1", default="0.16,0.5,0.9,0.95,0.99,1", metavar="LIST", help="comma-separated c_e(1) values")
    i.add_argument("--reference", choices=("all", "open"), default="all",
                   help="the best element of the observation cost (6.22) among all elements (default) or the open ones")
    i.add_argument("--figures", metavar="DIR", help="also draw Figures 6.7-6.8 (one world of seed S, at most 500 steps) and the sweep map")
    i.set_defaults(func=run_integrated)


def _check6(args, figure_names: tuple[str, ...] = ()) -> tuple[Path | None, Path | None]:
    if args.runs < 1:
        raise InputError(f"--runs must be a positive integer; got {args.runs}")
    if args.seed < 0:
        raise InputError(f"--seed must be >= 0; got {args.seed}")
    if getattr(args, "steps", 1) < 1:
        raise InputError(f"--steps must be a positive integer; got {args.steps}")
    out = None
    if args.output is not None:
        out = check_output_file(args.output, "-o", suffixes=(".csv",), overwrite=args.overwrite)
    figs = getattr(args, "figures", None)
    if figs is not None:
        figs = Path(figs)
        if not figs.is_dir():
            raise InputError(f"--figures: {str(figs)!r} is not an existing directory")
        for name in figure_names:  # each figure is a file of its own: refused if it exists, as -o is
            check_output_file(figs / name, "--figures", writable=False, overwrite=args.overwrite)
    return out, figs


def _finish6(result, out: Path | None) -> int:
    sys.stdout.write(result.to_markdown())
    if out is not None:
        try:
            out.write_text(result.to_csv())
        except OSError as exc:
            raise InputError(f"-o: cannot write {str(out)!r}: {exc.strerror or exc}") from None
        print(f"wrote {out}", file=sys.stderr)
    return 0


def _floats(flag: str, text: str) -> list[float]:
    try:
        vals = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise InputError(f"{flag}: expected comma-separated numbers; got {text!r}") from None
    if not vals or any(not (v >= 0 and v != float("inf")) for v in vals):
        raise InputError(f"{flag}: expected finite numbers >= 0; got {text!r}")
    return vals


def run_detection(args) -> int:
    from ssa.study.chapter6 import run_detection_study

    out, _ = _check6(args)
    if args.seed_runs < 1:
        raise InputError(f"--seed-runs must be a positive integer; got {args.seed_runs}")
    return _finish6(run_detection_study(args.runs, args.seed, seed_runs=args.seed_runs), out)


def run_estimation(args) -> int:
    from ssa.study.chapter6 import run_estimation_study

    from ssa.study.chapter6.figures import ESTIMATION_FIGURES

    out, figs = _check6(args, ESTIMATION_FIGURES)
    result = run_estimation_study(args.runs, args.seed, steps=args.steps)
    if figs is not None:
        from ssa.study.chapter6.figures import plot_estimation

        for p in plot_estimation(result, figs):
            print(f"wrote {p}", file=sys.stderr)
    return _finish6(result, out)


def run_integrated(args) -> int:
    from ssa.study.chapter6 import run_integrated_study

    from ssa.study.chapter6.figures import INTEGRATED_FIGURES

    out, figs = _check6(args, INTEGRATED_FIGURES)
    kappas, ce1s = _floats("--kappa", args.kappa), _floats("--ce1", args.ce1)
    result = run_integrated_study(args.runs, args.seed, steps=args.steps, kappas=kappas, ce1s=ce1s,
                                  reference=args.reference)
    if figs is not None:
        from ssa.study.chapter6.figures import write_integrated_figures

        for p in write_integrated_figures(result, figs, seed=args.seed, steps=min(args.steps, 500)):
            print(f"wrote {p}", file=sys.stderr)
    return _finish6(result, out)


def _check_out(flag: str, value: str | None, overwrite: bool, suffixes: tuple[str, ...]) -> Path | None:
    if value is None:
        return None
    return check_output_file(value, flag, suffixes=suffixes, writable=False, overwrite=overwrite)


def _policies(args) -> list[str]:
    from ssa.study.gridstudy import parse_policy

    names = [p.strip() for p in args.policies.split(",") if p.strip()]
    if not names:
        raise InputError(f"--policies: expected a comma-separated list of policies; got {args.policies!r}")
    out = []
    for name in names:
        try:
            spec = parse_policy(name)
        except ValueError as exc:
            raise InputError(f"--policies: {exc}") from None
        if args.fixed_complete and not spec.sequential and not spec.complete:
            name = f"{name}-complete"
        if name in out:
            raise InputError(f"--policies: {name!r} is given twice")
        out.append(name)
    return out


def run(args) -> int:
    from ssa.core.checks import MAX_LOOKS
    from ssa.study.gridstudy import run_grid_study

    if args.runs < 1:
        raise InputError(f"--runs must be a positive integer; got {args.runs}")
    if args.steps < 1:
        raise InputError(f"--steps must be a positive integer; got {args.steps}")
    if not 1 <= args.max_obs <= MAX_LOOKS:
        raise InputError(f"--max-obs must be an integer in 1..{MAX_LOOKS} (the exact rule's tables grow as "
                         f"L^3); got {args.max_obs}")
    if args.completion_entropy is not None and not 0 <= args.completion_entropy <= 1.0986:
        raise InputError(f"--completion-entropy must be in [0, ln 3] nats; got {args.completion_entropy}")
    if args.seed < 0:
        raise InputError(f"--seed must be >= 0; got {args.seed}")
    if not (args.gamma >= 0 and args.gamma != float("inf")):
        raise InputError(f"--gamma must be finite and >= 0; got {args.gamma}")
    md_path = _check_out("--markdown", args.markdown, args.overwrite, (".md",))
    csv_path = _check_out("--csv", args.csv, args.overwrite, (".csv",))
    result = run_grid_study(
        args.runs,
        args.seed,
        policies=_policies(args),
        steps=args.steps,
        gamma=args.gamma,
        max_obs=args.max_obs,
        revisit=not args.no_revisit,
        completion_entropy=args.completion_entropy,
    )
    text = result.to_markdown()
    sys.stdout.write(text)
    for path, content, flag in ((md_path, text, "--markdown"), (csv_path, result.to_csv() if csv_path else "", "--csv")):
        if path is None:
            continue
        try:
            path.write_text(content)
        except OSError as exc:
            raise InputError(f"{flag}: cannot write {str(path)!r}: {exc.strerror or exc}") from None
        print(f"wrote {path}", file=sys.stderr)
    return 0
