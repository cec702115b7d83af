"""Rebuild the grid study of docs/studies/README.md, section 2 (seed 5.3.5, Tables 5.1, 5.2).

    python3 docs/studies/grid_study.py [--runs 100] [--seed 0] [--chunk 10] [--workers 2]

Runs :func:`ssa.study.run_grid_study_engine` (chunks of runs as process-pool tasks), then
the direct vectorised call :func:`ssa.study.gridstudy.run_grid_study` with the same seed, checks
that both give the same per-run CSV, and writes ``grid_study_tables.md`` (both tables
beside the seed's printed values) and ``grid_study_runs.csv``.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent.parent))


def main() -> int:
    from ssa.study.gridstudy import run_grid_study
    from ssa.study import Engine, run_grid_study_engine

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--chunk", type=int, default=10)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--out", default=str(HERE))
    args = ap.parse_args()
    out = Path(args.out)

    t0 = time.perf_counter()
    eng = run_grid_study_engine(args.runs, args.seed, chunk_runs=args.chunk, engine=Engine.process(args.workers),
                                progress=sys.stderr.isatty())
    t_eng = time.perf_counter() - t0
    t0 = time.perf_counter()
    direct = run_grid_study(args.runs, args.seed)
    t_direct = time.perf_counter() - t0
    same = eng.to_csv() == direct.to_csv()
    eng.wall_time_s = math.nan
    text = eng.to_markdown()
    head = (f"Through the study engine ({Engine.process(args.workers).describe(math.ceil(args.runs / args.chunk))}, "
            f"chunks of {args.chunk} runs): {t_eng:.1f} s wall; the direct vectorised call: {t_direct:.1f} s. "
            f"Per-run results identical to the direct call: {same}.\n\n")
    (out / "grid_study_tables.md").write_text(head + text)
    (out / "grid_study_runs.csv").write_text(eng.to_csv())
    print(head + text)
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
