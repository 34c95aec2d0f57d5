"""The first run after an install (empty numba cache: every kernel compiled in the process)
says so in one line and gives the same results, bit for bit, as a later run that loads the
cached machine code and says nothing about compiling (issue 13 item 7, issue 16)."""

from __future__ import annotations

import json
import logging
import os
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[3]
SCENE = ROOT / "examples" / "slider_crank" / "model.toml"


def _run(out: Path, cache: Path, helper: str = "auto") -> subprocess.CompletedProcess:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), PYTHONPATH=str(ROOT),
               FLEXSIM_COMPILE_HELPER=helper)
    # 0.3 s of the scene: flexible beams, revolute and prismatic joints, a drive, Coulomb
    # friction and records, i.e. every compiled kernel of flexsim.mbs a run without dense
    # output calls (the constraint kernel compiled by the helper process on the cold run)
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
@pytest.mark.parametrize("helper", ["0", "1"])  # compiled in the run / partly by the helper
def test_first_run_with_an_empty_cache_equals_a_warm_run_bit_for_bit(tmp_path, helper):
    cache = tmp_path / "numba-cache"
    cache.mkdir()
    from flexsim import compile_notice

    line = f"flexsim: WARNING: {compile_notice.MESSAGE}"
    cold_run = _run(tmp_path / "cold.h5", cache, helper)
    assert cold_run.stderr.splitlines().count(line) == 1, cold_run.stderr
    compiled = _index(cache)
    assert compiled, "the first run did not fill the numba cache (was it compiled at all?)"
    # only what the model uses: no screw in the scene, so no screw kernel; and one machine
    # code file per function (numba numbers a function's specializations .1.nbc, .2.nbc, ...:
    # a literal argument or a second array layout would add one)
    code = sorted(p.name for p in cache.rglob("*.nbc"))
    assert code and not [n for n in code if "screw" in n], code
    assert [n for n in code if not n.endswith(".1.nbc")] == [], code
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


_COMPILED = """
import json, sys
from numba.core import event
import flexsim
from flexsim.build import build_system

names = []

class L(event.Listener):
    def on_start(self, ev):
        names.append(ev.data["dispatcher"].py_func.__name__)
    def on_end(self, ev):
        pass

event.register("numba:compile", L())
build_system(flexsim.load(sys.argv[1]).spec).warm_up()
print(json.dumps(names))
"""


def _compiled_in_process(cache: Path, env_extra=None) -> list[str]:
    """Names of the functions numba compiled in a process running the scene's warm_up."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), PYTHONPATH=str(ROOT), **(env_extra or {}))
    out = subprocess.run([sys.executable, "-c", _COMPILED, str(SCENE)], cwd=ROOT, env=env,
                         check=True, capture_output=True, text=True, timeout=1800).stdout
    return json.loads(out.strip().splitlines()[-1])


@pytest.mark.slow
def test_the_constraint_kernel_is_compiled_by_the_helper_process_on_an_empty_cache_only(tmp_path):
    cache = tmp_path / "numba-cache"
    cold = _compiled_in_process(cache, {"FLEXSIM_COMPILE_HELPER": "1"})  # also on a busy machine
    # the caller compiled the body kernel itself and loaded the constraint kernel that the
    # helper process had put into the cache meanwhile (which of the row helpers each process
    # compiled and which it loaded depends on their timing; each is compiled at most once here)
    assert "body_equations" in cold and "_coordinates" in cold
    assert "constraint_rows" not in cold
    ours = [n for n in cold if n != "impl"]  # (numba's own overloads are all called impl)
    assert len(ours) == len(set(ours)), cold
    assert "hermite" not in cold  # no dense output: its kernel is not compiled
    assert _compiled_in_process(cache) == []  # warm: nothing compiled, no helper needed


def test_a_failed_helper_is_logged_and_leaves_the_compile_to_the_caller(caplog):
    from flexsim.mbs import precompile

    helper = precompile.Helper(subprocess.Popen(
        [sys.executable, "-c", "import sys; sys.stderr.write('no luck'); sys.exit(3)"],
        stderr=subprocess.PIPE))
    with caplog.at_level(logging.DEBUG, logger="flexsim.mbs.precompile"):
        helper.wait()  # no exception: the caller compiles the kernel itself
    assert "compile helper failed (3): no luck" in caplog.text


def test_no_helper_with_a_warm_cache_or_when_switched_off(monkeypatch):
    from flexsim.mbs import precompile

    monkeypatch.setenv("FLEXSIM_COMPILE_HELPER", "1")
    monkeypatch.setattr(precompile, "rows_cached", lambda: True)
    assert precompile.Helper.start() is None
    monkeypatch.setattr(precompile, "rows_cached", lambda: False)
    monkeypatch.setenv("FLEXSIM_COMPILE_HELPER", "0")
    assert precompile.Helper.start() is None


def test_the_helper_is_used_only_when_a_second_core_is_free(monkeypatch):
    from flexsim.mbs import precompile

    monkeypatch.delenv("FLEXSIM_COMPILE_HELPER", raising=False)
    monkeypatch.setattr(precompile, "usable_cores", lambda: 2)
    monkeypatch.setattr(precompile, "idle_cores", lambda: 1.9)
    monkeypatch.setattr(precompile.os, "getloadavg", lambda: (1.8, 1.5, 1.5))  # lagging behind
    assert precompile.wanted()  # the cores idle now decide, not the minute before
    monkeypatch.setattr(precompile, "idle_cores", lambda: 1.0)  # one core busy
    assert not precompile.wanted()
    # no processor counters: the load average decides, against the usable cores
    monkeypatch.setattr(precompile, "idle_cores", lambda: None)
    monkeypatch.setattr(precompile.os, "getloadavg", lambda: (0.3, 0.5, 0.5))
    assert precompile.wanted()
    monkeypatch.setattr(precompile.os, "getloadavg", lambda: (1.5, 0.5, 0.5))
    assert not precompile.wanted()
    # one usable core (an affinity mask, a container's quota) on an idle host: never
    monkeypatch.setattr(precompile, "idle_cores", lambda: 8.0)
    monkeypatch.setattr(precompile, "usable_cores", lambda: 1)
    assert not precompile.wanted()
    monkeypatch.setenv("FLEXSIM_COMPILE_HELPER", "1")
    assert precompile.wanted()


_HELPER_SIGNATURES = """
import json
from numba.core import types
from flexsim.mbs import precompile

precompile.compile_rows(first=None)  # the helpers typed by the kernel itself, in its order
out = {}
for side in precompile.SIDES:
    for disp, sig in precompile.row_helpers(side):
        out[disp.py_func.__name__] = [[str(a) for a in s] == [str(a) for a in sig] for s in disp.signatures]
print(json.dumps(out))
"""


@pytest.mark.slow
def test_the_row_helpers_are_compiled_for_the_signatures_the_constraint_kernel_uses(tmp_path):
    """``compile_side`` compiles each row helper for exactly the one signature numba's typing
    of ``constraint_rows`` gives it (else the first run would compile a useless variant)."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"), PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, "-c", _HELPER_SIGNATURES], cwd=ROOT, env=env, check=True,
                         capture_output=True, text=True, timeout=1800).stdout
    match = json.loads(out.strip().splitlines()[-1])
    assert len(match) == 10, match
    assert all(m == [True] for m in match.values()), match


def test_row_helpers_refuse_an_unknown_side():
    from flexsim.mbs import precompile

    with pytest.raises(ValueError, match="side must be one of"):
        precompile.row_helpers("both")
