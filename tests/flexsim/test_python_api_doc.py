"""The complete script of docs/python-api.md runs as written and gives the cantilever's deflections."""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / "docs" / "python-api.md"


def block(heading: str) -> str:
    """The first ``python`` block after ``## heading``."""
    text = DOC.read_text(encoding="utf-8")
    section = text.split(f"## {heading}\n", 1)[1]
    match = re.search(r"```python\n(.*?)```", section, re.S)
    assert match, f"no python block under {heading!r}"
    return match.group(1)


def complete_script() -> str:
    return block("A complete script")


def test_complete_script_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    namespace: dict = {"__name__": "__main__"}
    exec(compile(complete_script(), str(DOC), "exec"), namespace)
    assert (tmp_path / "cantilever_sweep.png").stat().st_size > 10_000
    assert sorted(os.listdir(tmp_path)) == ["cantilever_sweep.png"]  # the runs wrote no results file
    ratio = namespace["deflections"] / namespace["exact"]
    # Independent reference: Euler-Bernoulli, delta = F L^3 / (3 E I). Three clamped-free modes are a
    # Ritz approximation: stiffer than the beam, so the ratio is below 1 (to the solver's 1e-9
    # rounding), and the truncation error of 3 modes for a tip load is ~0.15 %; 1 % bounds it.
    assert np.all(ratio > 0.99) and np.all(ratio < 1.0 + 1e-9), ratio


def test_body_from_a_mesh_runs(tmp_path, monkeypatch):
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "bar.msh").write_bytes((ROOT / "meshes" / "bar.msh").read_bytes())
    monkeypatch.chdir(tmp_path)
    namespace: dict = {"__name__": "__main__"}
    exec(compile(block("A flexible body from a mesh"), str(DOC), "exec"), namespace)
    assert (tmp_path / "bar.sid.h5").is_file() and not list(tmp_path.glob("*.results.h5"))
    exact = 100.0 / (3 * 2.1e11 * 0.05**4 / 12)  # Euler-Bernoulli F L^3 / (3 E I), steel, 50 mm square
    # Six clamped modes of a coarse tet10 bar: stiffer than the beam by 0.4 % (Ritz truncation and
    # the mesh), 3D shear flexibility +0.2 % at L/h = 20; 2 % bounds both with margin.
    assert abs(namespace["tip"] / exact - 1.0) < 0.02, namespace["tip"]
