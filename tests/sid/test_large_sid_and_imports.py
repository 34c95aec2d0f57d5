"""A large SID reads back exactly, and the SID package stays light to import.

The reading speed is a benchmark's matter (docs/sid-format.md), not asserted here."""

from __future__ import annotations

import subprocess
import sys

from fembs_py.sid.io import read_sid, write_sid
from sid_helpers import SHARED, assert_same_sid, synthetic_sid


def test_large_sid_reads_back(tmp_path):
    # 100 nodes, 50 modes: ~113,000 ASCII lines (7.7 MB), both formats.
    sid = synthetic_sid(0, n_points=300, n_nodes=100, nq=50, extras=False)
    for name in ("big.sid_fem", "big.sid.h5"):
        path = tmp_path / name
        write_sid(path, sid)
        back = read_sid(path)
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
