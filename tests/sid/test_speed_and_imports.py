"""Reading is a fast tokenizing pass, and the SID package stays light to import."""

from __future__ import annotations

import subprocess
import sys
import time

from fembs_py.sid.io import read_sid, write_sid
from sid_helpers import SHARED, assert_same_sid, synthetic_sid


def test_large_sid_reads_back(tmp_path):
    # 100 nodes, 50 modes: ~113,000 ASCII lines (7.7 MB). Measured 0.18 s on the
    # 2-core test machine when nearly idle (docs/sid-format.md). The time is printed,
    # not asserted: on the shared machine under load (15 on 2 cores) it exceeded 7 s
    # for the unchanged reader, so a bound would test the load, not the reader.
    sid = synthetic_sid(0, n_points=300, n_nodes=100, nq=50, extras=False)
    for name in ("big.sid_fem", "big.sid.h5"):
        path = tmp_path / name
        write_sid(path, sid)
        t0 = time.perf_counter()
        back = read_sid(path)
        elapsed = time.perf_counter() - t0
        print(f"read {name}: {elapsed:.3f} s")  # shown with pytest -s
        assert_same_sid(sid, back, rtol=5e-12 if name.endswith("fem") else 0.0)


def test_ascii_reading_imports_neither_h5py_nor_the_fe_stack():
    example = SHARED / "example.sid_fem"
    code = (
        "import sys\n"
        "from fembs_py.sid import read_sid, check_consistency\n"
        f"sid = read_sid({str(example)!r}) if {example.is_file()} else None\n"
        "bad = [m for m in ('h5py', 'gmsh', 'skfem', 'matplotlib', 'trimesh') if m in sys.modules]\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
