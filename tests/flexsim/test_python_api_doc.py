"""The complete script of docs/python-api.md runs as written and gives the cantilever's deflections."""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np

DOC = Path(__file__).resolve().parents[2] / "docs" / "python-api.md"


def complete_script() -> str:
    """The first ``python`` block after the heading "A complete script"."""
    text = DOC.read_text(encoding="utf-8")
    section = text.split("## A complete script", 1)[1]
    match = re.search(r"```python\n(.*?)```", section, re.S)
    assert match, "no python block under 'A complete script'"
    return match.group(1)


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
