"""Reading and writing a large SID, both formats (docs/sid-format.md, "Speed").

Usage::

    python benchmarks/sid_io.py [--repeats 7] [--nodes 100] [--modes 50]

The body is the test suite's synthetic point-mass SID (``tests/sid/sid_helpers.py``), 300
points, 100 nodes and 50 modes by default: ~113,000 ASCII lines. Prints a Markdown table of
the best and median wall times of ``read_sid`` / ``write_sid`` over the repeats, with the
machine and the load average (the machine may be shared: compare the best times).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "sid"))

from fembs_py.sid.io import read_sid, write_sid  # noqa: E402
from sid_helpers import synthetic_sid  # noqa: E402


def _times(fn, repeats: int) -> tuple[float, float]:
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return min(out), statistics.median(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--nodes", type=int, default=100)
    ap.add_argument("--modes", type=int, default=50)
    args = ap.parse_args(argv)
    sid = synthetic_sid(0, n_points=3 * args.nodes, n_nodes=args.nodes, nq=args.modes, extras=False)
    print(f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}; load average {os.getloadavg()[0]:.1f}")
    print(f"SID: {args.nodes} nodes, {args.modes} modes; best / median of {args.repeats} [s]\n")
    print("| format | size [MB] | write | read |")
    print("|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for name in ("big.sid_fem", "big.sid.h5"):
            path = Path(tmp) / name
            w = _times(lambda: write_sid(path, sid), args.repeats)
            r = _times(lambda: read_sid(path), args.repeats)
            size = path.stat().st_size / 1e6
            print(f"| {name.split('.', 1)[1]} | {size:.1f} | {w[0]:.3f} / {w[1]:.3f} | {r[0]:.3f} / {r[1]:.3f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
