"""The ``ssa-sim`` command line: one thin module per subcommand."""

from __future__ import annotations

import sys


def main(argv: list[str] | None = None) -> int:
    print("ssa-sim: the simulator is not built yet", file=sys.stderr)
    return 1


if __name__ == "__main__":
    raise SystemExit(main())
