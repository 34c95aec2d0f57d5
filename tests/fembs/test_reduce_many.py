"""fembs_py.reduce_many: several meshes and option sets as tasks, frozen records, equal to serial."""

from __future__ import annotations

import dataclasses
import shutil

import numpy as np
import pytest

import fembs_py
from fembs_py.errors import FembsError
from fembs_py.sid.io import read_sid


@pytest.fixture(scope="module")
def meshes(tmp_path_factory, bar_msh):
    d = tmp_path_factory.mktemp("many")
    a, b = d / "a.msh", d / "b.msh"
    shutil.copy(bar_msh, a)
    shutil.copy(bar_msh, b)
    return a, b


VARIANTS = {"m3": {"modes": 3}, "clamped": {"modes": 4, "frame": "root", "validate": False}}


def test_two_workers_equal_serial_with_a_failing_mesh(meshes, tmp_path):
    """A LocalCluster of 2 gives the records of the serial call: the same deterministic pipeline on
    the same input, so frequencies agree to the sparse solver's round-off (1e-9 relative); each
    equals fembs_py.reduce with the same options; a truncated mesh is a failed record, the
    others finish."""
    pytest.importorskip("distributed")
    a, b = meshes
    bad = tmp_path / "broken.msh"
    bad.write_text(a.read_text()[:400])
    (tmp_path / "serial").mkdir()
    (tmp_path / "dist").mkdir()
    serial = fembs_py.reduce_many([a, b], variants=VARIANTS, output_dir=tmp_path / "serial", surface=False)
    dist = fembs_py.reduce_many([a, bad, b], variants=VARIANTS, output_dir=tmp_path / "dist", surface=False,
                                workers=2)
    assert [(r.mesh, r.variant) for r in dist] == [(str(m), v) for m in (a, bad, b) for v in VARIANTS]
    good = [r for r in dist if r.ok]
    assert [r.variant for r in dist if not r.ok] == ["m3", "clamped"] and all(r.error for r in dist if not r.ok)
    assert all(r.output == "" for r in dist if not r.ok)
    for s, d in zip(serial, good):
        assert (s.mesh, s.variant) == (d.mesh, d.variant)
        np.testing.assert_allclose(d.frequencies, s.frequencies, rtol=1e-9)
        np.testing.assert_allclose(np.asarray(read_sid(d.output).eigenfrequencies()), d.frequencies, rtol=1e-12)
        assert d.cpu_time > 0 and d.machine and d.n_dofs == s.n_dofs
    assert np.isnan(good[1].validation_error) and good[0].validation_error < 0.05  # coarse bar, validated
    one = fembs_py.reduce(a, modes=4, frame="root", validate=False, surface=False)
    np.testing.assert_allclose(serial[1].frequencies, one.reduction.frequencies, rtol=1e-9)
    assert serial[0].output.endswith("a-m3.sid.h5") and len(serial[0].frequencies) == 3
    with pytest.raises(dataclasses.FrozenInstanceError):
        serial[0].ok = False  # type: ignore[misc]


def test_bad_options_are_refused_before_any_task(meshes, tmp_path):
    a, _ = meshes
    with pytest.raises(FembsError, match=r"variants\['x'\]: unknown option 'mode='"):
        fembs_py.reduce_many(a, variants={"ok": {"modes": 3}, "x": {"mode": 3}}, output_dir=tmp_path)
    with pytest.raises(FembsError, match=r"reduce_many: modes= expects a whole number, got '3'"):
        fembs_py.reduce_many(a, modes="3", output_dir=tmp_path)
    with pytest.raises(FembsError, match=r"fmax= must be a positive"):
        fembs_py.reduce_many(a, variants={"f": {"fmax": -1.0}}, modes=3, output_dir=tmp_path)
    with pytest.raises(FembsError, match="workers: expected a whole number"):
        fembs_py.reduce_many(a, workers=0, output_dir=tmp_path)
    with pytest.raises(FembsError, match="same SID file"):
        fembs_py.reduce_many([a, a], output_dir=tmp_path)
    assert not list(tmp_path.glob("*.sid.h5"))
