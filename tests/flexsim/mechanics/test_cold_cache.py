"""The first run after an install (empty numba cache: every kernel compiled in the process)
says so in one line and gives the same results, bit for bit, as a later run that loads the
cached machine code and says nothing about compiling (issue 13 item 7, issue 16)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[3]
SCENE = ROOT / "examples" / "slider_crank" / "model.toml"


def _run(out: Path, cache: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), PYTHONPATH=str(ROOT))
    # 0.3 s of the scene: flexible beams, revolute and prismatic joints, a drive, Coulomb
    # friction, dense output and records, i.e. every compiled kernel of flexsim.mbs
    return subprocess.run([sys.executable, "-m", "cli.flexsim", "run", str(SCENE), "--t-end", "0.3",
                           "--no-plot", "-o", str(out)], cwd=ROOT, env=env, check=True,
                          capture_output=True, text=True, timeout=1800)


def _index(cache: Path) -> list:
    """(name, size, mtime) of every numba cache index file."""
    return sorted((p.name, p.stat().st_size, p.stat().st_mtime_ns) for p in cache.rglob("*.nbi"))


def _datasets(path: Path) -> dict:
    out = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda name, obj: out.__setitem__(name, obj[()])
                     if isinstance(obj, h5py.Dataset) else None)
    return out


@pytest.mark.slow
def test_first_run_with_an_empty_cache_equals_a_warm_run_bit_for_bit(tmp_path):
    cache = tmp_path / "numba-cache"
    cache.mkdir()
    from flexsim import compile_notice

    line = f"flexsim: WARNING: {compile_notice.MESSAGE}"
    cold_run = _run(tmp_path / "cold.h5", cache)
    assert cold_run.stderr.splitlines().count(line) == 1, cold_run.stderr
    compiled = _index(cache)
    assert compiled, "the first run did not fill the numba cache (was it compiled at all?)"
    warm_run = _run(tmp_path / "warm.h5", cache)
    assert "compiling" not in warm_run.stderr, warm_run.stderr
    # the warm run loaded everything: no index written again, none added
    assert _index(cache) == compiled
    cold, warm = _datasets(tmp_path / "cold.h5"), _datasets(tmp_path / "warm.h5")
    assert sorted(cold) == sorted(warm)
    assert len(cold["time"]) == 31  # 0.3 s at the scene's 0.01 s output step
    for name in cold:
        # identical machine code, identical inputs: identical bits (NaN == NaN included)
        assert cold[name].dtype == warm[name].dtype, name
        assert np.array_equal(cold[name], warm[name], equal_nan=cold[name].dtype.kind == "f"), name
