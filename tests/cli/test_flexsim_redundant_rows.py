"""``flexsim run`` on conflicting or redundant joints (issue 13 item 4), as a user sees it:
a real process, its exit code and its terminal lines at the default verbosity."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

import flexsim

SCENE = """
[simulation]
t_end = 0.2
output_step = 0.05

[bodies.block]
type = "rigid"
mass = 1.0
inertia = [1e-3, 1e-3, 1e-3]

[joints.weld]
type = "fixed"
body1 = "world"
body2 = "block"

[joints.slide]
type = "prismatic"
body1 = "world"
body2 = "block"
axis = [1.0, 0.0, 0.0]
{drive}

[outputs]
signals = ["joints.slide.position"]
plot = false
"""


def _run(tmp_path: Path, drive: str) -> subprocess.CompletedProcess:
    model = tmp_path / "m.toml"
    model.write_text(SCENE.format(drive=drive))
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    return subprocess.run([sys.executable, "-m", "cli.flexsim", "run", str(model), "--no-plot"],
                          capture_output=True, text=True, cwd=Path(__file__).resolve().parents[2],
                          env=env, timeout=900)


def test_driven_slide_on_a_welded_block_fails_naming_the_joints(tmp_path):
    """Was: status ok, all six slide rows left out, the slide standing still at 0 m."""
    p = _run(tmp_path, 'drive = { type = "constant_speed", speed = 1.0 }')
    assert p.returncode == 1, p.stdout + p.stderr
    assert "Traceback" not in p.stderr
    (line,) = [ln for ln in p.stderr.splitlines() if ln.startswith("flexsim: error: ")]
    assert "m.toml" in line and "at t = 0 s: joint 'slide': its drive row slide[5]" in line
    assert "joint(s) weld" in line
    # nothing was recorded, and the message says so instead of "results up to t = 0 s kept"
    assert "no sample was recorded" in line and "results up to" not in line
    res = flexsim.read_results(tmp_path / "m.results.h5")
    assert res.stats.status == "failed" and res.stats.t_reached == 0.0  # no step was taken
    assert res.time.size == 0  # no sample of a contradictory model


@pytest.mark.parametrize("drive", ["", 'initial = { position = 0.0 }'], ids=["plain", "initial-0"])
def test_consistent_redundant_joint_warns_by_default(tmp_path, drive):
    """An undriven slide on a welded block is legal but a modelling slip: one WARNING line at
    the default verbosity names the rows and joints; the run succeeds."""
    p = _run(tmp_path, drive)
    assert p.returncode == 0, p.stdout + p.stderr
    warn = [ln for ln in p.stderr.splitlines() if ln.startswith("flexsim: WARNING: ")]
    assert len(warn) == 1, p.stderr
    assert "redundant constraint rows left out: slide[0], slide[1], slide[2], slide[3], slide[4]" in warn[0]
    assert "joints slide, weld" in warn[0]
