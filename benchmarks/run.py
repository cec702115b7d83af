"""Run the ssa-sim benchmark suite: ``python3 benchmarks/run.py [--quick] [NAME ...]``.

Each module ``benchmarks/bench_*.py`` defines ``run(quick: bool) -> list[Result]``.
Figures are printed as a table with the ratio against a baseline measured in the same
run (baseline time / measured time: > 1 means faster than the baseline) and whether the
issue's goal is met. Performance targets live here, never as timed test assertions.
"""

from __future__ import annotations

import argparse
import importlib
import os
import platform
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))


def _machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("names", nargs="*", help="benchmark modules to run (e.g. orbits decision)")
    parser.add_argument("--quick", action="store_true", help="smaller sizes, for a smoke run")
    args = parser.parse_args(argv)
    modules = sorted(p.stem[len("bench_"):] for p in HERE.glob("bench_*.py"))
    chosen = args.names or modules
    unknown = sorted(set(chosen) - set(modules))
    if unknown:
        parser.error(f"unknown benchmark(s) {unknown}; expected some of {modules}")
    print(f"machine: {_machine()}")
    header = f"{'benchmark':58s} {'value':>12s} {'unit':12s} {'ratio':>8s}  goal"
    print(header)
    print("-" * len(header))
    for name in chosen:
        mod = importlib.import_module(f"benchmarks.bench_{name}")
        for r in mod.run(args.quick):
            ratio = f"{r.ratio:7.1f}x" if r.ratio is not None else "       -"
            status = "" if r.met is None else ("  [met]" if r.met else "  [NOT met]")
            print(f"{r.name:58s} {r.value:12.4g} {r.unit:12s} {ratio}  {r.goal}{status}")
            if r.baseline_name:
                print(f"{'':58s}   baseline: {r.baseline_name} = {r.baseline:.4g} {r.unit}")
            if r.note:
                print(f"{'':58s}   {r.note}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
