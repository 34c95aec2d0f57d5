"""The bending-form file cache: a cached form has the computed bits and needs no scipy.optimize."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from flexsim.beam import eigenforms, form_cache

ROOT = Path(__file__).resolve().parents[3]


@pytest.fixture
def fresh_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("FLEXSIM_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(form_cache, "_CACHE", None)
    yield tmp_path / "cache"
    form_cache._CACHE = None


def _same(a, b):
    assert a.beta_l == b.beta_l and a.ends == b.ends and a.ordinal == b.ordinal and a.length == b.length
    assert a.coef.tobytes() == b.coef.tobytes()  # bit for bit: the cache stores float.hex


def test_cached_form_is_the_computed_one(fresh_cache):
    computed = eigenforms.bending_form(("clamped", "free"), 2, 0.7)
    assert len(list(fresh_cache.glob("bending-forms-*.json"))) == 1
    form_cache._CACHE = None  # a new process: the file is read again
    cached = eigenforms.bending_form(("clamped", "free"), 2, 0.7)
    _same(computed, cached)
    # textbook eigenvalue of the 2nd clamped-free form, beta L = 4.694091132974; the root
    # is polished to ~1e-15, the 1e-11 margin covers the 13 printed digits
    assert cached.beta_l == pytest.approx(4.694091132974, abs=1e-11)
    x = np.linspace(0.0, 0.7, 2001)
    assert np.max(np.abs(cached(x))) == pytest.approx(1.0, abs=1e-9)  # unit maximum kept


def test_a_later_process_loads_forms_without_scipy_optimize(tmp_path):
    env = dict(os.environ, FLEXSIM_CACHE_DIR=str(tmp_path), PYTHONPATH=str(ROOT))
    code = ("import sys\n"
            "from flexsim.beam.eigenforms import bending_form\n"
            "f = bending_form(('pinned', 'free'), 3, 1.25)\n"
            "print(f.beta_l.hex(), *[c.hex() for c in f.coef], 'scipy.optimize' in sys.modules)\n")
    first = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                           check=True).stdout.split()
    second = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                            check=True).stdout.split()
    assert first[-1] == "True" and second[-1] == "False"
    assert first[:-1] == second[:-1]


def test_damaged_or_unwritable_cache_is_ignored(fresh_cache, tmp_path, monkeypatch):
    reference = eigenforms.bending_form(("free", "free"), 1, 2.0)
    path = next(fresh_cache.glob("bending-forms-*.json"))
    path.write_text("{not json")
    form_cache._CACHE = None
    _same(reference, eigenforms.bending_form(("free", "free"), 1, 2.0))
    assert list(json.loads(path.read_text())) == ["free,free,1,0x1.0000000000000p+1"]  # rewritten
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    monkeypatch.setenv("FLEXSIM_CACHE_DIR", str(blocker / "sub"))  # cannot be created
    form_cache._CACHE = None
    _same(reference, eigenforms.bending_form(("free", "free"), 1, 2.0))
    assert not list(tmp_path.glob("**/*.tmp"))


def test_cache_folder_order(monkeypatch, tmp_path):
    monkeypatch.delenv("FLEXSIM_CACHE_DIR", raising=False)
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "nb"))
    assert form_cache.cache_dir() == tmp_path / "nb" / "flexsim"
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert form_cache.cache_dir() == tmp_path / "xdg" / "flexsim"
    monkeypatch.setenv("FLEXSIM_CACHE_DIR", str(tmp_path / "own"))
    assert form_cache.cache_dir() == tmp_path / "own"


def test_the_suite_uses_a_temporary_cache_not_the_users(monkeypatch):
    # the root conftest.py points FLEXSIM_CACHE_DIR at a folder of its own under the
    # temporary directory; a form computed in a test lands there, not in ~/.cache/flexsim
    import tempfile

    folder = form_cache.cache_dir()
    assert folder == Path(os.environ["FLEXSIM_TEST_CACHE_DIR"])
    assert folder.resolve().is_relative_to(Path(tempfile.gettempdir()).resolve())
    assert not folder.resolve().is_relative_to((Path.home() / ".cache").resolve())
    monkeypatch.setattr(form_cache, "_CACHE", None)
    eigenforms.bending_form(("clamped", "pinned"), 1, 0.9)
    assert list(folder.glob("bending-forms-*.json"))
    form_cache._CACHE = None
